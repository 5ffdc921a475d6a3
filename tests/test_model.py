"""The MJCF scene: compiles, steps cleanly, everything named, the paper's room."""

import math

import mujoco
import numpy as np
import pytest

from watermaze_mj import Config
from watermaze_mj import world


@pytest.fixture(scope="module")
def model():
    return world.build_model(Config.default())


def test_xml_scene_compiles_as_is():
    with world.scene_path() as path:
        m = mujoco.MjModel.from_xml_path(str(path))
    assert m.ncam == 4 and m.nu == 2


def test_steps_one_second_of_random_wheel_commands_without_warnings(model):
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    lo, hi = model.actuator_ctrlrange.T
    for step in range(int(1.0 / model.opt.timestep)):
        if step % 10 == 0:
            data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data)
    assert [w.number for w in data.warning] == [0] * len(data.warning)
    assert np.all(np.isfinite(data.qpos))


@pytest.mark.parametrize("objtype,count", [
    (mujoco.mjtObj.mjOBJ_BODY, "nbody"), (mujoco.mjtObj.mjOBJ_GEOM, "ngeom"),
    (mujoco.mjtObj.mjOBJ_CAMERA, "ncam"), (mujoco.mjtObj.mjOBJ_SITE, "nsite"),
    (mujoco.mjtObj.mjOBJ_SENSOR, "nsensor"), (mujoco.mjtObj.mjOBJ_ACTUATOR, "nu"),
    (mujoco.mjtObj.mjOBJ_JOINT, "njnt"), (mujoco.mjtObj.mjOBJ_MATERIAL, "nmat"),
])
def test_everything_is_named(model, objtype, count):
    names = [mujoco.mj_id2name(model, objtype, i) for i in range(getattr(model, count))]
    if objtype == mujoco.mjtObj.mjOBJ_BODY:
        names = names[1:]  # the world body
    assert all(names), f"unnamed {objtype.name}: {names}"
    assert len(set(names)) == len(names)


def _panels(model):
    return [model.geom(i) for i in range(model.ngeom)
            if model.geom(i).name.startswith("panel_") and not model.geom(i).name.endswith("_marker")]


def test_eighteen_panels_with_the_papers_colours_per_wall(model):
    panels = _panels(model)
    assert len(panels) == 18
    counts = {}
    for g in panels:
        wall = g.name.split("_")[1]
        colour = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_MATERIAL, g.matid[0]).removeprefix("panel_")
        counts[(wall, colour)] = counts.get((wall, colour), 0) + 1
    assert counts == {("north", "green"): 5, ("east", "yellow"): 4, ("south", "blue"): 6, ("west", "red"): 3}


def test_panels_sit_on_their_walls_at_the_configured_height(model):
    cfg = Config.default()
    for g in _panels(model):
        pos, size = g.pos, g.size
        assert math.isclose(pos[2] - size[2], cfg.panels.bottom, abs_tol=1e-9)
        assert math.isclose(pos[2] + size[2], cfg.panels.top, abs_tol=1e-9)
        assert min(size[:2]) == pytest.approx(cfg.panels.thickness / 2)
        assert g.contype[0] == 0 and g.conaffinity[0] == 0  # no collision


def test_room_is_10_by_8_metres(model):
    north, south = model.geom("wall_north"), model.geom("wall_south")
    east, west = model.geom("wall_east"), model.geom("wall_west")
    assert (north.pos[1] - north.size[1]) - (south.pos[1] + south.size[1]) == pytest.approx(8.0)
    assert (east.pos[0] - east.size[0]) - (west.pos[0] + west.size[0]) == pytest.approx(10.0)
    assert west.pos[0] + west.size[0] == pytest.approx(0.0)
    assert south.pos[1] + south.size[1] == pytest.approx(0.0)


def test_platform_radius_and_invisibility(model):
    site = model.site("platform")
    assert site.size[0] == pytest.approx(0.8)
    assert tuple(model.body("platform").pos[:2]) == (7.5, 6.0)
    assert site.group[0] == world.OVERHEAD_GROUP  # not drawn by the robot's cameras


def test_cameras_have_a_60_degree_horizontal_view(model):
    for name, yaw in zip(world.CAMERAS, (60, 0, -60)):
        cam = model.camera(name)
        fovy = math.radians(cam.fovy[0])
        assert math.degrees(2 * math.atan(math.tan(fovy / 2) * 160 / 120)) == pytest.approx(60.0)
        assert cam.pos[2] == pytest.approx(0.40)
        # the camera looks along -z of its frame
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, cam.quat)
        look = -mat.reshape(3, 3)[:, 2]
        assert math.degrees(math.atan2(look[1], look[0])) == pytest.approx(yaw, abs=1e-6)


def test_rangefinder_fan_covers_minus_90_to_plus_90(model):
    angles = []
    for i in range(model.nsensor):
        s = model.sensor(i)
        if s.type[0] == mujoco.mjtSensor.mjSENS_RANGEFINDER:
            mat = np.zeros(9)
            mujoco.mju_quat2Mat(mat, model.site_quat[s.objid[0]])
            z = mat.reshape(3, 3)[:, 2]
            angles.append(math.degrees(math.atan2(z[1], z[0])))
    assert min(angles) == pytest.approx(-90) and max(angles) == pytest.approx(90)
    assert len(angles) >= 19


def test_xml_defaults_equal_the_default_config():
    """room.xml's panels and platform are what default.toml builds: the two cannot drift apart."""
    with world.scene_path() as path:
        xml = mujoco.MjModel.from_xml_path(str(path))
    built = world.build_model(Config.default())
    for i in range(xml.ngeom):
        g = xml.geom(i)
        b = built.geom(g.name)
        np.testing.assert_allclose(b.pos, g.pos, atol=1e-12, err_msg=g.name)
        np.testing.assert_allclose(b.size, g.size, atol=1e-12, err_msg=g.name)
        assert b.matid[0] == g.matid[0] and b.group[0] == g.group[0], g.name
    np.testing.assert_allclose(built.site("platform").size, xml.site("platform").size)


def test_variants_are_made_in_code():
    cfg = Config.default().replace(platform={"x": 2.0, "y": 2.0}, panels={"west": {"centres": [2.0], "widths": [1.0]}})
    m = world.build_model(cfg)
    assert tuple(m.body("platform").pos[:2]) == (2.0, 2.0)
    assert len(_panels(m)) == 16
