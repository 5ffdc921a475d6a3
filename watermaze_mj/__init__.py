"""watermaze-mj: a MuJoCo re-creation of the robot Morris water maze (Busch et al., ICRA 2007)."""

from . import _gl  # noqa: F401  (must run before mujoco is imported)
from .config import Config, ConfigError, load_config
from .maze import ACTION_NAMES, MoveResult, Observation, WaterMaze

__version__ = "0.1.0"  # the one place: pyproject.toml reads it (dynamic version), the metadata carries it

from .gym_env import register as _register_gym  # noqa: E402  (WaterMaze-v0)

_register_gym()
__all__ = ["ACTION_NAMES", "Config", "ConfigError", "MoveResult", "Observation", "WaterMaze", "load_config"]
