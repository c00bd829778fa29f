# GENERATED FILE - DO NOT EDIT BY HAND. Regenerate: make derive
# Template: derive/codegen/templates/kernels.pyi.jinja
# Inputs:   derivation sha256 293ad684dc6ea6a1 over derive/interface.py, derive/symbols.py,
#           derive/codegen/render_interface.py, derive/codegen/generate.py, cpp/bind_allocation.pyi,
#           cpp/bind_controller.pyi, cpp/sim/bind_sim.pyi; manifest entries rotation,
#           euler_rates_matrix, euler_rates_matrix_dot, body_rates, mass_matrix, vehicle_inertia,
#           rotor_terms, dynamics_forces, input_matrix, regressor, theta, phi_ref, beta, beta_given,
#           control_input, allocation_matrix, lyapunov_p, constraint_h, barrier_v, eta, adaptive_w,
#           mrac_rhs, emod_rhs, mrac_rk4, emod_rk4, plant_dynamics; sympy 1.14.0, casadi 3.8.2,
#           jinja2 3.1.6
"""Typing stub of tiltmrac.kernels (float64 arrays in and out; see docs/kernels.md)."""
import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Real = NDArray[np.float64]   # the structs' arrays: views of casadi_real (float64)

def rotation(q: Array) -> Array:
    """R(q), body to inertial, eq. §III-A. Returns R (3, 3)."""

def euler_rates_matrix(q: Array) -> Array:
    """Gamma(q), eq. (1). Returns Gamma (3, 3)."""

def euler_rates_matrix_dot(q: Array, qdot: Array) -> Array:
    """dGamma/dt, eq. (17). Returns Gamma_dot (3, 3)."""

def body_rates(q: Array, qdot: Array) -> Array:
    """omega = Gamma^-1 qdot[3:6], rad/s, J, eq. (1). Returns omega (3,)."""

def mass_matrix(q: Array, r_C: Array, I: Array, m: float) -> Array:
    """generalized mass matrix, eq. (3). Returns M (6, 6)."""

def vehicle_inertia(alpha: Array, Omega: Array, m_f: float, r_f: Array, I_f: Array, m_p: float, J: Array, Lx: float, Ly: float, Lz: float) -> tuple[float, Array, Array]:
    """mass, centre of mass and inertia about A of frame + propellers, eq. (7)-(11). Returns m (), r_C (3,), I (3, 3)."""

def rotor_terms(q: Array, qdot: Array, prop: Array, J: Array) -> Array:
    """propeller terms of (5): counter-torque, tilt-rotor gyroscopic, gyroscopic, I_dot omega, eq. (5), (7)-(11). Returns terms (4, 3)."""

def dynamics_forces(q: Array, qdot: Array, r_C: Array, I: Array, m: float, g: float, prop: Array, J: Array) -> Array:
    """[f_dyn,tran; f_dyn,rot], eq. (4)-(5). Returns f (6,)."""

def input_matrix(q: Array) -> Array:
    """G(q), eq. (6). Returns G (6, 5)."""

def regressor(q: Array, qdot: Array, m: float, g: float) -> Array:
    """regressor Phi, eq. (21)-(22). Returns Phi (39,)."""

def theta(r_C: Array, I: Array) -> Array:
    """parameter matrix Theta, eq. (19)-(20). Returns Theta (39, 6)."""

def phi_ref(v_tran: Array, theta_ref: float, psi_ref: float, kappa: float) -> float:
    """reference roll angle, eq. (12)-(13). Returns phi_ref ()."""

def beta(q: Array, qdot: Array, q_ref: Array, qdot_ref: Array, qddot_ref: Array, w: Array, theta_bar: Array, r_C: Array, I: Array, m: float, g: float, prop: Array, J: Array, KP: Array, KD: Array, kappa: float) -> Array:
    """feedback-linearizing law, eq. (18). Returns v (6,)."""

def beta_given(q: Array, qdot: Array, q_ref: Array, qdot_ref: Array, qddot_ref: Array, a_hat: Array, r_C: Array, I: Array, m: float, g: float, prop: Array, J: Array, KP: Array, KD: Array, kappa: float) -> Array:
    """feedback-linearizing law given a_hat = Theta_bar^T Phi - w, eq. (18). Returns v (6,)."""

def control_input(v: Array, q_ref: Array) -> Array:
    """u from v, eq. (14), (16). Returns u (5,)."""

def allocation_matrix(Lx: float, Ly: float, Lz: float, kT: float) -> Array:
    """Q from geometry, eq. (29). Returns Q (5, 8)."""

def lyapunov_p(kp: Array, kd: Array, q1: Array) -> Array:
    """P for diagonal K_P, K_D, Q_1, eq. (40). Returns P (12, 12)."""

def constraint_h(e: Array, dtheta: Array, M: Array, gamma: Array, h_max: float) -> float:
    """constraint function h, eq. (38). Returns h ()."""

def barrier_v(e: Array, dtheta: Array, P: Array, M: Array, gamma: Array, h_max: float) -> float:
    """barrier Lyapunov function V, eq. (39). Returns V ()."""

