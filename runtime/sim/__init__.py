"""tiltmrac.runtime.sim: the simulation side of the runtime.

- ``reference``: smooth reference trajectories, among them the paper's Section VI
  mission (``paper_mission``).
- ``plant``: the perfect-model plant (``Plant``), the controller's own nominal
  model (2) integrated with classic RK4 at 1 kHz.

Nothing in here imports sympy or casadi (tests/test_wall.py).
"""
from ..mission.reference import minimum_jerk, paper_mission, waypoint_trajectory
from .plant import SPIN_SIGNS, Plant, tilt_matrix

__all__ = ["Plant", "SPIN_SIGNS", "tilt_matrix", "minimum_jerk", "paper_mission", "waypoint_trajectory"]
