"""Bounded input (issue 24, item 2): hostile configs, artifact headers, values and weights.

Each case of the audit is one test: a TOML config nested 1000 deep, an npz whose JSON header
nests 100,000 deep or holds 50 M characters (``--som``, ``--load``, ``--transitions``), a 10 MB
``--set`` value, a policy file of NaN weights, and ``render --pose`` outside the room. Each is
refused in one line (exit 2 on the command line) naming the file or argument, quoting at most
~80 characters of a value, and leaves nothing behind. The bounds live in
watermaze_common/limits.py; the quoting in watermaze_common/checks.py (``shown``).
"""

from __future__ import annotations

import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest

from navigation import NavigatorError, PolicyNavigator, RandomNavigator, load_navigator
from perception.sofm import SOFM
from watermaze_common import limits
from watermaze_common.artifacts import ArtifactError, read_artifact, read_header
from watermaze_common.checks import QUOTE_CHARS, check_choice, shown
from watermaze_mj.cli import main
from watermaze_mj.config import ConfigError, load_config

QUOTED = QUOTE_CHARS + 60
"""The most characters an error line may spend on a quoted value and what it says of it."""


def tree(folder: Path) -> dict[str, tuple[int, int] | None]:
    """Every file (its size and mtime in ns) and folder (None) under ``folder``, to show nothing changed."""
    return {p.relative_to(folder).as_posix(): None if p.is_dir() else (p.stat().st_size, p.stat().st_mtime_ns)
            for p in folder.rglob("*")}


def refused(capsys, argv: list[str], *words: str) -> str:
    """``main(argv)`` exits 2 with one line on stderr holding each of ``words``; that line."""
    capsys.readouterr()
    assert main(argv) == 2  # in this process: a traceback would fail the test
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, [line[:200] for line in lines]
    for word in words:
        assert word in lines[0], lines[0][:300]
    return lines[0]


# --------------------------------------------------------------------------- TOML configs


@pytest.mark.parametrize("body,depth", [
    ("[td]\nlam = " + "[" * 1000 + "]" * 1000 + "\n", 1000),  # arrays
    ("[td]\nlam = " + "{a = " * 1000 + "1" + "}" * 1000 + "\n", 1000),  # inline tables
    ("[" + ".".join(["a"] * 1000) + "]\nx = 1\n", 1000),  # a dotted table header: nested without brackets
    (".".join(["a"] * 1000) + " = 1\n", 999),  # a dotted key (its last part names the value)
], ids=["arrays", "inline-tables", "dotted-header", "dotted-key"])
def test_a_config_nested_1000_deep_is_one_line_naming_the_file(tmp_path, capsys, body, depth):
    bad = tmp_path / "deep.toml"
    bad.write_text(body)
    before = tree(tmp_path)
    line = refused(capsys, ["render", "--config", str(bad), "--pose", "5", "4", "0", "--out", str(tmp_path / "o")],
                   f"config file {str(bad)!r}", f"{depth} deep", f"at most {limits.MAX_TOML_DEPTH} levels")
    assert "Recursion" not in line
    assert tree(tmp_path) == before  # no --out folder made


def test_a_config_over_1_mib_is_refused_unread(tmp_path):
    bad = tmp_path / "big.toml"
    bad.write_text("# " + "x" * limits.MAX_TOML_BYTES + "\n")
    with pytest.raises(ConfigError, match=r"config file '.*big.toml' is larger than 1,048,576 bytes \(1 MiB\)"):
        load_config(bad)


def test_the_depth_bound_counts_tables_and_arrays_not_brackets_in_strings_or_comments():
    ok = "s = '" + "[" * 100 + "'\nt = \"" + "{" * 100 + "\"\n# " + "[" * 100 + "\nu = '''\n" + "[" * 100 + "'''\n"
    assert limits.parse_toml(ok, "t", ConfigError)["s"] == "[" * 100
    deepest = "a = " + "[" * limits.MAX_TOML_DEPTH + "]" * limits.MAX_TOML_DEPTH
    assert limits.nesting_depth(limits.parse_toml(deepest, "t", ConfigError)["a"]) == limits.MAX_TOML_DEPTH
    with pytest.raises(ConfigError, match=f"t nests tables and arrays {limits.MAX_TOML_DEPTH + 1} deep"):
        limits.parse_toml("a = [" + deepest[4:] + "]", "t", ConfigError)
    assert limits.nesting_depth(load_config().to_dict(full=True)) < limits.MAX_TOML_DEPTH // 2  # the real config


