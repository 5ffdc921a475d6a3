"""Load the one MJCF model and vary it from the config with ``mujoco.MjSpec``.

``watermaze_mj/models/scene.xml`` holds the default room and robot; it
includes ``materials.xml``, ``room.xml`` and ``robot.xml`` beside it. The
folder is package data (pyproject.toml), so a wheel or a non-editable
``pip install .`` carries it, and it is found with ``importlib.resources``
(:func:`scene_path`), never from the source tree's layout. MuJoCo resolves
``<include file=...>`` relative to the file it parses, so the folder must lie
on disk: :func:`scene_path` hands out a real path (``importlib.resources.as_file``).
:func:`build_spec` rebuilds what the config controls (room size, panels,
platform, cameras, range finder fan, timestep) in code, so that variants never
copy XML.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Iterator

from . import _gl  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)
import mujoco
import numpy as np

from .config import Config, WALLS

MODELS = "models"  # the MJCF folder inside the package (package data)
SCENE = "scene.xml"  # the file to parse; it includes the others of the folder
CAMERAS = ("cam_left", "cam_forward", "cam_right")
WALL_THICKNESS = 0.1  # m
OVERHEAD_GROUP = 4  # geoms and sites drawn only in the top-down view (panel strips, the platform)


@dataclass(frozen=True)
class Panel:
    """One wall panel as perception sees it: a vertical rectangle, front face into the room."""

    name: str
    wall: str
    colour: str
    centre: tuple[float, float]  # (x, y) of the front face centre, m
    along: tuple[float, float]  # unit vector along the wall, left to right seen from the room
    normal: tuple[float, float]  # unit vector into the room
    width: float  # m
    bottom: float  # m
    top: float  # m
    thickness: float  # m


def panel_layout(cfg: Config) -> list[Panel]:
    """The panels of ``cfg``, wall by wall (north, east, south, west), in config order."""
    W, D = cfg.room.width, cfg.room.depth
    t = cfg.panels.thickness
    # front face position, the direction along the wall as seen from inside, the inward normal
    frames = {
        "north": (lambda s: (s, D - t), (-1.0, 0.0), (0.0, -1.0)),
        "east": (lambda s: (W - t, s), (0.0, 1.0), (-1.0, 0.0)),
        "south": (lambda s: (s, t), (1.0, 0.0), (0.0, 1.0)),
        "west": (lambda s: (t, s), (0.0, -1.0), (1.0, 0.0)),
    }
    panels = []
    for wall, table in cfg.panels.walls().items():
        at, along, normal = frames[wall]
        for i, (c, w) in enumerate(zip(table.centres, table.widths)):
            panels.append(
                Panel(f"panel_{wall}_{i}", wall, table.colour, at(c), along, normal, w,
                      cfg.panels.bottom, cfg.panels.top, t)
            )
    return panels


@contextlib.contextmanager
def scene_path() -> Iterator[Path]:
    """The path of ``scene.xml`` on disk, inside the installed package, for the block's duration.

    An installed package (a wheel, ``pip install .``, an editable install)
    lies on disk and the path is the package's own file; a package imported
    from a zip archive is extracted to a temporary folder that lives as long
    as the block (on Python 3.12 and later: 3.11's ``as_file`` takes files only).
    """
    with resources.as_file(resources.files(__package__).joinpath(MODELS)) as models:
        yield Path(models) / SCENE


def build_spec(cfg: Config) -> mujoco.MjSpec:
    """The scene as an editable spec, varied to match ``cfg``."""
    with scene_path() as path:  # the includes are read here; the spec needs no file afterwards
        spec = mujoco.MjSpec.from_file(str(path))
    spec.option.timestep = cfg.motion.timestep
    _set_room(spec, cfg)
    _set_panels(spec, cfg)
    _set_platform(spec, cfg)
    _set_cameras(spec, cfg)
    _set_rangefinder(spec, cfg)
    return spec


def build_model(cfg: Config) -> mujoco.MjModel:
    """Compile the scene for ``cfg``."""
    return build_spec(cfg).compile()


def _set_room(spec: mujoco.MjSpec, cfg: Config) -> None:
    W, D, H = cfg.room.width, cfg.room.depth, cfg.room.wall_height
    h = WALL_THICKNESS / 2
    floor = spec.geom("floor")
    floor.pos = [W / 2, D / 2, 0]
    floor.size = [W / 2, D / 2, max(W, D)]  # large grid spacing: a finely gridded plane is slow to draw
    boxes = {
        "north": ([W / 2, D + h, H / 2], [W / 2 + 2 * h, h, H / 2]),
        "south": ([W / 2, -h, H / 2], [W / 2 + 2 * h, h, H / 2]),
        "east": ([W + h, D / 2, H / 2], [h, D / 2, H / 2]),
        "west": ([-h, D / 2, H / 2], [h, D / 2, H / 2]),
    }
    for wall in WALLS:
        geom = spec.geom(f"wall_{wall}")
        geom.pos, geom.size = boxes[wall]
    overhead = spec.camera("overhead")
    overhead.pos = [W / 2, D / 2, 12]
    overhead.fovy = max(D, W * 0.8) * 1.05


def _set_panels(spec: mujoco.MjSpec, cfg: Config) -> None:
    body = spec.body("panels")
    for geom in list(body.geoms):
        spec.delete(geom)
    zc = (cfg.panels.bottom + cfg.panels.top) / 2
    hz = (cfg.panels.top - cfg.panels.bottom) / 2
    for p in panel_layout(cfg):
        x, y = p.centre[0] + p.normal[0] * -p.thickness / 2, p.centre[1] + p.normal[1] * -p.thickness / 2
        half_along = p.width / 2
        size = [p.thickness / 2, half_along, hz] if p.wall in ("east", "west") else [half_along, p.thickness / 2, hz]
        geom = body.add_geom(name=p.name, default=spec.find_default("panel"))
        geom.type = mujoco.mjtGeom.mjGEOM_BOX
        geom.pos = [x, y, zc]
        geom.size = size
        geom.material = f"panel_{p.colour}"
        _add_overhead_marker(body, p, cfg.room.wall_height)


def _add_overhead_marker(body: mujoco.MjsBody, p: Panel, wall_height: float) -> None:
    """A strip of the panel's colour on top of its wall, drawn only in the top-down view (group 4)."""
    out = WALL_THICKNESS  # centred over the wall, reaching a little into the room
    x = p.centre[0] - p.normal[0] * (out / 2 - 0.02)
    y = p.centre[1] - p.normal[1] * (out / 2 - 0.02)
    half = [out / 2 + 0.02, p.width / 2] if p.wall in ("east", "west") else [p.width / 2, out / 2 + 0.02]
    body.add_geom(name=f"{p.name}_marker", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[x, y, wall_height + 0.01],
                  size=half + [0.01], material=f"panel_{p.colour}", contype=0, conaffinity=0,
                  group=OVERHEAD_GROUP, mass=0)


def _set_platform(spec: mujoco.MjSpec, cfg: Config) -> None:
    body = spec.body("platform")
    body.pos = [cfg.platform.x, cfg.platform.y, 0]
    site = spec.site("platform")
    site.size = [cfg.platform.radius, site.size[1], site.size[2]]


def _set_cameras(spec: mujoco.MjSpec, cfg: Config) -> None:
    for name, yaw_deg in zip(CAMERAS, cfg.cameras.yaws):
        cam = spec.camera(name)
        a = math.radians(yaw_deg)
        cam.pos = [0, 0, cfg.cameras.height]
        cam.fovy = cfg.cameras.fovy
        cam.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT  # the XML's xyaxes would win otherwise
        cam.quat = quat_of_axes([math.sin(a), -math.cos(a), 0], [0, 0, 1])
    spec.visual.global_.offwidth = max(640, cfg.cameras.width)
    spec.visual.global_.offheight = max(480, cfg.cameras.height_px)


def _set_rangefinder(spec: mujoco.MjSpec, cfg: Config) -> None:
    """Replace the XML's fan of range finder sites and sensors by the configured one."""
    robot = spec.body("robot")
    intprm = list(spec.sensor("laser_00").intprm)  # the XML's data spec (distance)
    for sensor in [s for s in spec.sensors if s.name.startswith("laser_")]:
        spec.delete(sensor)
    for site in [s for s in robot.sites if s.name.startswith("laser_")]:
        spec.delete(site)
    for i, ang in enumerate(cfg.rangefinder.angles()):
        site = robot.add_site(name=f"laser_{i:02d}", default=spec.find_default("rangefinder"))
        site.pos = [0, 0, cfg.rangefinder.height]
        site.quat = quat_of_axes([0, 0, -1], [-math.sin(ang), math.cos(ang), 0])  # z along the ray
        spec.add_sensor(name=f"laser_{i:02d}", type=mujoco.mjtSensor.mjSENS_RANGEFINDER,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site.name, intprm=intprm)


def yaw_of_quat(q: np.ndarray) -> float:
    """Heading (radians, CCW from +x) of a (w, x, y, z) quaternion."""
    w, x, y, z = q
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def quat_of_yaw(yaw: float) -> np.ndarray:
    """The (w, x, y, z) quaternion of a rotation by ``yaw`` about +z."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def quat_of_axes(xaxis, yaxis) -> np.ndarray:
    """The (w, x, y, z) quaternion of a frame with the given x and y axes (as MJCF's ``xyaxes``)."""
    x = np.asarray(xaxis, float)
    x /= np.linalg.norm(x)
    y = np.asarray(yaxis, float)
    y -= x * (x @ y)
    y /= np.linalg.norm(y)
    mat = np.column_stack([x, y, np.cross(x, y)])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, mat.ravel())
    return quat
