# Typing stub of what cpp/bind_controller.cpp binds beyond the structs of derive/interface.py
# (make derive adds it to generated/kernels*.pyi).

PARAM_RANGES: dict[str, dict]  # field -> lo, hi, lo_open, hi_open, scope ("entries" | "diagonal"), unit, why

def check_params(params: dict) -> tuple[str, str] | None:
    """None if Controller(params) accepts params, else (field, reason) from tr_controller_init's rules."""

class Controller:
    """The control step of the paper's Fig. 2 (cpp/tr_controller.c); params from tiltmrac.runtime.params.load."""
    def __init__(self, params: dict) -> None: ...
    def step(self, t: float, meas: Measurement, ref: Reference) -> Command: ...
    @property
    def theta_hat(self) -> Array: ...  # (39, 6), a copy
    @property
    def P(self) -> Array: ...          # (12, 12)
    @property
    def steps(self) -> int: ...
