"""`watermaze sample`: poses, vectors and config in one npz; resumable; clear errors."""

import json
import shutil

import numpy as np
import pytest

from watermaze_mj import Config
from watermaze_mj.experiments import sampling
from watermaze_mj.experiments.sampling import SamplesFileError, load_samples, sample


def test_analytic_sample_file_holds_poses_vectors_and_config(tmp_path):
    out = tmp_path / "s.npz"
    sample(Config.default(), 300, out, seed=3, camera="analytic", progress=False)
    poses, vectors, meta = load_samples(out)
    assert poses.shape == (300, 3) and vectors.shape == (300, 54) and vectors.dtype == np.float32
    assert meta["config"]["platform"] == {"x": 7.5, "y": 6.0, "radius": 0.8}
    assert meta["camera"] == "analytic" and meta["seed"] == 3
    with np.load(out, allow_pickle=False) as z:  # plain arrays only
        assert sorted(z.files) == ["meta", "poses", "vectors"]
    # the random starts of docs/task.md: 0.5 m from the walls, off the platform
    assert poses[:, 0].min() >= 0.5 and poses[:, 0].max() <= 9.5
    assert np.all(np.hypot(poses[:, 0] - 7.5, poses[:, 1] - 6.0) > 0.8)


def test_same_seed_same_file(tmp_path):
    a, b = tmp_path / "a.npz", tmp_path / "b.npz"
    for out in (a, b):
        sample(Config.default(), 200, out, seed=9, camera="analytic", progress=False)
    np.testing.assert_array_equal(load_samples(a)[0], load_samples(b)[0])
    np.testing.assert_array_equal(load_samples(a)[1], load_samples(b)[1])


@pytest.mark.slow
def test_rendered_sample_resumes_from_finished_chunks(tmp_path, monkeypatch):
    monkeypatch.setattr(sampling, "CHUNK", 20)
    cfg = Config.default()
    full = tmp_path / "full.npz"
    sample(cfg, 60, full, seed=1, camera="rendered", workers=1, progress=False)
    # an interrupted run: the first chunk finished, the second was cut short
    out = tmp_path / "resumed.npz"
    parts = out.with_name(out.name + f".parts-{sampling.run_key(cfg, 60, 1, 'rendered')}")
    parts.mkdir()
    poses = sampling.draw_poses(cfg, 60, 1)
    np.save(parts / "chunk_000000.npy", load_samples(full)[1][:20] + 0)  # already done
    (parts / "chunk_000001.npy").write_bytes(b"\x93NUMPY truncated")
    sample(cfg, 60, out, seed=1, camera="rendered", workers=1, progress=False)
    np.testing.assert_array_equal(load_samples(out)[1], load_samples(full)[1])
    np.testing.assert_array_equal(load_samples(out)[0], poses)
    assert not parts.exists()


def test_unusable_files_say_why_in_one_line(tmp_path):
    good = tmp_path / "good.npz"
    sample(Config.default(), 50, good, camera="analytic", progress=False)
    truncated = tmp_path / "t.npz"
    truncated.write_bytes(good.read_bytes()[:200])
    with pytest.raises(SamplesFileError, match="cannot be read") as err:
        load_samples(truncated)
    assert "\n" not in str(err.value)
    with pytest.raises(SamplesFileError, match="does not exist"):
        load_samples(tmp_path / "missing.npz")
    other = tmp_path / "other.npz"
    with np.load(good) as z:
        meta = json.loads(str(z["meta"]))
        meta["version"] = 99
        np.savez(other, poses=z["poses"], vectors=z["vectors"], meta=np.array(json.dumps(meta)))
    with pytest.raises(SamplesFileError, match="version 99; expected 'watermaze-samples' version 1"):
        load_samples(other)


def test_unknown_camera_lists_the_choices():
    with pytest.raises(ValueError, match="unknown camera 'pinhole'; choose from 'rendered', 'analytic'"):
        sampling.vectors_of(Config.default(), np.zeros((1, 3)), camera="pinhole")


@pytest.mark.parametrize("seed", [0, 1, 7, 2**32 - 1, 2**32 + 5, 2**70 + 3])
def test_many_generators_at_once_are_numpys_seed_sequences_bit_for_bit(seed):
    """seeds.generators hashes the keys' words for all of them at once; each generator's state and draws
    are those of default_rng(SeedSequence(seed, spawn_key=key)), whatever the seed's words (one, two,
    three), the index's place in the key, 0 and the largest 32-bit index, and past it (one by one)."""
    from watermaze_mj import seeds

    idx = [0, 1, 2, 5, 999, 2**32 - 1, 2**32, 2**40 + 1]
    for key in ((2, None, 0), (3, 0, 1, 2, None), (None,), (0, None, 1)):
        fast = seeds.generators(seed, *[idx if k is None else k for k in key])
        assert len(fast) == len(idx)
        for i, g in zip(idx, fast):
            ref = seeds.generator(seed, *[i if k is None else k for k in key])
            assert g.bit_generator.state == ref.bit_generator.state
            assert np.array_equal(g.random(3), ref.random(3)) and g.integers(1 << 40) == ref.integers(1 << 40)
    assert seeds.generators(seed, 2, [], 0) == []
    with pytest.raises(ValueError, match="exactly one element"):
        seeds.generators(seed, 2, 3)


def test_test_jobs_start_and_decide_as_test_start_and_test_decisions():
    from watermaze_mj import Config
    from watermaze_mj.experiments.training import test_decisions, test_jobs, test_start
    from navigation import RandomNavigator

    cfg = Config.default()
    jobs = test_jobs(cfg, None, RandomNavigator(4), 3, 10, 14)
    for i, job in zip(range(10, 14), jobs):
        spec = next(iter(job.episodes))
        assert spec.start == test_start(cfg, 3, i)
        assert spec.rng.bit_generator.state == test_decisions(3, i).bit_generator.state
