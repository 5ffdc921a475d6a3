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
