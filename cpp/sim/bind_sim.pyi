# Typing stub of what cpp/sim/bind_sim.cpp binds (the double build only; make derive adds it to
# generated/kernels.pyi).

class Flight:
    """The flight simulation (cpp/sim/tr_sim.c, double build only); see docs/simulation.md.

    config: the tr_sim_config dict of tiltmrac.runtime.sim.flight.sim_config; params: tr_params;
    ref: (n, 15) reference rows of the control steps.
    """
    COLUMNS: tuple[str, ...]   # the 65 log columns
    MAX_STEPS: int             # TR_SIM_MAX_STEPS: the most control steps one flight runs
    MAX_DELAY_PERIODS: int     # TR_SIM_MAX_DELAY_PERIODS: the longest mocap delay, in mocap periods
    def __init__(self, config: dict, params: dict, ref: Array) -> None: ...
    def run(self, n: int) -> Array: ...                       # (rows, 65) log of up to n control steps
    def hold(self, T_ss: Array, goal: Array, n: int) -> None: ...  # the plant alone, n plant steps
    def set_state(self, **fields: Array) -> None: ...
    def rope_tension(self) -> float: ...
    @property
    def state(self) -> dict: ...          # q, u (6,), T, alpha, alpha_dot, Omega (4,), cart, cart_v (2,)
    @property
    def t(self) -> float: ...
    @property
    def steps(self) -> int: ...
    @property
    def n_ref(self) -> int: ...
    @property
    def failure(self) -> str | None: ...
