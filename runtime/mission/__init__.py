"""tiltmrac.runtime.mission: what is flown, in simulation and in flight (docs/simulation.md).

- ``scenario``: scenario files (the vehicle, its actuators and sensors, the controller, the
  reference), validated into a ``Scenario``;
- ``reference``: smooth reference trajectories, among them the paper's Section VI mission.

It imports the core and runtime/params.py only; nothing in here imports sympy or casadi.
"""