def test_a_config_value_is_quoted_short(tmp_path):
    bad = tmp_path / "long.toml"
    bad.write_text(f"[td]\nlam = \"{'x' * 100_000}\"\n")
    with pytest.raises(ConfigError) as err:
        load_config(bad)
    assert "config key 'td.lam' must be a finite number, got 'xxx" in str(err.value)
    assert "(100,000 characters)" in str(err.value) and len(str(err.value)) < 100 + QUOTED


# --------------------------------------------------------------------------- --set values


def test_a_10_mb_set_value_is_one_short_line(tmp_path, capsys):
    line = refused(capsys, ["render", "--set", "td.lam=" + "x" * 10_000_000, "--pose", "5", "4", "0",
                            "--out", str(tmp_path / "o")], "argument --set: the value of 'td.lam'", "1 MiB")
    assert len(line) < 200
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("value,words", [
    ("x" * 100_000, ["config key 'td.lam' must be a finite number, got 'xxx", "(100,000 characters)"]),
    ("[" * 1000 + "]" * 1000, ["argument --set: the value of 'td.lam' nests tables and arrays 1000 deep"]),
    ("9" * 5000, ["config key 'td.lam' must be a finite number, got '999", "(5,000 characters)"]),
], ids=["100-kB-string", "1000-deep", "5000-digits"])
def test_a_set_value_is_quoted_short(tmp_path, capsys, value, words):
    line = refused(capsys, ["render", "--set", f"td.lam={value}", "--pose", "5", "4", "0", "--out",
                            str(tmp_path / "o")], *words)
    assert len(line) < 60 + QUOTED, line[:300]


@pytest.mark.parametrize("argv,words", [
    (["render", "--set", "a" * 100_000 + ".b=1"], ["unknown config key 'aaa", "(100,000 characters)"]),
    (["render", "--seed", "x" * 100_000], ["argument --seed: expected a non-negative integer, got 'xxx"]),
    (["render", "--pose", "5", "4", "x" * 100_000], ["argument --pose: expected a number, got 'xxx"]),
    (["evaluate", "--navigator", "random", "--sim", "x" * 100_000],
     ["argument --sim: invalid choice: 'xxx", "(choose from 'physics', 'kinematic')"]),
    (["render", "y" * 100_000], ["unrecognized arguments: 'yyy", "characters)"]),
], ids=["key", "int", "float", "choice", "unrecognized"])
def test_every_quoted_argument_is_short(tmp_path, capsys, argv, words):
    if argv[0] == "render" and "--pose" not in argv:
        argv = [*argv, "--pose", "5", "4", "0"]
    line = refused(capsys, [*argv, "--out", str(tmp_path / "o")], *words)
    assert len(line) < 300 + QUOTED, line[:300]  # the list of the allowed keys may follow a key
    assert list(tmp_path.iterdir()) == []


def test_shown_quotes_at_most_80_characters_of_any_value():
    assert shown("ab") == "'ab'" and shown(2.5) == "2.5" and shown([0.6, 1]) == "[0.6, 1]"
    assert shown("x" * 10**7) == repr("x" * QUOTE_CHARS) + "... (10,000,000 characters)"
    deep: list = []
    for _ in range(100_000):  # repr would raise RecursionError
        deep = [deep]
    for value in (deep, list(range(10**6)), {"a": "y" * 1000}, 10**5000, [10**5000], np.zeros(10**6)):
        assert len(shown(value)) <= QUOTE_CHARS + 3
    with pytest.raises(ValueError, match=r"unknown camera 'zzz.*'\.\.\. \(1,000,000 characters\); choose from 'a'"):
        check_choice("camera", "z" * 10**6, ("a",))


# --------------------------------------------------------------------------- npz headers


def _npz(path: Path, meta: str) -> Path:
    np.savez_compressed(path, x=np.zeros(3), meta=np.array(meta))
    return path


