# Typing stub of the functions cpp/bind_allocation.cpp binds (make derive adds it to generated/kernels*.pyi).

def allocate(u: Array, Lx: float, Ly: float, Lz: float, kT: float, equal_tilt: bool) -> tuple[Array, Array]:
    """Theorem 4.3 if equal_tilt else Theorem 4.2. Returns T (4,) N and alpha (4,) rad."""

def allocate_bounded(u: Array, Lx: float, Ly: float, Lz: float, kT: float, T_max: float) -> tuple[Array, Array]:
    """Equal tilts alpha = atan2(u5, u1); T = argmin |Q A(alpha) T - u| with 0 <= T <= T_max."""

def allocate_locked(u: Array, Lx: float, Ly: float, Lz: float, kT: float) -> tuple[Array, Array]:
    """alpha = 0; T solves the rows [F_z, M_x, M_y, M_z] of Q A(0) T = u (u5 ignored, T not saturated)."""

def mrac_rk4_structured(theta_hat: Array, e: Array, phi: Array, theta_bar: Array, P: Array, M: Array, gamma: Array, h_max: float, sigma: float, p: float, dt: float, blocks: bool = False) -> tuple[Array, float]:
    """mrac_rk4 through the structured loops of cpp/tr_mrac_step.c (the controller's for a general diagonal Gamma)."""

def emod_rk4_structured(theta_hat: Array, e: Array, phi: Array, P: Array, gamma: Array, sigma: float, dt: float, blocks: bool = False) -> Array:
    """emod_rk4 through the structured loops of cpp/tr_mrac_step.c."""

def mrac_rk4_span(theta_hat: Array, e: Array, phi: Array, theta_bar: Array, P: Array, M: Array, gamma: Array, h_max: float, sigma: float, p: float, dt: float, blocks: bool = False) -> tuple[Array, float]:
    """mrac_rk4 through the span path of a uniform Gamma (D-35; the controller's when every gamma_i is equal)."""

def emod_rk4_span(theta_hat: Array, e: Array, phi: Array, P: Array, gamma: Array, sigma: float, dt: float, blocks: bool = False) -> Array:
    """emod_rk4 through the span path of a uniform Gamma (D-35)."""
