"""The package installs anywhere: a wheel built from the sources holds everything it reads (the MJCF
scene, the defaults), installs non-editable into a fresh virtualenv and runs from a folder that is not
the repository's; its numba kernels cache beside the installed modules, or in numba's user cache
directory where that folder cannot be written (docs/ARCHITECTURE.md, "The fast path's kernels")."""

import csv
import os
import shutil
import site
import stat
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

import watermaze_mj
from watermaze_mj.cli import main

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
TOP_PACKAGES = sorted({name.split(".")[0] for name in PYPROJECT["tool"]["setuptools"]["packages"]})
GYM = ('import gymnasium as gym, watermaze_mj; env = gym.make("watermaze_mj:WaterMaze-v0"); '
       'obs, _ = env.reset(seed=0); print(watermaze_mj.__file__, env.observation_space.contains(obs))')


def test_the_version_is_written_once_and_printed_by_watermaze_version(capsys):
    """pyproject.toml takes the version from ``watermaze_mj.__version__``: the two cannot disagree."""
    assert "version" not in PYPROJECT["project"] and "version" in PYPROJECT["project"]["dynamic"]
    assert PYPROJECT["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "watermaze_mj.__version__"}
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    from importlib import metadata
    assert capsys.readouterr().out == f"watermaze-mj {metadata.version('watermaze-mj')}\n"


def _run(cmd, cwd, env, timeout=120) -> str:
    r = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"{cmd} exited {r.returncode}:\n{r.stdout}\n{r.stderr}"
    return r.stdout


def _nbi(folder: Path) -> list[Path]:
    return sorted(folder.rglob("*.nbi"))


@pytest.mark.slow
def test_the_wheel_installed_in_a_fresh_venv_runs_demo_gym_and_version_from_another_folder(tmp_path):
    # the build reads pyproject.toml, the readme and the packages' folders: a copy of them, so that the build
    # writes nothing into the repository and no stale build/ folder of an earlier build can slip into the wheel
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", PYPROJECT["project"]["readme"]):
        shutil.copy2(ROOT / name, src / name)
    for top in TOP_PACKAGES:
        shutil.copytree(ROOT / top, src / top, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "NUMBA_CACHE_DIR", "PYTHONDONTWRITEBYTECODE")}
    env["XDG_CACHE_HOME"] = str(tmp_path / "user-cache")  # numba's user cache directory, ours alone
    pip = ["-m", "pip", "--disable-pip-version-check", "--no-input", "-q"]
    _run([sys.executable, *pip, "wheel", "--no-deps", "--no-build-isolation", "--no-index", "--no-cache-dir",
          "-w", tmp_path / "dist", src], tmp_path, env)
    (wheel,) = (tmp_path / "dist").glob("watermaze_mj-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
    models = {f"watermaze_mj/models/{p.name}" for p in (ROOT / "watermaze_mj" / "models").iterdir()}
    assert models and models <= names and "watermaze_mj/default.toml" in names
    assert wheel.name.startswith(f"watermaze_mj-{watermaze_mj.__version__}-")

    # a fresh venv: no pip, no packages; one .pth line puts the running interpreter's site-packages (mujoco,
    # numpy, ...) behind its own. Python adds a .pth line's folder to sys.path without processing the .pth
    # files inside it, so the dev install's editable finder never runs: the wheel's copy is the one imported.
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], tmp_path, env)
    python, watermaze = venv / "bin" / "python", venv / "bin" / "watermaze"
    purelib = Path(_run([python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"], tmp_path,
                        env).strip())
    deps = site.getsitepackages() + ([site.getusersitepackages()] if site.ENABLE_USER_SITE else [])
    (purelib / "_watermaze_test_dependencies.pth").write_text("".join(f"{d}\n" for d in deps))
    # pip (the running interpreter's, reached through that line) installs the wheel into the fresh venv;
    # --ignore-installed: it neither sees nor uninstalls the dev install of watermaze-mj
    _run([python, *pip, "install", "--no-deps", "--no-index", "--no-cache-dir", "--ignore-installed", wheel],
         tmp_path, env)
    installed = [purelib / top for top in TOP_PACKAGES]
    assert all(p.is_dir() for p in installed)
    assert watermaze.read_text().splitlines()[0] == f"#!{python}"

    elsewhere = tmp_path / "elsewhere"  # not the repository: nothing there to import or to read
    elsewhere.mkdir()
    user_cache = tmp_path / "user-cache" / "numba"

    # the command from the wheel's script: the images and the CSV it says it wrote, in the folder it creates;
    # the kernels it calls (the physics controller's) cached beside the installed modules (site-packages,
    # writable here)
    demo = _run([watermaze, "demo", "--episodes", "1", "--out", "demo"], elsewhere, env)
    wrote = {elsewhere / line.removeprefix("wrote ") for line in demo.splitlines() if line.startswith("wrote ")}
    assert wrote == set((elsewhere / "demo").iterdir()) and all(p.stat().st_size > 0 for p in wrote)
    assert {"cameras.png", "overhead.png", "episodes.csv"} <= {p.name for p in wrote}
    with open(elsewhere / "demo" / "episodes.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) > 1 and {r["episode"] for r in rows} == {"0"}, demo  # one episode, its moves
    assert _nbi(purelib / "watermaze_mj" / "robot") and not _nbi(user_cache)

    # a read-only install: no __pycache__ can be made beside the installed modules (a file holds each name, for
    # root, who may write anywhere, and the folders lose their write bits, for everyone else). numba falls
    # back to its user cache directory; the commands and the environment still run: the environment, from
    # the wheel, imported from the venv, gives a valid first observation
    folders = [d for p in installed for d in [p, *p.rglob("*")] if d.is_dir() and d.name != "__pycache__"]
    for d in folders:
        shutil.rmtree(d / "__pycache__", ignore_errors=True)
        (d / "__pycache__").write_text("not a folder: nothing is written here\n")
    modes = {d: d.stat().st_mode for d in folders}
    try:
        for d in folders:
            d.chmod(modes[d] & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
        version = _run([watermaze, "--version"], elsewhere, env)
        file_, valid = _run([python, "-c", GYM], elsewhere, env).split()
    finally:
        for d in folders:
            d.chmod(modes[d])
    assert version == f"watermaze-mj {watermaze_mj.__version__}\n"
    assert Path(file_) == purelib / "watermaze_mj" / "__init__.py" and valid == "True"
    assert _nbi(user_cache)
    assert all((d / "__pycache__").is_file() for d in folders) and not _nbi(purelib)
