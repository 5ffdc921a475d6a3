"""One of each: the one artifact format (watermaze_common/artifacts.py), the one digest
(watermaze_mj/fingerprint.py) and the one choice check (watermaze_common/checks.py)."""

from __future__ import annotations

import hashlib
import json
import os
import re
from pathlib import Path

import numpy as np
import pytest

from navigation import GraphNavigator, NavigatorError
from perception import PerceptionError
from perception.sofm import SOFM
from watermaze_common import checks
from watermaze_common.artifacts import Array, ArtifactError, read_artifact, read_header, write_artifact
from watermaze_mj import Config, fingerprint
from watermaze_mj.errors import InputError, OutputError
from watermaze_mj.experiments import sampling, training

ROOT = Path(__file__).resolve().parent.parent


# --------------------------------------------------------------------------- the layout


def test_an_artifact_is_its_arrays_unchanged_and_one_json_header_under_meta(tmp_path):
    arrays = {"a": np.arange(6, dtype=np.int16).reshape(2, 3), "b": np.array([0.1, np.pi], np.float32)}
    for compressed in (True, False):
        path = tmp_path / f"x-{compressed}.npz"
        write_artifact(path, "test format", 3, {"n": 2, "note": "é"}, arrays, compressed)
        with np.load(path, allow_pickle=False) as z:
            assert z.files == ["a", "b", "meta"]  # the arrays as given, the header last
            for k, v in arrays.items():
                assert z[k].dtype == v.dtype and z[k].tobytes() == v.tobytes()
            assert json.loads(str(z["meta"])) == {"format": "test format", "version": 3, "n": 2, "note": "é"}
        header, back = read_artifact(path, "test format", 3, {"a": Array((2, 3), np.integer), "b": Array(("n",))})
        assert header == {"n": 2, "note": "é"} and back.keys() == arrays.keys()
        assert read_header(path) == {"format": "test format", "version": 3, "n": 2, "note": "é"}
        assert [p.name for p in tmp_path.iterdir() if ".tmp" in p.name] == []


def test_the_array_of_the_header_s_name_is_refused(tmp_path):
    for name in ("meta", "header"):
        with pytest.raises(ValueError, match=f"may not be called '{name}'"):
            write_artifact(tmp_path / "x.npz", "f", 1, {}, {name: np.zeros(2)})
    assert list(tmp_path.iterdir()) == []


def test_a_failed_write_leaves_neither_the_file_nor_a_temporary_one(tmp_path, monkeypatch):
    def full(fh, **arrays):
        fh.write(b"partial")
        raise OSError(28, os.strerror(28))

    monkeypatch.setattr(np, "savez_compressed", full)
    for error, write in [(NavigatorError, lambda p: GraphNavigator(4).save(p)),
                         (OutputError, lambda p: training.save_transitions(p, _transitions()))]:
        with pytest.raises(error, match=f"cannot write '.*x.npz': {os.strerror(28)}"):
            write(tmp_path / "x.npz")
        assert list(tmp_path.iterdir()) == []

    def interrupted(fh, **arrays):
        fh.write(b"partial")
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez", interrupted)
    with pytest.raises(KeyboardInterrupt):
        SOFM.from_weights(np.zeros((2, 2, 3))).save(tmp_path / "m.npz")
    assert list(tmp_path.iterdir()) == []


def _transitions() -> training.Transitions:
    n = 4
    return training.Transitions(np.arange(n), np.zeros(n, np.int64), np.arange(n), np.zeros((n, 3)),
                                np.ones((n, 3)), np.zeros(n, bool), np.full(n, 0.5), np.zeros(n, np.int64),
                                meta={"n": n, "note": "x"})


# --------------------------------------------------------------------------- the one reader's checks


def _write(path, header, **arrays):
    np.savez(path, **arrays, meta=np.array(json.dumps(header)))