def _small_som(path: Path) -> Path:
    SOFM.from_weights(np.random.default_rng(0).random((2, 2, 54))).save(path)
    return path


DEEP = '{"format": "f", "version": 1, "a": ' + "[" * 100_000 + "]" * 100_000 + "}"


@pytest.mark.parametrize("flag,what", [
    ("--som", "SOFM file"), ("--load", "navigator file"), ("--transitions", "transitions file")])
def test_an_npz_header_nested_100000_deep_is_one_line_naming_the_file(tmp_path, capsys, flag, what):
    deep = _npz(tmp_path / "deep.npz", DEEP)
    som = _small_som(tmp_path / "som.npz")
    out = tmp_path / "out"
    out.mkdir()  # evaluate makes --out before it reads the files: a folder that is there stays as it is
    navigator = {"--som": "random", "--load": "td", "--transitions": "graph"}[flag]
    argv = ["evaluate", "--navigator", navigator, flag, str(deep), "--out", str(out), "--episodes", "1",
            "--sim", "kinematic", "--camera", "analytic"] + ([] if flag == "--som" else ["--som", str(som)])
    before = tree(tmp_path)
    line = refused(capsys, argv, f"{what} {str(deep)!r}: its header nests objects and arrays 100001 deep",
                   f"at most {limits.MAX_HEADER_DEPTH} levels")
    assert "Recursion" not in line
    assert tree(tmp_path) == before


@pytest.mark.parametrize("command", ["evaluate", "video"])
@pytest.mark.parametrize("flag,navigator", [("--load", "td"), ("--transitions", "graph")])
def test_a_hostile_input_file_is_refused_before_a_folder_or_a_map_is_made(tmp_path, capsys, command, flag, navigator):
    """Without --som a map would be trained into --out (20 s on the default path): the input files' headers
    are read first, so a damaged one leaves neither the folder nor a som.npz."""
    deep = _npz(tmp_path / "deep.npz", DEEP)
    out = tmp_path / ("out" if command == "evaluate" else "t.gif")
    argv = [command, "--navigator", navigator, flag, str(deep), "--out", str(out), "--episodes", "1",
            "--sim", "kinematic", "--camera", "analytic"]
    before = tree(tmp_path)
    refused(capsys, argv, "its header nests objects and arrays 100001 deep")
    assert tree(tmp_path) == before


def test_the_header_bounds_hold_for_the_header_alone_and_in_any_reader(tmp_path):
    deep = _npz(tmp_path / "deep.npz", DEEP)
    with pytest.raises(ArtifactError, match="its header nests objects and arrays 100001 deep"):
        read_header(deep)
    with pytest.raises(NavigatorError, match="navigator file .*: its header nests"):
        load_navigator(deep)
    inner = limits.MAX_HEADER_DEPTH - 1  # the arrays inside the header's object
    deepest = '{"format": "f", "version": 1, "a": ' + "[" * inner + "]" * inner + "}"
    assert limits.nesting_depth(read_artifact(_npz(tmp_path / "ok.npz", deepest), "f", 1)[0]) == limits.MAX_HEADER_DEPTH
    deeper = '{"format": "f", "version": 1, "a": ' + "[" * (inner + 1) + "]" * (inner + 1) + "}"
    with pytest.raises(ArtifactError, match=f"nests objects and arrays {limits.MAX_HEADER_DEPTH + 1} deep"):
        read_artifact(_npz(tmp_path / "deeper.npz", deeper), "f", 1)
    brackets_in_strings = '{"format": "f", "version": 1, "a": "' + "[{" * 1000 + '\\"[["}'
    assert read_header(_npz(tmp_path / "s.npz", brackets_in_strings))["a"].startswith("[{[{")


