"""The one place that owns OpenGL: offscreen renderers for the robot's three cameras and the map.

Rendering uses fast settings (docs/ARCHITECTURE.md, "Rendering"): no shadows,
no multisampling, set in ``watermaze_mj/models/scene.xml`` (about 70 times faster on
llvmpipe); it never draws the range finder's rays (they put phantom yellow
blobs in the images) and never draws the platform (site group 4) in the
robot's view.

:class:`RenderedCamera` is the default camera backend of the maze: the three
images, then :func:`perception.perceive`; its sibling is
:class:`watermaze_mj.analytic.AnalyticCamera`.
"""

from __future__ import annotations

from . import _gl
import mujoco
import numpy as np

from perception import DEFAULT_PARAMS, SegmentParams, perceive

from .world import CAMERAS, OVERHEAD_GROUP


def robot_view_option() -> mujoco.MjvOption:
    """What the robot's cameras draw: geoms of groups 0-2 only; no rays, no sites, no platform."""
    opt = mujoco.MjvOption()
    opt.flags[mujoco.mjtVisFlag.mjVIS_RANGEFINDER] = 0
    opt.geomgroup[:] = 0
    opt.geomgroup[:3] = 1
    opt.sitegroup[:] = 0
    return opt


def overhead_option() -> mujoco.MjvOption:
    """The top-down view also shows the platform and the panel strips (group 4)."""
    opt = robot_view_option()
    opt.sitegroup[OVERHEAD_GROUP] = 1
    opt.geomgroup[OVERHEAD_GROUP] = 1
    return opt


def make_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    """An offscreen renderer, or one clear GLError saying what to install or set."""
    if _gl.STARTUP_ERROR is not None:
        raise _gl.STARTUP_ERROR
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # MuJoCo's GLFW / X11 / EGL errors
        raise _gl.render_error(exc) from None


class CameraRig:
    """Renders the three robot cameras (left, forward, right) into one (3, H, W, 3) uint8 array.

    Create it in the process that uses it (a renderer does not survive a fork)
    and close it when done, or use it as a context manager.
    """

    def __init__(self, model: mujoco.MjModel, width: int, height: int):
        self._renderer = make_renderer(model, width, height)
        self._option = robot_view_option()
        self._cams = [model.camera(name).id for name in CAMERAS]
        self._images = np.empty((len(CAMERAS), height, width, 3), np.uint8)
        self.width, self.height = width, height

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """The three images of the current state, shape (3, H, W, 3) uint8 (a new array)."""
        r = self._renderer
        for i, cam in enumerate(self._cams):
            r.update_scene(data, camera=cam, scene_option=self._option)
            r.render(out=self._images[i])
        return self._images.copy()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> "CameraRig":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass


class RenderedCamera:
    """The ``camera="rendered"`` backend: MuJoCo renders the three images, OpenCV segments them.

    The renderer is made at the first use (in the process that uses it: a renderer does
    not survive a fork) and released by :meth:`close`.
    """

    def __init__(self, model: mujoco.MjModel, width: int, height: int, params: SegmentParams = DEFAULT_PARAMS):
        self.model, self.width, self.height, self.params = model, width, height, params  # params: [segment]
        self._rig: CameraRig | None = None

    def images(self, data: mujoco.MjData) -> np.ndarray:
        """(3, H, W, 3) uint8: the cameras left, forward, right of the state in ``data``."""
        if self._rig is None:
            self._rig = CameraRig(self.model, self.width, self.height)
        return self._rig.render(data)

    def vectors_at(self, locomotion, robots: np.ndarray) -> np.ndarray:
        """(m, 54) float32 perception vectors of ``robots`` (rendered one by one)."""
        out = [perceive(self.images(locomotion.data(i)), self.params) for i in robots.tolist()]
        return np.stack(out) if out else np.empty((0, 54), np.float32)

    def close(self) -> None:
        if self._rig is not None:
            self._rig.close()
            self._rig = None


class OverheadView:
    """The top-down camera (orthographic): images and the world -> pixel mapping for overlays."""

    def __init__(self, model: mujoco.MjModel, width: int = 500, height: int = 400):
        self._renderer = make_renderer(model, width, height)
        self._option = overhead_option()
        cam = model.camera("overhead")
        self.centre = (float(cam.pos[0]), float(cam.pos[1]))
        self.scale = height / float(cam.fovy[0])  # pixels per metre (orthographic fovy is a length)
        self.width, self.height = width, height

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """(H, W, 3) uint8 of the current state."""
        self._renderer.update_scene(data, camera="overhead", scene_option=self._option)
        return self._renderer.render().copy()

    def to_pixels(self, xy: np.ndarray) -> np.ndarray:
        """World (..., 2) metres -> image (..., 2) pixel coordinates (column, row)."""
        xy = np.asarray(xy, float)
        col = self.width / 2 + (xy[..., 0] - self.centre[0]) * self.scale
        row = self.height / 2 - (xy[..., 1] - self.centre[1]) * self.scale
        return np.stack([col, row], axis=-1)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> "OverheadView":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def render_overhead(model: mujoco.MjModel, data: mujoco.MjData, width: int = 500, height: int = 400) -> np.ndarray:
    """A top-down image of the room (H, W, 3) uint8, platform outline included."""
    with OverheadView(model, width, height) as view:
        return view.render(data)