@pytest.mark.parametrize("make, message", [
    (lambda p: None, "samples file 'P' does not exist"),
    (lambda p: p.mkdir(), "samples file 'P' is a folder, not a file"),
    (lambda p: p.write_bytes(b"PK\x03\x04 cut"), "samples file 'P' cannot be read: truncated or corrupt, or not a "
                                                 "samples file at all"),
    (lambda p: np.save(open(p, "wb"), np.zeros(3)), "'P' is not a samples file: not an .npz archive"),
    (lambda p: np.savez(p, poses=np.zeros((1, 3))), "'P' is not a samples file: it has no 'meta' header"),
    (lambda p: np.savez(p, meta=np.array("{")), "samples file 'P' has a corrupt header"),
    (lambda p: np.savez(p, meta=np.array(["{}"])), "samples file 'P' has a malformed header: not a 0-d unicode"),
    (lambda p: np.savez(p, meta=np.array("[1]")), "samples file 'P' has a malformed header: JSON list"),
    (lambda p: _write(p, {"format": "watermaze-mj/sofm", "version": 1}),
     "'P' is not a samples file: its format is 'watermaze-mj/sofm', expected 'watermaze-samples'"),
    (lambda p: _write(p, {"format": "watermaze-samples", "version": 99}),
     "samples file 'P' is format 'watermaze-samples' version 99; expected 'watermaze-samples' version 1"),
    (lambda p: _write(p, {"format": "watermaze-samples", "version": 1}, poses=np.zeros((2, 3))),
     "samples file 'P' lacks the array 'vectors': a damaged or foreign file"),
    (lambda p: _write(p, {"format": "watermaze-samples", "version": 1, "n": 3}, poses=np.zeros((2, 3)),
                      vectors=np.zeros((2, 54))),
     "samples file 'P': array 'poses' has shape (2, 3), expected (n, 3) = (3, 3)"),
    (lambda p: _write(p, {"format": "watermaze-samples", "version": 1}, poses=np.zeros((2, 3)),
                      vectors=np.zeros((3, 54))),
     "samples file 'P': array 'vectors' has shape (3, 54), expected (n, 54) = (2, 54)"),
])
def test_every_problem_of_a_file_is_one_line_naming_it(tmp_path, make, message):
    path = tmp_path / "s.npz"
    make(path)
    with pytest.raises(sampling.SamplesFileError) as err:
        sampling.load_samples(path)
    assert isinstance(err.value, InputError) and "\n" not in str(err.value)
    assert str(err.value).startswith(message.replace("P", str(path)))


def test_array_specs_bind_named_sizes_and_check_dtype_and_values(tmp_path):
    path = tmp_path / "x.npz"
    write_artifact(path, "f", 1, {"rows": 2}, {"w": np.zeros((2, 5)), "v": np.array([-1, 2]), "s": np.zeros(5)})
    read_artifact(path, "f", 1, {"w": Array(("rows", "k")), "s": Array(("k",), np.floating, finite=True)})
    with pytest.raises(ArtifactError, match=re.escape("array 'v' has shape (2,), expected (k,) = (5,)")):
        read_artifact(path, "f", 1, {"w": Array(("rows", "k")), "v": Array(("k",))})
    with pytest.raises(ArtifactError, match=re.escape("array 'w' has shape (2, 5), expected (any,)")):
        read_artifact(path, "f", 1, {"w": Array((None,))})
    with pytest.raises(ArtifactError, match="array 'v' is int64, expected floats"):
        read_artifact(path, "f", 1, {"v": Array(dtype=np.floating)})
    with pytest.raises(ArtifactError, match="array 'v' holds negative values"):
        read_artifact(path, "f", 1, {"v": Array(nonnegative=True)})
    with pytest.raises(ArtifactError, match="array 'x' is float64, expected float32"):
        write_artifact(path, "f", 1, {}, {"x": np.full(2, np.inf)})
        read_artifact(path, "f", 1, {"x": Array(dtype=np.float32, finite=True)})
    with pytest.raises(ArtifactError, match="array 'x' holds NaN or inf"):
        read_artifact(path, "f", 1, {"x": Array(dtype=np.float64, finite=True)})


def test_each_package_gets_its_own_error_class_from_the_one_reader(tmp_path):
    missing = tmp_path / "none.npz"
    for load, error in [(GraphNavigator.load, NavigatorError), (SOFM.load, PerceptionError),
                        (training.load_transitions, InputError), (sampling.load_samples, InputError)]:
        with pytest.raises(error, match="does not exist"):
            load(missing)


def test_old_recorded_fingerprints_are_read_from_both_header_keys(tmp_path):
    old = tmp_path / "old.npz"
    np.savez_compressed(old, header=np.array(json.dumps({"format": "watermaze-mj navigator", "version": 1,
                                                         "provenance": {"fingerprint": "abc"}})))
    new = tmp_path / "new.npz"
    GraphNavigator(2).save(new, provenance={"fingerprint": "def"})
    assert fingerprint.recorded(old) == "abc" and fingerprint.recorded(new) == "def"
    (tmp_path / "junk.npz").write_bytes(b"junk")
    assert fingerprint.recorded(tmp_path / "junk.npz") is None
    assert fingerprint.recorded(tmp_path / "absent.npz") is None


def test_the_leaf_holds_the_only_npz_readers_and_writers_of_the_product():
    """No module of the product but watermaze_common/artifacts.py calls np.load or np.savez on an
    artifact (the rendered chunks of sampling.py are plain .npy files)."""
    offenders = []
    for package in ("watermaze_mj", "perception", "navigation"):
        for path in (ROOT / package).rglob("*.py"):
            text = path.read_text()
            if re.search(r"np\.savez|np\.load\(|json\.loads\(str\(", text):
                offenders.append(path.relative_to(ROOT).as_posix())
    assert offenders == ["watermaze_mj/experiments/sampling.py"]  # its .npy chunks, np.load(f) of one
    text = (ROOT / "watermaze_mj/experiments/sampling.py").read_text()
    assert "np.savez" not in text and text.count("np.load(") == 1


# --------------------------------------------------------------------------- the one digest


