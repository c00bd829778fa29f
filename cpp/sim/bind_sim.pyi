# Typing stub of what cpp/sim/bind_sim.cpp binds (the double build only; make derive adds it to
# generated/kernels.pyi).

class Flight:
    """The flight simulation (cpp/sim/tr_sim.c, double build only); see docs/simulation.md.

    config: the tr_sim_config dict of tiltmrac.runtime.sim.flight.sim_config; params: tr_params;
    ref: (n, 15) reference rows of the control steps.
    """
    COLUMNS: tuple[str, ...]   # the 65 log columns
    def __init__(self, config: dict, params: dict, ref: Array) -> None: ...
    def run(self, n: int) -> Array: ...                       # (rows, 65) log of up to n control steps
    def hold(self, T_ss: Array, goal: Array, n: int) -> None: ...  # the plant alone, n plant steps
    def set_state(self, **fields: Array) -> None: ...
    def rope_tension(self) -> float: ...
    state: dict               # q, u (6,), T, alpha, alpha_dot, Omega (4,), cart, cart_v (2,)
    t: float
    steps: int
    n_ref: int
    failure: str | None
