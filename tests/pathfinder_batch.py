"""Run jsl-pathfinder 1.5.0's batch core on a folder of exported tracks, without its window's event loop.

``python pathfinder_batch.py TRACKS_DIR SIDECAR.json OUT.csv`` under an X display (Xvfb): Pathfinder builds
a Tk root when imported, and writes ``output/`` (logs, results) into the working folder, so run it in a
scratch folder. The values of the sidecar's ``enter`` go where its main window would take them; the
software is ezTrack; manual categorisation, entropy (MATLAB) and truncation at the goal are off, as by
default; its "open the results" call is skipped. The results CSV (one row per track, Pathfinder's columns)
is copied to OUT.csv.
"""

import contextlib
import io
import json
import shutil
import sys
import types


def stand_in_for_pkg_resources() -> None:
    """jsl-pathfinder 1.5.0's ``appTrial.py`` imports ``pkg_resources`` and never uses it; setuptools 81
    removed ``pkg_resources``, and torch (the ``[rl]`` extra: ``setuptools>=77.0.3``) pulls in the newest
    setuptools when that extra is installed after ``[dev]``. Where the import fails, an empty module
    stands in, so that the extras install in any order (tests/test_pathfinder.py)."""
    try:
        import pkg_resources  # noqa: F401
    except ImportError:
        sys.modules["pkg_resources"] = types.ModuleType("pkg_resources")


def main(tracks: str, sidecar: str, out: str) -> None:
    enter = json.load(open(sidecar))["enter"]
    stand_in_for_pkg_resources()
    with contextlib.redirect_stdout(io.StringIO()):
        import SearchStrategyAnalysis.Pathfinder as pf
    pf.open_file = lambda filename: None  # it would call xdg-open on the results
    pf.theFile, pf.fileDirectory, pf.fileFlag = "", tracks, 0
    pf.softwareStringVar.set("eztrack")
    pf.mazeDiamStringVar.set(enter["Maze Diameter (cm)"])
    pf.mazeCentreStringVar.set(enter["Maze Centre (x,y)"])
    pf.corridorWidthStringVar.set(enter["Angular Corridor Width (degrees)"])
    pf.chainingRadiusStringVar.set(enter["Chaining Annulus Width (cm)"])
    pf.thigmotaxisZoneSizeStringVar.set(enter["Thigmotaxis Zone Size (cm)"])
    pf.outputFileStringVar.set("output/results/batch ")
    pf.manualFlag = pf.useManualForAllFlag = pf.useEntropyFlag = pf.truncateFlag = False
    goal, diameter = enter["Goal Position (x,y)"], enter["Goal Diameter (cm)"]
    app = pf.mainClass.__new__(pf.mainClass)  # the batch core without building the window
    with contextlib.redirect_stdout(io.StringIO()):
        app.mainCalculate(goalPosVar=goal, goalDiamVar=diameter)
    shutil.copyfile(f"output/results/batch {goal}.csv", out)
    pf.root.destroy()


if __name__ == "__main__":
    main(*sys.argv[1:4])