def test_one_digest_gives_the_values_recorded_before():
    """The values the three digests gave (fingerprint.digest, training.sofm_id, before run_key
    joined them): recorded fingerprints and the SOFM digests in transitions and navigator files
    made before are still recognised."""
    W = np.arange(2 * 3 * 4, dtype=np.float64).reshape(2, 3, 4) / 7.0
    assert training.sofm_id(SOFM.from_weights(W)) == {"rows": 2, "cols": 3, "digest": "332ff93e46b9bf21"}
    assert fingerprint.digest(W) == hashlib.sha256(W.tobytes()).hexdigest()[:16]
    assert fingerprint.digest(np.asfortranarray(W)) == fingerprint.digest(W)  # C order, whatever the layout
    assert fingerprint.digest({"b": [1, 2.5, "x"], "a": None}) == "cacedc786abc936f"
    assert fingerprint.digest(b"abc") == hashlib.sha256(b"abc").hexdigest()[:16]
    cfg = Config.default()
    assert sampling.run_key(cfg, 100, 3, "rendered") == fingerprint.digest(
        {"config": {k: v for k, v in fingerprint.to_dict(cfg).items() if k in sampling.VECTOR_SECTIONS},
         "n": 100, "seed": 3, "camera": "rendered"})
    assert sampling.run_key(cfg, 100, 3, "rendered") != sampling.run_key(cfg, 100, 4, "rendered")


def test_no_module_but_fingerprint_computes_a_digest():
    users = [p.relative_to(ROOT).as_posix() for pkg in ("watermaze_mj", "perception", "navigation",
                                                         "watermaze_common")
             for p in (ROOT / pkg).rglob("*.py") if "hashlib" in p.read_text()]
    assert users == ["watermaze_mj/fingerprint.py"]


def test_chunks_of_another_sampling_run_are_named_and_not_used(tmp_path, capsys, monkeypatch):
    """A resume folder of other settings (or of the digest before the one digest) is not
    silently reused: the run says so and renders its own chunks."""
    out = tmp_path / "s.npz"
    stale = out.with_name(out.name + ".parts-c42d53943044bf0b")  # run_key's value before the one digest
    stale.mkdir()
    rendered = []
    monkeypatch.setattr(sampling, "run_ordered", lambda fn, tasks, *a, on_done, **k: [
        on_done(i, np.zeros((len(t[0]), 54), np.float32)) or rendered.append(i) for i, t in enumerate(tasks)])
    sampling.vectors_of(Config.default(), np.zeros((3, 3)), "rendered", 1,
                        out.with_name(out.name + ".parts-" + sampling.run_key(Config.default(), 3, 0, "rendered")),
                        progress=False)
    err = capsys.readouterr().err
    assert f"{str(stale)!r} holds the chunks of another sampling run" in err and rendered == [0]


# --------------------------------------------------------------------------- the one choice check


def test_one_choice_check_lists_the_choices_in_their_order_with_each_package_s_error():
    assert checks.check_choice("camera", "analytic", ("rendered", "analytic")) == "analytic"
    with pytest.raises(ValueError, match=r"^unknown camera 'fast'; choose from 'rendered', 'analytic'$"):
        checks.check_choice("camera", "fast", ("rendered", "analytic"))
    with pytest.raises(ValueError, match=r"^unknown connectivity 6; choose from 4, 8$"):
        checks.check_choice("connectivity", 6, (4, 8))
    with pytest.raises(KeyError, match="unknown scale"):
        checks.check_choice("scale", ["quick"], {"quick": 1, "paper": 2}, KeyError)  # unhashable: refused
    with pytest.raises(ValueError, match="choose from 'a'"):
        checks.check_choice("x", np.array([1, 2]), ("a",))
    from watermaze_mj.config import check_choice as config_check
    from navigation.base import check_choice as navigation_check

    with pytest.raises(InputError, match="unknown sim 'x'; choose from 'physics', 'kinematic'"):
        config_check("sim", "x", ("physics", "kinematic"))
    with pytest.raises(NavigatorError, match="unknown update 'x'; choose from 'move', 'episode'"):
        navigation_check("update", "x", ("move", "episode"))
    with pytest.raises(PerceptionError, match="unknown mode 'x'; choose from 'batch', 'online'"):
        SOFM(2, 2, mode="x")


def test_no_module_builds_the_choose_from_list_itself():
    """The one checker (watermaze_common/checks.py) writes every ``choose from 'a', 'b'`` list;
    only ``_gl.py`` words its own (``MUJOCO_GL='x' is not allowed; choose from egl, ...``: an
    environment variable, read before any of the project is imported)."""
    pattern = re.compile(r"choose from \{(?!(checks\.)?listed\()")
    users = sorted(p.relative_to(ROOT).as_posix() for pkg in ("watermaze_mj", "perception", "navigation",
                                                               "watermaze_common")
                   for p in (ROOT / pkg).rglob("*.py") if pattern.search(p.read_text()))
    assert users == ["watermaze_mj/_gl.py"]
