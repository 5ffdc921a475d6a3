"""Locomotion: how robots move. Two backends, siblings with one interface.

- :class:`PhysicsLocomotion` (``sim="physics"``, the default): the wheel velocity servos
  under MuJoCo physics, one ``MjData`` per robot (``physics.py``);
- :class:`KinematicLocomotion` (``sim="kinematic"``): the same primitive computed
  exactly, vectorised over robots (``kinematic.py``).

Both take robot indices and arrays: ``place(robots, poses)``, ``poses(robots)``,
``move(robots, actions) -> Moves``, and ``data(robot)``, the one place that hands
a reader (the cameras, the sensors) an ``MjData`` that shows robot ``robot``.
``walls.py`` holds what both use to avoid walls.
"""

from .common import Moves, SimulationError
from .kinematic import KinematicLocomotion, KinematicMoves
from .physics import PhysicsLocomotion, WheelRobot
from .walls import Wall, avoidance_heading, estimate_walls, estimate_walls_many, wrap

LOCOMOTION = {"physics": PhysicsLocomotion, "kinematic": KinematicLocomotion}
"""The locomotion backends by ``sim`` name, the default first. A backend is a class with the interface
above and a ``batched`` flag (one call serves many robots cheaply); another package adds one by an entry
point of the group ``watermaze_mj.locomotion`` naming its class (``watermaze_mj.maze.locomotion_backends``)."""

__all__ = ["LOCOMOTION", "KinematicLocomotion", "KinematicMoves", "Moves", "PhysicsLocomotion", "SimulationError",
           "Wall", "WheelRobot", "avoidance_heading", "estimate_walls", "estimate_walls_many", "wrap"]
