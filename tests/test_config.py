"""Config: TOML in, frozen dataclasses out; impossible set-ups name the key."""

import dataclasses

import pytest

from watermaze_mj import Config, ConfigError, load_config


def test_defaults_are_the_papers():
    cfg = Config.default()
    assert (cfg.room.width, cfg.room.depth) == (10.0, 8.0)
    assert (cfg.platform.x, cfg.platform.y, cfg.platform.radius) == (7.5, 6.0, 0.8)
    assert cfg.cameras.yaws == (60.0, 0.0, -60.0) and cfg.cameras.fov == 60.0
    assert cfg.cameras.fovy == pytest.approx(46.8264, abs=1e-4)
    assert cfg.motion.turns == (30.0, 15.0, 0.0, -15.0, -30.0)
    assert cfg.motion.step == 0.5 and cfg.motion.avoid_distance == 0.4
    assert [len(w.centres) for w in cfg.panels.walls().values()] == [5, 4, 6, 3]
    assert cfg.episode.max_moves == 50


def test_config_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        Config.default().platform.x = 1.0


def test_toml_overrides_a_subset(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[platform]\nx = 2.5\ny = 2.0\n")
    cfg = load_config(path)
    assert (cfg.platform.x, cfg.platform.y, cfg.platform.radius) == (2.5, 2.0, 0.8)
    assert cfg.room == Config.default().room


def test_round_trip_through_a_dict():
    cfg = Config.default()
    assert Config.default().replace() == cfg
    assert cfg.replace(**cfg.to_dict()) == cfg


@pytest.mark.parametrize("overrides,match", [
    ({"platfrom": {"x": 1.0}}, r"unknown config key 'platfrom'; allowed keys here: room, panels"),
    ({"platform": {"radus": 1.0}}, r"unknown config key 'platform.radus'; allowed keys here: x, y, radius"),
    ({"platform": {"x": 9.5}}, r"'platform.x' = 9.5 puts the platform outside the room: allowed 0.8 <= x <= 9.2"),
    ({"platform": {"y": -1.0}}, r"'platform.y' = -1.0 puts the platform outside the room"),
    ({"platform": {"x": "far"}}, r"'platform.x' must be a finite number, got 'far'"),
    ({"panels": {"north": {"centres": [1.0, 2.9, 5.0, 7.1, 9.9]}}},
     r"'panels.north.centres\[4\]' = 9.9 with width 0.5 leaves the wall: the panel must lie within \[0, 10.0\] m"),
    ({"panels": {"east": {"centres": [1.2, 1.6, 5.0, 6.8]}}},
     r"'panels.east.centres': panels 0 and 1 overlap"),
    ({"panels": {"west": {"centres": [1, 2, 3, 4], "widths": [0.1, 0.1, 0.1, 0.1]}}},
     r"'panels': 4 red panels, but perception has only 3 red bins per camera"),
    ({"panels": {"west": {"colour": "purple"}}}, r"'panels.west.colour' is 'purple'; choose from 'green', 'yellow'"),
    ({"panels": {"west": {"widths": [1.0]}}}, r"must have the same length, got 3 and 1"),
    ({"motion": {"turns": [30, 0]}}, r"'motion.turns' must list 5 values \(one per action\)"),
    ({"cameras": {"width": 161}}, r"'cameras.width' must be an even number of pixels"),
    ({"episode": {"max_moves": 0}}, r"'episode.max_moves' must be >= 1, got 0"),
])
def test_impossible_setups_name_the_key(overrides, match):
    with pytest.raises(ConfigError, match=match) as err:
        Config.default().replace(**overrides)
    assert "\n" not in str(err.value)


def test_missing_and_invalid_files(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[platform\nx=1")
    with pytest.raises(ConfigError, match="is not valid TOML"):
        load_config(bad)


# --------------------------------------------------------------------------- one declaration per setting

import json  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from watermaze_mj import config as config_module  # noqa: E402
from watermaze_mj.config import SCALES, from_dict, settings_markdown, to_dict  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
NEW_SECTIONS = ("scale", "protocol", "sensitivity", "metrics", "strategy", "pathfinder", "segment")


def parsed(*argv):
    """The config of a command line's --config / --set options (as every command reads it)."""
    from watermaze_mj.cli import build_parser
    from watermaze_mj.commands import load_cfg

    return load_cfg(build_parser().parse_args(["render", "--pose", "5", "4", "0", "--out", "x", *argv]))


def test_docs_config_md_is_what_the_code_generates():
    assert (ROOT / "docs" / "config.md").read_text() == settings_markdown(), \
        "docs/config.md is stale: python -c 'import watermaze_mj.config as c; print(c.settings_markdown(), end=\"\")' > docs/config.md"


def test_every_setting_is_declared_with_a_type_and_a_doc():
    """Each key of every section (the world's, the learners', and the seven classes that TOML reaches) has
    one declaration: its type and a Spec with a one-line doc; the docs table lists every key."""
    table = settings_markdown()
    for where, cls, _ in config_module._sections(config_module.Config, Config.default(), ""):
        for name, hint in config_module._hints(cls).items():
            base, spec = config_module._split(hint)
            if dataclasses.is_dataclass(base):
                continue
            assert spec is not None and spec.doc and "\n" not in spec.doc, f"{where}.{name}"
            assert f"| `{name}` |" in table.split(f"## [{where}]")[1].split("## [")[0], f"{where}.{name}"
    headings = {line[4:].split("]")[0].split(".")[0] for line in table.splitlines() if line.startswith("## [")}
    assert set(NEW_SECTIONS) <= headings


EARLIER_TD = {"td": {"lam": 0.9, "lr": 0.1}}
"""The defaults of TD before the Working Memory Toolkit's lambda 0 became the default: the folder made
under them (docs/results.md labels it)."""


def test_the_record_of_the_defaults_is_the_committed_runs():
    """The new sections change no fingerprint: the committed runs' settings.json (their run fingerprints,
    from which every task's comes) are exactly what the default config makes (the earlier folders: with
    the TD defaults they were made under, and nothing else changed), so those folders resume."""
    from watermaze_mj.maze import Backends
    from watermaze_mj.pipelines.reproduce import run_settings

    for name, scale, earlier in (("quick-default", "quick", {}),
                                 ("paper-default-1seed", "paper", {}), ("paper-fast-5seeds-rl", "paper", EARLIER_TD)):
        cfg = Config.default().replace(**earlier)
        there = json.loads((ROOT / "docs" / "results" / name / "settings.json").read_text())["settings"]
        sc = getattr(cfg.scale, scale)
        here = run_settings(cfg.replace(evaluation={"episodes": sc.episodes}), sc, there["seeds"],
                            Backends(**there["backends"]), tuple(there["methods"]))
        assert here == there, name


def test_new_sections_are_recorded_only_where_they_decide_results():
    from watermaze_mj.experiments.maps import sofm_provenance
    from watermaze_mj.fingerprint import WORLD_SECTIONS

    cfg = Config.default()
    assert set(to_dict(cfg)) == {*WORLD_SECTIONS, "sofm", "graph", "td", "evaluation", "rl"}
    changed = cfg.replace(segment={"min_width": 3}, metrics={"dt": 0.1}, scale={"quick": {"episodes": 5}},
                          protocol={"train": 7}, sensitivity={"episodes": 9})
    d = to_dict(changed)
    assert d["segment"]["min_width"] == 3 and d["metrics"]["dt"] == 0.1  # they change results: recorded
    assert not {"scale", "protocol", "sensitivity", "strategy", "pathfinder"} & set(d)  # recorded by their runs
    assert from_dict(to_dict(changed, full=True)) == changed and changed.replace() == changed
    # the segmentation decides a map's vectors: a map or cached vectors of other segmentation are not reused
    assert sofm_provenance(changed, "analytic")["vectors"]["segment"]["min_width"] == 3
    assert "segment" not in sofm_provenance(cfg, "analytic")["vectors"]


def test_a_partial_section_keeps_the_rest_of_its_defaults():
    cfg = parsed("--set", "scale.quick.episodes=5", "--set", "protocol.train=100", "--set", "segment.min_area=6")
    assert cfg.scale.quick == dataclasses.replace(SCALES["quick"], episodes=5)  # quick's own defaults, not Scale's
    assert cfg.scale.paper == SCALES["paper"]
    assert cfg.protocol.train == 100 and cfg.protocol.trials == 4
    assert cfg.segment.min_area == 6 and cfg.segment.connectivity == 8
    assert type(cfg.segment).__module__ == "perception.blobs"  # the [segment] section is perception's own class


def test_a_toml_file_reaches_every_new_section(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[scale.paper]\nsizes = [0, 50]\n[protocol]\ndays = 3\n[sensitivity]\nlambdas = [0.9]\n"
                    "[metrics]\ncell = 2.0\n[strategy]\nfocal_length = [0.4, 4]\n[pathfinder]\nuse_random = false\n"
                    "[segment]\noverflow = \"leftmost\"\n")
    cfg = config_module.load_config(path)
    assert cfg.scale.paper.sizes == (0, 50) and cfg.protocol.days == 3 and cfg.sensitivity.lambdas == (0.9,)
    assert cfg.metrics.cell == 2.0 and cfg.strategy.focal_length == (0.4, 4.0)
    assert cfg.pathfinder.use_random is False and cfg.segment.overflow == "leftmost"


@pytest.mark.parametrize("key,value,message", [
    ("scale.quick.episodes", "0", "config key 'scale.quick.episodes' must be in 1..10000000, got 0"),
    ("scale.paper.sizes", "[]", "config key 'scale.paper.sizes' must list at least 1 value, got []"),
    ("scale.quick.table1_sizes", "[[4, 4, 4]]", "config key 'scale.quick.table1_sizes[0]' must list 2 values, got [4, 4, 4]"),
    ("scale.quick.table1_own_poses", "1", "config key 'scale.quick.table1_own_poses' must be true or false, got 1"),
    ("protocol.trials", "1", "config key 'protocol.trials' must be >= 2 (savings compare the first and the last), got 1"),
    ("protocol.criterion", "0.5", "config key 'protocol.criterion' must be >= 1, got 0.5"),
    ("protocol.methods", '["nope"]', "unknown method 'nope'"),
    ("sensitivity.graph", '["nodes"]', "config key 'sensitivity.graph[0]' is 'nodes'; choose from 'state', "),
    ("sensitivity.lambdas", "[0.9, 2]", "config key 'sensitivity.lambdas[1]' must be in [0, 1], got 2.0"),
    ("metrics.dt", "-1", "config key 'metrics.dt' must be > 0, got -1.0"),
    ("strategy.focal_length", "[1]", "config key 'strategy.focal_length' must list 2 values, got [1]"),
    ("strategy.chaining_quadrants", "5", "config key 'strategy.chaining_quadrants' must be in 0..4, got 5"),
    ("pathfinder.use_direct", '"yes"', "config key 'pathfinder.use_direct' must be true or false, got 'yes'"),
    ("pathfinder.centroid_max_pct", "101", "config key 'pathfinder.centroid_max_pct' must be in [0, 100] %, got 101.0"),
    ("segment.connectivity", "6", "config key 'segment.connectivity' is 6; choose from 4, 8"),
    ("segment.min_width", "0", "config key 'segment.min_width' must be >= 1, got 0"),
    ("segment.overflow", '"biggest"', "config key 'segment.overflow' is 'biggest'; choose from 'largest', 'leftmost'"),
    ("segment.nope", "1", "unknown config key 'segment.nope'; allowed keys here: min_width, min_height"),
])
def test_a_bad_value_in_a_new_section_is_one_line_and_exit_2(tmp_path, capsys, key, value, message):
    from watermaze_mj.cli import main

    assert main(["render", "--pose", "5", "4", "0", "--out", str(tmp_path), "--set", f"{key}={value}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not list(tmp_path.iterdir())


def test_segment_settings_reach_both_cameras():
    from watermaze_mj.maze import BatchedMaze, Backends

    pose = np.array([[5.0, 4.0, 0.3]])
    blind = parsed("--set", "segment.min_width=200")  # wider than an image: every blob is dropped
    for camera in ("analytic", "rendered"):
        seen = {}
        for name, cfg in (("default", Config.default()), ("blind", blind)):
            with BatchedMaze(cfg, 1, Backends("kinematic", camera)) as maze:
                maze.reset(pose)
                seen[name] = maze.vectors()
        assert np.count_nonzero(seen["default"]) > 0 and np.count_nonzero(seen["blind"]) == 0, camera


def test_metric_and_rule_settings_reach_the_measures():
    from watermaze_mj.analysis.metrics import episode_metrics
    from watermaze_mj.experiments.runner import one_episode, run
    from watermaze_mj.maze import FAST, BatchedMaze
    from watermaze_mj.task import Task

    class Random:
        def act(self, node, rng):
            return int(rng.integers(5))

    cfg = Config.default()
    with BatchedMaze(cfg, 1, FAST) as maze:
        (job,) = run(maze, Task(cfg), [one_episode(Random(), Task(cfg).start(np.random.default_rng(3)),
                                                   np.random.default_rng(4), cap=30)])
    ep = job.results[0]
    default = episode_metrics(ep, cfg)
    loose = parsed("--set", "metrics.cell=2.5", "--set", "strategy.direct_cse=1e9", "--set", "strategy.direct_heading=180",
                   "--set", "pathfinder.ipe_max=1e9", "--set", "pathfinder.heading_max=180")
    m = episode_metrics(ep, loose)
    assert default["strategy"] != "direct path" and m["strategy"] == "direct path"  # [strategy]
    assert m["coverage"] != default["coverage"]  # [metrics]: the coverage grid's cell
    assert episode_metrics(ep, cfg, rules="pathfinder")["strategy"] != "direct path"
    assert episode_metrics(ep, loose, rules="pathfinder")["strategy"] == "direct path"  # [pathfinder]


TINY_SETS = ("--set", "sofm.rows=4", "--set", "sofm.cols=4", "--set", "sofm.train_samples=300",
             "--set", "graph.walk_block=100", "--sim", "kinematic", "--camera", "analytic", "--workers", "1")


@pytest.mark.slow
def test_reproduce_takes_its_scale_from_the_config(tmp_path):
    from watermaze_mj.cli import main

    out = tmp_path / "r"
    assert main(["reproduce", "--scale", "quick", "--out", str(out), "--methods", "graph", "--no-video", "--no-table1",
                 *TINY_SETS, "--set", "scale.quick.sizes=[0, 40]", "--set", "scale.quick.episodes=3"]) == 0
    settings = json.loads((out / "settings.json").read_text())["settings"]
    assert settings["scale"]["sizes"] == [0, 40] and settings["scale"]["episodes"] == 3
    assert "scale" not in settings["config"]  # recorded once, as the run's scale
    rows = [json.loads(p.read_text()) for p in (out / "results").glob("*.json")]
    assert rows and {r["episodes"] for r in rows} == {3}
    assert {r["training_size"] for r in rows if r["method"] == "graph"} == {0, 40}


@pytest.mark.slow
def test_protocols_take_their_settings_from_the_config_and_flags_override_it(tmp_path, monkeypatch):
    from watermaze_mj.cli import main
    from watermaze_mj.commands import experiment

    base = ["probe", "--seeds", "1", *TINY_SETS, "--set", "protocol.train=0", "--set", "protocol.probe_moves=3"]
    assert main(["experiment", *base, "--out", str(tmp_path / "c")]) == 0
    recs = json.loads((tmp_path / "c" / "seed-0" / "probe.json").read_text())["records"]
    assert {r["moves_made"] for r in recs} == {3}  # protocol.probe_moves reached the protocol
    seen = []

    def run_protocol(cfg, name, out, settings, **kw):
        seen.append(settings)
        (out / "report.md").write_text("")

    monkeypatch.setattr(experiment, "run_protocol", run_protocol)
    assert main(["experiment", *base, "--out", str(tmp_path / "f"), "--probe-moves", "4", "--train", "5"]) == 0
    assert (seen[-1].probe_moves, seen[-1].train, seen[-1].days) == (4, 5, 8)  # the flags win over the config
    assert main(["experiment", *base, "--out", str(tmp_path / "f"), "--trials", "1"]) == 2


def test_the_sensitivity_study_takes_its_grid_from_the_config_and_flags_override_it(tmp_path, monkeypatch):
    from watermaze_mj.cli import main
    from watermaze_mj.commands import experiment

    seen = []
    monkeypatch.setattr(experiment, "run_sensitivity", lambda cfg, out, grid, **kw: seen.append(grid) or
                        {"readings": []})
    sets = ["--set", "sensitivity.sizes=[0, 20]", "--set", "sensitivity.episodes=2", "--set", 'sensitivity.graph=["state"]',
            "--set", "sensitivity.lambdas=[0.9]"]
    assert main(["experiment", "sensitivity", "--out", str(tmp_path), *sets]) == 0
    assert (seen[-1].sizes, seen[-1].episodes, seen[-1].graph, seen[-1].lambdas) == ((0, 20), 2, ("state",), (0.9,))
    assert main(["experiment", "sensitivity", "--out", str(tmp_path), *sets, "--episodes", "5", "--sizes", "0,30"]) == 0
    assert (seen[-1].sizes, seen[-1].episodes, seen[-1].graph) == ((0, 30), 5, ("state",))


def test_the_grid_defaults_are_the_studys_readings():
    from watermaze_mj.pipelines.sensitivity import GRAPH_READINGS, TD_LAMBDAS, TD_POLICIES, Grid

    g = Config.default().sensitivity
    assert g == Grid() and g.graph == tuple(GRAPH_READINGS) and g.lambdas == tuple(TD_LAMBDAS)
    assert g.policies == TD_POLICIES and g.sizes == SCALES["paper"].sizes


def test_the_same_table_gives_the_config_built_the_first_time(monkeypatch):
    """A config is immutable: from_dict builds the same data once (tasks rebuild theirs from the dict
    they are sent); other data, bad data and another set of registered methods are built again."""
    import copy

    from watermaze_mj.config import deep_merge

    d = Config.default().to_dict(full=True)
    first = from_dict(d)
    assert from_dict(copy.deepcopy(d)) is first and Config.default() == first
    moved = from_dict(deep_merge(d, {"platform": {"x": 2.5}}))
    assert moved.platform.x == 2.5 and first.platform.x != 2.5
    bad = deep_merge(d, {"platform": {"radius": -1.0}})
    for _ in range(2):  # a failure is not remembered as a config
        with pytest.raises(ConfigError, match="platform.radius"):
            from_dict(bad)
    loaded = []  # the key reads the methods registered so far: building a config loads no plug-in
    monkeypatch.setattr(config_module.registry, "load_plugins", lambda: loaded.append(True))
    assert from_dict(deep_merge(d, {"platform": {"x": 3.0}})).platform.x == 3.0 and loaded == []
    names = config_module.registry.names(plugins=False)
    monkeypatch.setattr(config_module.registry, "names", lambda *a, **k: (*names, "another"))
    again = from_dict(d)
    assert again is not first and again == first
