"""Generated config files: each either fails at load with one line naming a key, or gives a maze that
runs a 20-move episode on the fast path within 10 s. Nothing hangs, nothing raises anything else."""

import math
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from watermaze_mj import ConfigError, load_config
from watermaze_mj.experiments.runner import one_episode, run
from watermaze_mj.maze import FAST, BatchedMaze
from watermaze_mj.task import Task

pytestmark = pytest.mark.xdist_group("test_config_property")

ODD = st.one_of(st.just("seven"), st.just(True), st.just([1, 2]), st.just(-1), st.just(0), st.just(1e9),
                st.just(float("nan")))


def number(low, high):
    return st.floats(low, high, allow_nan=False)


def integer(low, high):
    return st.integers(low, high)


KEYS = {
    ("room", "width"): number(9.0, 20.0),
    ("room", "depth"): number(7.0, 16.0),
    ("platform", "x"): number(0.5, 9.5),
    ("platform", "y"): number(0.5, 7.5),
    ("platform", "radius"): number(0.05, 3.0),
    ("start", "wall_margin"): number(0.3, 3.9),
    ("motion", "step"): number(0.01, 3.0),
    ("motion", "avoid_distance"): number(0.1, 1.0),
    ("motion", "avoid_beyond"): number(0.0, 100.0),
    ("motion", "turns"): st.lists(st.floats(-200, 200, allow_nan=False), min_size=4, max_size=6),
    ("rangefinder", "rays"): integer(1, 500),
    ("rangefinder", "fan"): number(1.0, 400.0),
    ("cameras", "fov"): number(1.0, 200.0),
    ("cameras", "width"): st.one_of(st.sampled_from([80, 160, 320]), integer(2, 400)),
    ("cameras", "height_px"): st.one_of(st.sampled_from([60, 120, 240]), integer(2, 400)),
    ("episode", "max_moves"): integer(0, 200),
    ("panels", "thickness"): number(0.0005, 0.2),
    ("reward", "goal"): number(-5.0, 5.0),
}


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, float) and math.isnan(v):
        return "nan"
    return repr(v)


@st.composite
def config_text(draw) -> str:
    """1 to 6 keys of plausible values (which may still make an impossible set-up); in half the
    files one of them gets an odd value instead (a string, a bool, a list, -1, 0, 1e9, nan)."""
    chosen = draw(st.lists(st.sampled_from(sorted(KEYS)), min_size=1, max_size=6, unique=True))
    odd = draw(st.one_of(st.none(), st.sampled_from(chosen)))
    sections: dict[str, list[str]] = {}
    for section, key in chosen:
        value = draw(ODD) if (section, key) == odd else draw(KEYS[(section, key)])
        sections.setdefault(section, []).append(f"{key} = {toml_value(value)}")
    return "".join(f"[{name}]\n" + "\n".join(lines) + "\n" for name, lines in sections.items())


@pytest.mark.slow
@settings(max_examples=80, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=config_text())
def test_a_config_file_fails_at_load_in_one_line_or_runs_an_episode_fast(tmp_path, text):
    path = tmp_path / "c.toml"
    path.write_text(text)
    try:
        cfg = load_config(path)
    except ConfigError as exc:
        message = str(exc)
        assert message and "\n" not in message and "config" in message, (text, message)
        return
    t0 = time.perf_counter()

    class Random:
        def act(self, node, rng):
            return int(rng.integers(5))

    with BatchedMaze(cfg, 1, FAST) as maze:
        task = Task(cfg)
        start = task.start(np.random.default_rng(0))
        (job,) = run(maze, task, [one_episode(Random(), start, np.random.default_rng(1), cap=20)])
    episode = job.results[0]
    assert 1 <= len(episode.actions) <= 20
    assert time.perf_counter() - t0 < 10, text