def eta(e: Array, dtheta: Array, P: Array, M: Array, gamma: Array, h_max: float) -> Array:
    """eta = e^T [P + V M] B, eq. (44). Returns eta (6,)."""

def adaptive_w(theta_hat: Array, theta_bar: Array, phi: Array) -> Array:
    """virtual input w, eq. (36). Returns w (6,)."""

def mrac_rhs(theta_hat: Array, e: Array, phi: Array, theta_bar: Array, P: Array, M: Array, gamma: Array, h_max: float, sigma: float, p: float) -> Array:
    """constrained robust MRAC right-hand side, eq. (46). Returns theta_hat_dot (39, 6)."""

def emod_rhs(theta_hat: Array, e: Array, phi: Array, P: Array, gamma: Array, sigma: float) -> Array:
    """e-modification right-hand side, eq. (47). Returns theta_hat_dot (39, 6)."""

def mrac_rk4(theta_hat: Array, e: Array, phi: Array, theta_bar: Array, P: Array, M: Array, gamma: Array, h_max: float, sigma: float, p: float, dt: float) -> tuple[Array, float]:
    """one RK4 step of (46); h_min over the stages, eq. (46). Returns theta_hat_next (39, 6), h_min ()."""

def emod_rk4(theta_hat: Array, e: Array, phi: Array, P: Array, gamma: Array, sigma: float, dt: float) -> Array:
    """one RK4 step of (47), eq. (47). Returns theta_hat_next (39, 6)."""

def plant_dynamics(q: Array, u: Array, m_f: float, r_f: Array, I_f: Array, m_p: float, J: Array, Lx: float, Ly: float, Lz: float, kT: float, g: float, prop: Array, T: Array, F_ext: Array, r_ext: Array) -> tuple[Array, Array]:
    """plant: M_k u' = F_k of frame + 4 propellers + an external force (the rope), eq. (2)-(11) by Kane's method. Returns M_k (6, 6), F_k (6,)."""

STATUS_THRUST_SATURATED: int
STATUS_TILT_SATURATED: int
STATUS_UNREALIZED: int
STATUS_LOW_THRUST: int
STATUS_BARRIER_STEP: int
STATUS_BARRIER_SUBSTEP: int
STATUS_OUTSIDE_BARRIER: int
STATUS_ERR_INPUT: int
STATUS_ERR_ATTITUDE: int
STATUS_ERR_ADAPT_STEP: int
STATUS_ERR_NUMERIC: int
STATUS_ERROR_MASK: int
real_bytes: int   # sizeof(casadi_real): 8

class Measurement:
    """Measurements at one sample (tr_meas); arrays are writable views of the C struct."""
    q: Real         # (6,) m, rad: position of A (m, inertial), roll, pitch, yaw (rad)
    qdot: Real      # (6,) m/s, rad/s: inertial velocity, Euler angle rates
    alpha: Real     # (4,) rad: tilt angles
    alpha_dot: Real  # (4,) rad/s: tilt rates
    Omega: Real     # (4,) rad: blade angles
    Omega_dot: Real  # (4,) rad/s: signed spin rates
    def __init__(self, **fields: object) -> None: ...

class Reference:
    """Reference at one sample: r_ref, theta_ref, psi_ref and their derivatives (tr_ref); arrays are writable views of the C struct."""
    r: Real         # (3,) m: position, inertial
    r_dot: Real     # (3,) m/s: velocity, inertial
    r_ddot: Real    # (3,) m/s^2: acceleration, inertial
    theta: float    # rad: pitch
    theta_dot: float  # rad/s: pitch rate
    theta_ddot: float  # rad/s^2: pitch acceleration
    psi: float      # rad: yaw
    psi_dot: float  # rad/s: yaw rate
    psi_ddot: float  # rad/s^2: yaw acceleration
    def __init__(self, **fields: object) -> None: ...

class Command:
    """The command of one step (tr_cmd); owned by the controller and overwritten by the next step."""
    @property   # (4,) N: thrusts, 0 <= T_i <= T_max
    def T(self) -> Real: ...
    @property   # (4,) rad: tilts, |alpha_i| <= alpha_max
    def alpha(self) -> Real: ...
    @property   # (5,) [u5, u1, u2, u3, u4] demanded by beta (before saturation)
    def u(self) -> Real: ...
    @property   # (6,) beta (18)
    def v(self) -> Real: ...
    @property   # (12,) tracking error [q - q_ref; qdot - qdot_ref] of the step (q_ref with phi_ref)
    def e(self) -> Real: ...
    @property   # rad: reference roll used in this step
    def phi_ref(self) -> float: ...
    @property   # constraint function (38) at the sample
    def h(self) -> float: ...
    @property   # barrier Lyapunov function (39) at the sample (0 if h <= 0)
    def V(self) -> float: ...
    @property   # |Theta_hat - Theta_bar|_{F, Gamma^-1}
    def dtheta_norm(self) -> float: ...
    @property   # TR_* bits
    def status(self) -> int: ...
    @property
    def ok(self) -> bool: ...
    def flags(self) -> list[str]: ...
    def copy(self) -> "Command": ...

# cpp/bind_allocation.pyi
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

# cpp/bind_controller.pyi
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

# cpp/sim/bind_sim.pyi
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
