"""Beyond the paper: the reversal, probe and delayed-matching-to-place protocols, run.

``watermaze experiment NAME --out DIR`` runs one of them over ``--seeds K``
seeds (one task per seed, on all cores; a rerun skips seeds already done). Each
task is one seed's episodes (``experiments/protocols.py``, which holds the
protocols' rules: the navigators each seed makes, the phases, the measures),
written as ``seed-S/trajectories-NAV.csv`` and ``seed-S/NAME.json``; then
``reports/protocols.py`` writes the CSVs, the figure and ``report.md`` of all
seeds, and this module ``run.json``.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict
from pathlib import Path

from .. import io
from .. import methods as registry
from ..analysis.episodes import write_episodes_csv
from ..config import Config, ProtocolSettings, check_choice, from_dict, to_dict
from ..experiments.protocols import PROTOCOLS, check_naive_methods, protocol_episodes, starts_naive
from ..experiments.rl import require_sb3
from ..fingerprint import digest, of_file
from ..infra.executor import Task as PipelineTask, run_tasks
from ..infra.runfolder import claim, holds_lock
from ..maze import Backends
from ..reports.protocols import write_protocol_outputs
from ..reports.report import provenance, tree_state, versions

PROTOCOL_VERSION = 1
"""The format of ``seed-S/NAME.json``."""


def check_protocol(name: str) -> str:
    return check_choice("experiment", name, PROTOCOLS)


# --------------------------------------------------------------------------- one seed


def run_seed(name: str, cfg: dict, seed: int, backends: Backends, settings: dict, folder: str, out: str,
             fingerprint: str) -> None:
    """One seed of protocol ``name`` (a task): writes ``folder/trajectories-NAV.csv`` and ``out`` (JSON)."""
    result, episodes = protocol_episodes(name, from_dict(cfg), ProtocolSettings(**settings), seed, backends)
    Path(folder).mkdir(parents=True, exist_ok=True)
    for nav_name, eps in episodes.items():
        write_episodes_csv(Path(folder) / f"trajectories-{nav_name}.csv", eps)
    io.write_json(out, {"protocol": name, "seed": seed, "sim": backends.sim, "camera": backends.camera, **result,
                        "fingerprint": of_file(fingerprint, out)})


# --------------------------------------------------------------------------- the run


def _settings(settings: ProtocolSettings, name: str) -> dict:
    """The settings as recorded for protocol ``name`` (``methods`` only where some are added, ``reversal_days``
    only for the acquisition, whose setting it is: a run without them keeps the fingerprint it had before the
    fields existed)."""
    d = asdict(settings)
    if name != "acquisition":
        del d["reversal_days"]
    if not d["methods"]:
        del d["methods"]
    else:
        d["methods"] = list(d["methods"])
    return d


def derived(name: str) -> tuple[str, ...]:
    """What protocol ``name`` writes into its folder (``--restart`` removes these)."""
    return ("seed-*", f"{name}.csv", f"{name}.png", f"{name}-probe.csv", "reacquisition.csv", "report.md", "run.json")


@holds_lock
def run_protocol(cfg: Config, name: str, out: Path, seeds: int = 5, seed: int = 0, backends: Backends = Backends(),
                 settings: ProtocolSettings = ProtocolSettings(), workers: int | None = None,
                 executor: str = "local", progress: bool = True, restart: bool = False) -> dict:
    """Run (or resume) protocol ``name`` over ``seeds`` seeds into ``out``: per-seed JSON, CSVs, a figure, report.md.
    A folder that holds a run of other settings is refused unless ``restart``."""
    check_protocol(name)
    if starts_naive(name, settings):
        check_naive_methods(settings.methods)  # before anything is made
    if any(registry.get(ref).extra == "rl" for ref in settings.methods):
        require_sb3()  # a one-line error where the [rl] extra is missing, before anything is made
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    seed_list = [seed + k for k in range(seeds)]
    run_fp = claim(out, {"command": f"experiment {name}", "seeds": seed_list, "settings": _settings(settings, name),
                         "backends": {"sim": backends.sim, "camera": backends.camera}, "config": to_dict(cfg),
                         "formats": {"protocol": PROTOCOL_VERSION}}, derived(name), restart)
    tree = tree_state(out)
    t0 = time.perf_counter()
    tasks = []
    for s in seed_list:
        path = str(out / f"seed-{s}" / f"{name}.json")
        fp = digest([run_fp, f"{name}-{s}"])
        tasks.append(PipelineTask(f"{name}-{s}", f"{__name__}:run_seed", path,
                                  {"name": name, "cfg": to_dict(cfg), "seed": s, "backends": backends,
                                   "settings": _settings(settings, name), "folder": str(out / f"seed-{s}"), "out": path,
                                   "fingerprint": fp}, fingerprint=fp))
    run_tasks(tasks, executor=executor, workers=workers, desc=f"{name}: seeds", progress=progress)
    results = [json.loads(Path(t.out).read_text()) for t in tasks]
    summary = write_protocol_outputs(name, results, out, settings, cfg.episode.max_moves)
    run = {"experiment": name, "seeds": seed_list, "sim": backends.sim, "camera": backends.camera,
           "settings": asdict(settings), "config": to_dict(cfg), "versions": versions(), **provenance(tree, out),
           "seconds": time.perf_counter() - t0, "summary": summary}
    io.write_json(out / "run.json", run)
    return run
