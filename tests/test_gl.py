"""Headless OpenGL: EGL by default, OSMesa as the fallback, clear errors otherwise."""

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

SNIPPET = """
import sys, numpy as np, watermaze_mj as wm
maze = wm.WaterMaze(seed=0)
np.save(sys.argv[1], maze.reset(pose=(5.0, 4.0, 1.0)).images)
maze.close()
import os; print(os.environ["MUJOCO_GL"])
"""


def render_with(gl, path):
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    if gl:
        env["MUJOCO_GL"] = gl
    return subprocess.run([sys.executable, "-c", SNIPPET, str(path)], env=env, capture_output=True, text=True,
                          timeout=120)


def osmesa_available():
    import ctypes.util

    return ctypes.util.find_library("OSMesa") is not None


@pytest.mark.slow
def test_unset_mujoco_gl_chooses_a_headless_backend(tmp_path):
    res = render_with(None, tmp_path / "a.npy")
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() in ("egl", "osmesa")


@pytest.mark.slow
@pytest.mark.skipif(not osmesa_available(), reason="libosmesa6 is not installed (make system-deps installs it)")
def test_osmesa_renders_the_same_pixels_as_egl(tmp_path):
    a, b = render_with("egl", tmp_path / "egl.npy"), render_with("osmesa", tmp_path / "osmesa.npy")
    assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
    egl, osm = np.load(tmp_path / "egl.npy"), np.load(tmp_path / "osmesa.npy")
    assert np.mean(egl != osm) < 0.001


def test_a_bogus_mujoco_gl_is_one_clear_line(tmp_path):
    res = render_with("wayland-nope", tmp_path / "x.npy")
    assert res.returncode != 0
    assert "MUJOCO_GL='wayland-nope' is not allowed; choose from egl, osmesa, glfw" in res.stderr
