"""The one registry of methods (watermaze_mj/methods.py): every registered method runs in every
consumer on a tiny budget, a method of another package joins without a line of the project changed,
and the lists that used to be kept apart are the registry's."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from watermaze_mj import Config, methods as registry
from watermaze_mj.cli import main
from watermaze_mj.errors import InputError
from watermaze_mj.maze import FAST
from watermaze_mj.pipelines.reproduce import Scale, reproduce
from watermaze_mj.reports.fig6 import read_fig6_csv

from conftest import RL_WORKER, made_once

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "least_tried"
CFG = Config.default().replace(sofm={"rows": 4, "cols": 4, "train_samples": 300}, graph={"walk_block": 50},
                               episode={"max_moves": 12})
"""A tiny budget: whether each method runs in each consumer is what these tests ask, not how well it does (an
episode of at most 12 moves: the videos film one frame per move, two renders each)."""
TINY = Scale(sizes=(0, 60), episodes=4, table1_vectors=200, table1_sizes=((3, 3),))
FAST_ARGS = ["--sim", "kinematic", "--camera", "analytic"]


def _reproduce_every_method(out: Path) -> None:
    reproduce(CFG, TINY, out, backends=FAST, workers=1, video=False, table1=False, progress=False,
              methods=registry.names(learners=True))


@pytest.fixture(scope="session")
def everything(tmp_path_factory, request):
    """One tiny reproduction of every registered learner (the deep-RL ones included), made once for
    both xdist workers (conftest.made_once); the tests read it and write elsewhere."""
    return made_once(tmp_path_factory, request, "every-method", _reproduce_every_method)


@pytest.mark.slow
@RL_WORKER
def test_every_registered_method_has_a_fig6_point_a_report_row_and_a_figure_label(everything):
    out = everything
    rows = read_fig6_csv(out / "fig6.csv")
    learners = registry.names(learners=True)
    assert {(r["method"], r["training_size"]) for r in rows} == \
        {(m, n) for m in learners for n in TINY.sizes} | {(b, 0) for b in registry.BASELINES}
    report = (out / "report.md").read_text()
    for name, m in registry.methods().items():
        assert f"| {name} | {m.observes} | {m.budget} |" in report, name  # "What each method observes"
        if m.learner:
            assert f"{name}: mean moves [95 % CI]" in report, name  # the Fig. 6 table's column


@pytest.mark.slow
@RL_WORKER
@pytest.mark.parametrize("name", registry.names())
def test_evaluate_and_video_run_every_registered_method_from_the_files_it_needs(name, everything, tmp_path, capsys):
    out = everything
    seed_dir, m = out / "seed-0", registry.get(name)
    files = {"transitions": ["--transitions", str(seed_dir / "transitions.npz")],
             "td": ["--load", str(seed_dir / "td" / "td-60.npz")],
             "sb3": ["--load", str(seed_dir / name / f"{name}-60.npz")],
             "own": ["--load", str(seed_dir / name / f"{name}-60.npz")]}
    args = [a for need in m.needs for a in files[need]]
    som = ["--som", str(seed_dir / "som.npz")] if m.reads_node else []
    common = [*args, *som, *FAST_ARGS, "--set", "sofm.rows=4", "--set", "sofm.cols=4", "--set", "graph.walk_block=50",
              "--set", "episode.max_moves=12"]
    assert main(["evaluate", "--navigator", name, "--episodes", "3", "--out", str(tmp_path), *common]) == 0
    assert (tmp_path / f"evaluate-{name}.json").exists()
    assert not (tmp_path / "som.npz").exists()  # a map is given, or the method reads none
    # .mp4: a GIF's frames are each quantised to 256 colours (~30 ms a frame); GIFs: tests/test_reports.py
    assert main(["video", "--navigator", name, "--episodes", "1", "--out", str(tmp_path / "t.mp4"), *common]) == 0
    assert (tmp_path / "t.mp4").stat().st_size > 0


def test_a_method_that_needs_a_file_says_which_and_one_that_needs_none_refuses_one(tmp_path, capsys):
    (tmp_path / "none.npz").write_bytes(b"")  # files that exist: the method's needs are checked first
    (tmp_path / "x.npz").write_bytes(b"")
    assert main(["evaluate", "--navigator", "hybrid", "--out", str(tmp_path), *FAST_ARGS,
                 "--transitions", str(tmp_path / "none.npz")]) == 2
    assert main(["evaluate", "--navigator", "mdp", "--out", str(tmp_path), *FAST_ARGS]) == 2
    assert main(["evaluate", "--navigator", "random", "--load", str(tmp_path / "x.npz"), "--out", str(tmp_path), *FAST_ARGS]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 3
    assert err[0].endswith("--navigator hybrid needs --load FILE.npz (a TD checkpoint from `watermaze train-td`)")
    assert "--transitions FILE.npz" in err[1] and "needs" in err[1]
    assert not (tmp_path / "som.npz").exists()  # refused before any map was trained
    assert "--navigator random takes no files, not --load" in err[2]


def test_the_random_policy_and_the_oracle_run_without_a_map(tmp_path):
    for name in registry.BASELINES:
        assert main(["evaluate", "--navigator", name, "--episodes", "2", "--out", str(tmp_path), *FAST_ARGS]) == 0
    assert not (tmp_path / "som.npz").exists()  # neither reads a node: no map trained


def test_an_unknown_method_lists_the_registered_ones(capsys):
    assert main(["evaluate", "--navigator", "nope", "--out", "x"]) == 2
    err = capsys.readouterr().err
    assert all(f"'{n}'" in err for n in registry.names()) and "module:Class" in err
    with pytest.raises(InputError, match="cannot import 'no_such_module'"):
        registry.get("no_such_module:Nav")
    with pytest.raises(InputError, match="is a baseline"):
        reproduce(CFG, TINY, Path("unused"), methods=("graph", "random"))


def test_the_lists_kept_apart_before_are_the_registrys():
    from watermaze_mj.reports import fig6

    assert dict(fig6.COLOURS) == {n: m.colour for n, m in registry.methods().items()}
    assert len(set(fig6.COLOURS.values())) == len(fig6.COLOURS)  # one colour each
    assert registry.default_methods() == ("graph", "td", "hybrid", "mdp")
    for m in registry.methods().values():
        cls = m.navigator_class()
        assert ("pose" in m.reads) == bool(getattr(cls, "uses_pose", False)), m.name
        assert ("moves_left" in m.reads) == bool(getattr(cls, "uses_moves_left", False)), m.name


def test_a_navigator_class_describes_its_own_record():
    from navigation import Navigator

    class Counter(Navigator):
        """Acts by counting."""
        kind, learns, uses_moves_left = "counter", "transitions", True

        def act(self, node, rng):
            return 0

    m = registry.from_class(Counter, "a test")
    assert (m.name, m.learns, m.reads, m.needs, m.observes) == \
        ("counter", "transitions", ("node", "moves_left"), ("transitions",), "Acts by counting.")
    Counter.learns = "sb3"
    with pytest.raises(InputError, match="learns 'sb3' is the built-in"):
        registry.from_class(Counter, "a test")


PLUGIN_TOML = """\
[sofm]
rows = 4
cols = 4
train_samples = 300
[graph]
walk_block = 50
[scale.quick]
sizes = [0, 10, 100]
episodes = 4
"""
"""The quick scale made tiny through the config file, as a user would shrink it: the plug-in's property is
that it runs in `reproduce` and reaches fig6.csv, the report and the legend, not the budget it runs at."""


def _install_example(tmp_path: Path) -> Path:
    """The example navigator built as a package of its own in a temporary folder and installed there."""
    src = tmp_path / "src"
    shutil.copytree(EXAMPLE, src, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
    site = tmp_path / "site"
    pip = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
                          "--target", str(site), str(src)], capture_output=True, text=True, timeout=300)
    assert pip.returncode == 0, pip.stderr[-2000:]  # what pip said, not only its exit status
    return site


@pytest.mark.slow
def test_a_navigator_of_another_package_runs_in_reproduce_without_a_line_of_the_project_changed(tmp_path):
    """examples/least_tried, installed as a package of its own, registered by its entry point alone."""
    tracked = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT, capture_output=True,
                             text=True).stdout
    site = _install_example(tmp_path)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")])}
    out = tmp_path / "out"
    (tmp_path / "tiny.toml").write_text(PLUGIN_TOML)
    proc = subprocess.run([sys.executable, "-m", "watermaze_mj.cli", "reproduce", "--scale", "quick", *FAST_ARGS,
                           "--config", str(tmp_path / "tiny.toml"), "--methods", "least-tried", "--no-video",
                           "--no-table1", "--out", str(out)],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = read_fig6_csv(out / "fig6.csv")
    assert {r["training_size"] for r in rows if r["method"] == "least-tried"} == {0, 10, 100}
    report = (out / "report.md").read_text()
    assert "least-tried: mean moves [95 % CI]" in report
    assert "| least-tried | the SOFM node (random-walk tries and platform hits per node and action) |" in report
    legend = subprocess.run([sys.executable, "-c", (
        "import sys; from watermaze_mj import Config; "
        "from watermaze_mj.reports.fig6 import aggregate, fig6_figure, read_fig6_csv; "
        "f = fig6_figure(aggregate(read_fig6_csv(sys.argv[1]), 50), Config.default()); "
        "print('|'.join(t.get_text() for t in f.axes[0].get_legend().get_texts()))"), str(out / "fig6.csv")],
        env=env, capture_output=True, text=True, timeout=120)
    assert "least tried (example plug-in)" in legend.stdout.strip().split("|"), legend.stderr[-2000:]
    assert subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT, capture_output=True,
                          text=True).stdout == tracked  # the run changed no file of the project


def test_a_navigator_named_as_module_class_is_registered_from_its_class(tmp_path):
    sys.path.insert(0, str(EXAMPLE))
    try:
        m = registry.get("least_tried:LeastTriedNavigator")
        assert (m.name, m.learns, m.origin) == ("least-tried", "transitions", "named on the command line")
        assert registry.label("least-tried") == "least tried (example plug-in)"
        from watermaze_mj.experiments.navigators import Sources, navigator
        from watermaze_mj.experiments.training import collect_transitions, save_transitions
        from watermaze_mj.experiments.maps import train_sofm

        som = train_sofm(CFG, 0, "analytic")
        save_transitions(tmp_path / "t.npz", collect_transitions(CFG, som, 200, 0, FAST))
        nav = navigator(m, CFG, som, 0, 200, Sources(tmp_path / "t.npz"))
        assert nav.tries.sum() == 200 and not nav.learning  # told every transition, then tested
        assert np.array_equal(nav.tries > 0, nav.tries.astype(bool))
    finally:
        sys.path.remove(str(EXAMPLE))
        registry._REGISTRY.pop("least-tried", None)


@pytest.mark.slow
@RL_WORKER
@pytest.mark.parametrize("protocol", ["reversal", "probe", "dmp"])
def test_every_registered_learner_runs_beside_each_protocols_own_navigators(protocol, tmp_path):
    from watermaze_mj.pipelines.protocols import ProtocolSettings, run_protocol

    learners = registry.names(learners=True)
    st = ProtocolSettings(train=60, baseline=2, after=3, window=2, probe_moves=4, days=2, trials=2, methods=learners)
    plain = ProtocolSettings(**{**st.__dict__, "methods": ()})
    a = run_protocol(CFG, protocol, tmp_path / "a", seeds=1, settings=st, backends=FAST, workers=1, progress=False)
    b = run_protocol(CFG, protocol, tmp_path / "b", seeds=1, settings=plain, backends=FAST, workers=1, progress=False)
    ra = __import__("json").loads((tmp_path / "a" / "seed-0" / f"{protocol}.json").read_text())
    rb = __import__("json").loads((tmp_path / "b" / "seed-0" / f"{protocol}.json").read_text())
    own = {r["navigator"] for r in rb["records"]}
    added = {r["navigator"] for r in ra["records"]} - own
    assert added == {f"{m} (added)" if m in own else m for m in learners}
    # the protocol's own navigators are untouched by the added ones (their own streams)
    assert [r for r in ra["records"] if r["navigator"] in own] == rb["records"]
    assert a["summary"] is not None and b["summary"] is not None


@pytest.mark.slow
@RL_WORKER
def test_every_registered_learner_runs_beside_the_sensitivity_readings(tmp_path):
    from watermaze_mj.pipelines.sensitivity import Grid, run_sensitivity

    grid = Grid(sizes=(0, 40), episodes=3, graph=("state",), lambdas=(0.9,), policies=("softmax",))
    learners = registry.names(learners=True)
    run_sensitivity(CFG, tmp_path / "a", seeds=1, backends=FAST, grid=Grid(**{**grid.__dict__, "methods": learners}),
                    workers=1, progress=False)
    run_sensitivity(CFG, tmp_path / "b", seeds=1, backends=FAST, grid=grid, workers=1, progress=False)
    a, b = read_fig6_csv(tmp_path / "a" / "fig6.csv"), read_fig6_csv(tmp_path / "b" / "fig6.csv")
    assert {(r["method"], r["training_size"]) for r in a} - {(r["method"], r["training_size"]) for r in b} == \
        {(m, n) for m in learners for n in grid.sizes}
    assert [r for r in a if r["method"] not in learners] == b  # the readings' rows are unchanged by the added ones
    assert "methods" not in __import__("json").loads((tmp_path / "b" / "settings.json").read_text())["settings"]["grid"]
    # a grid without the default reading runs no world reading, and its report says so
    assert not list((tmp_path / "b").glob("world-*")) and "Not run: the world readings" in (tmp_path / "b" / "report.md").read_text()
