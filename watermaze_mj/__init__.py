"""watermaze-mj: a MuJoCo re-creation of the robot Morris water maze (Busch et al., ICRA 2007).

The public names (``WaterMaze``, ``Config``, ...) are imported from their modules when first
used (PEP 562): ``import watermaze_mj`` registers the Gymnasium ids and imports no simulator,
so that ``watermaze --help`` answers at once (``tests/test_imports.py``).
"""

import importlib

from . import _gl  # noqa: F401  (must run before mujoco is imported)
from .registration import register as _register_gym

__version__ = "0.1.0"  # the one place: pyproject.toml reads it (dynamic version), the metadata carries it

_WHERE = {"ACTION_NAMES": "maze", "MoveResult": "maze", "Observation": "maze", "WaterMaze": "maze",
          "Config": "config", "ConfigError": "config", "load_config": "config"}
"""Each public name and the module that defines it."""


def __getattr__(name: str):
    """A public name, imported from its module (:data:`_WHERE`) when first used."""
    if name in _WHERE:
        return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


_register_gym()  # WaterMaze-v0, WaterMazeFast-v0
__all__ = sorted(_WHERE)