def _long_header(path: Path, chars: int) -> Path:
    """An npz whose ``meta`` is a JSON string of ``chars`` characters, written in pieces (as small on disk
    as the audit's: a string of one repeated character compresses ~200 times)."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as z:
        with z.open("x.npy", "w") as f:
            np.lib.format.write_array(f, np.zeros(3))
        with z.open("meta.npy", "w", force_zip64=True) as f:
            np.lib.format.write_array_header_1_0(f, {"descr": f"<U{chars}", "fortran_order": False, "shape": ()})
            f.write('"'.encode("utf-32-le"))
            piece = ("x" * 1_000_000).encode("utf-32-le")
            for _ in range((chars - 2) // 1_000_000):
                f.write(piece)
            f.write(("x" * ((chars - 2) % 1_000_000) + '"').encode("utf-32-le"))
    return path


def _refused_in_bounded_memory(path: Path) -> None:
    tracemalloc.start()
    try:
        with pytest.raises(NavigatorError, match=r"navigator file '.*' has a header of [\d,]+ bytes \(about "
                                                 r"[\d,]+ characters\); at most 1,000,000 characters"):
            load_navigator(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 4 << 20, peak  # the header is never loaded (the audit: 837 MB)


def test_an_npz_header_over_the_bound_is_refused_before_it_is_loaded(tmp_path):
    _refused_in_bounded_memory(_long_header(tmp_path / "long.npz", 5 * limits.MAX_HEADER_CHARS))


@pytest.mark.slow
def test_an_npz_header_of_50_m_characters_is_refused_in_bounded_memory(tmp_path, capsys):
    long = _long_header(tmp_path / "long.npz", 50_000_000)
    assert long.stat().st_size < 2 << 20
    _refused_in_bounded_memory(long)
    before = tree(tmp_path)
    refused(capsys, ["evaluate", "--navigator", "ppo", "--load", str(long), "--out", str(tmp_path), "--episodes", "1",
                     "--sim", "kinematic", "--camera", "analytic"], f"navigator file {str(long)!r} has a header of")
    assert tree(tmp_path) == before


# --------------------------------------------------------------------------- saved weights


def test_a_ppo_policy_of_nan_weights_is_refused_naming_the_file_and_the_array(tmp_path, capsys):
    good = PolicyNavigator("ppo", "normalised", [np.zeros((5, 54))], [np.zeros(5)], "tanh")
    good.save(tmp_path / "good.npz")
    weights = dict(np.load(tmp_path / "good.npz", allow_pickle=False))
    weights["W0"] = np.full((5, 54), np.nan)
    bad = tmp_path / "nan.npz"
    np.savez_compressed(bad, **weights)
    with pytest.raises(NavigatorError, match=r"navigator file '.*nan.npz': array 'W0' holds NaN or inf"):
        load_navigator(bad)
    before = tree(tmp_path)
    refused(capsys, ["evaluate", "--navigator", "ppo", "--load", str(bad), "--out", str(tmp_path), "--episodes", "1",
                     "--sim", "kinematic", "--camera", "analytic"], f"{str(bad)!r}: array 'W0' holds NaN or inf")
    assert tree(tmp_path) == before
    with pytest.raises(NavigatorError, match="layer 0: the weights or biases hold NaN or inf"):
        PolicyNavigator("ppo", "normalised", [np.zeros((5, 54))], [np.full(5, np.inf)], "tanh")


class _Weighted(RandomNavigator):
    """A navigator of one's own with a float array its ``ARRAYS`` does not describe."""

    kind = "weighted-test"

    def __init__(self, n_nodes=None):
        super().__init__(n_nodes)
        self.w = np.zeros(3)

    def _arrays(self):
        return {"w": self.w}


def test_every_saved_navigator_array_is_checked_finite_on_load(tmp_path):
    nav = _Weighted()
    nav.w[:] = [1.0, np.nan, 2.0]
    nav.save(tmp_path / "w.npz")
    with pytest.raises(NavigatorError, match=r"navigator file '.*w.npz': array 'w' holds NaN or inf"):
        _Weighted.load(tmp_path / "w.npz")
    nav.w[:] = [1.0, 3.0, 2.0]
    nav.save(tmp_path / "w.npz")
    assert _Weighted.load(tmp_path / "w.npz").w.tolist() == [1.0, 3.0, 2.0]


# --------------------------------------------------------------------------- render --pose


def test_render_pose_outside_the_room_says_the_heading_in_degrees(tmp_path, capsys):
    out = tmp_path / "o"
    line = refused(capsys, ["render", "--pose", "50", "4", "90", "--out", str(out)],
                   "--pose 50 4 90 (x m, y m, heading degrees) is outside the room: allowed 0.17 <= x <= 9.83")
    assert "1.57" not in line
    assert not out.exists()
