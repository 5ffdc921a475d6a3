"""benchmarks/bench_floor.py's section of docs/benchmarks.md: written in place, the rest of the file kept."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _module(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_floor_section_replaces_its_old_self_and_keeps_the_rest(tmp_path):
    floor = _module("bench_floor")
    path = tmp_path / "benchmarks.md"
    floor.write_section(path, f"{floor.SECTION}\n\nfirst\n")
    assert path.read_text() == f"{floor.SECTION}\n\nfirst\n"  # a new file: the section alone
    path.write_text(f"# Benchmarks\n\n| stage |\n\n{floor.SECTION}\n\nfirst\n\n## Later\n\nkept\n")
    floor.write_section(path, f"{floor.SECTION}\n\nsecond\n")
    assert path.read_text() == f"# Benchmarks\n\n| stage |\n\n{floor.SECTION}\n\nsecond\n\n## Later\n\nkept\n"
    path.write_text("# Benchmarks\n\n| stage |\n")
    floor.write_section(path, f"{floor.SECTION}\n\nthird\n")
    assert path.read_text() == f"# Benchmarks\n\n| stage |\n\n{floor.SECTION}\n\nthird\n"
    assert _module("bench_table").FLOOR_SECTION == floor.SECTION  # the stage table keeps the section it rewrites around


def test_robot_moves_count_the_tests_walks_and_td_of_the_run_and_of_its_world_readings(tmp_path):
    import json

    import numpy as np

    floor = _module("bench_floor")
    (tmp_path / "settings.json").write_text(json.dumps({"settings": {"grid": {"sizes": [0, 40, 300]}}}))
    for folder, tests, walk, tds in ((tmp_path, [120, 80], 30, 3), (tmp_path / "world-body", [50], 20, 1)):
        (folder / "results").mkdir(parents=True)
        for i, m in enumerate(tests):
            (folder / "results" / f"p{i}.json").write_text(json.dumps({"moves_made": m}))
        (folder / "seed-0").mkdir()
        np.savez(folder / "seed-0" / "transitions.npz", actions=np.zeros(walk, np.int64))
        for k in range(tds):
            (folder / "seed-0" / f"td-lambda={k}").mkdir()
            (folder / "seed-0" / f"td-lambda={k}" / "done.json").write_text("{}")
    assert floor.robot_moves(tmp_path) == {"tests": 250, "walks": 50, "td": 4 * 300, "total": 1500}


def test_the_real_paths_floor_counts_the_rendered_poses_and_refuses_a_fast_run(tmp_path, monkeypatch, capsys):
    """benchmarks/real_floor.py: the poses rendered without a move are the rows of the run's cached
    rendered vectors (the analytic ones are not rendered); a run on the fast path is refused by name."""
    import json
    import sys

    import numpy as np
    import pytest

    from watermaze_mj import Config
    from watermaze_mj.experiments.sampling import save_samples

    real = _module("real_floor")
    (tmp_path / "cache").mkdir()
    for name, n in (("vectors-rendered-300-0", 300), ("vectors-rendered-40-1", 40), ("vectors-analytic-500-0", 500)):
        save_samples(tmp_path / "cache" / f"{name}.npz", np.zeros((n, 3)), np.zeros((n, 54)), Config.default(), {})
    assert real.rendered_poses(tmp_path) == 340
    (tmp_path / "run.json").write_text(json.dumps({"sim": "kinematic", "camera": "analytic", "timings_s": {}}))
    monkeypatch.setattr(sys, "argv", ["real_floor.py", str(tmp_path)])
    with pytest.raises(SystemExit, match="sim='kinematic' camera='analytic'; it needs the real path"):
        real.main()
