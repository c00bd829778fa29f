"""What is generated: one entry per kernel, in one place (nothing runs at import).

Each kernel names the derivation function it comes from once (``source``), the
paper's equations, and its inputs and outputs with shapes; the argument names are
the names of the Python binding and of the C argument slots. The kernel's SymPy
outputs are ``source`` called on the input symbols in the order of ``inputs``
(one Matrix or expression, or a tuple of them, one per output). A kernel built on
others instead has ``compose``: a function of (the CasADi form of the kernels it
``composes``, the CasADi inputs) giving the CasADi outputs (for RK4).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional

import sympy as sp

from .. import allocation, control, dynamics, kinematics, mrac, plant, propellers, regressor
from ..symbols import N_E, N_PHI, N_PROP_STATE, N_Q, N_THETA_COLS, N_U


@dataclass(frozen=True)
class Arg:
    """One input or output: name, shape (() for a scalar), unit/frame note."""
    name: str
    shape: tuple
    doc: str = ""

    @property
    def numel(self) -> int:
        return math.prod(self.shape)

    def symbols(self):
        """SymPy symbols for this argument: a Symbol, a column, or a matrix."""
        if self.shape == ():
            return sp.Symbol(self.name, real=True)
        if len(self.shape) == 1:
            return sp.Matrix(sp.symbols(f"{self.name}_0:{self.shape[0]}", real=True))
        r, c = self.shape
        return sp.Matrix(r, c, lambda i, j: sp.Symbol(f"{self.name}_{i}_{j}", real=True))


@dataclass(frozen=True)
class Kernel:
    """One generated C function tr_<name>."""
    name: str
    source: Callable
    equations: str
    summary: str
    inputs: tuple
    outputs: tuple
    compose: Optional[Callable] = None
    composes: tuple = ()
    bind: bool = True
    #: "SX": one expression graph, fully inlined; "MX": calls of the composed kernels stay calls
    symbolic: str = "SX"

    @property
    def source_name(self) -> str:
        mod = self.source.__module__.split(".")[-1]
        return f"derive.{mod}.{self.source.__name__}"

    def build(self, *inputs) -> list:
        """The SymPy outputs of source(*inputs), one per declared output."""
        out = self.source(*inputs)
        return list(out) if isinstance(out, (tuple, list)) else [out]

    def description(self) -> str:
        """The entry as text (name, source, equations, summary, arguments), for its files' hash."""
        text = lambda args: ", ".join(f"{a.name}{list(a.shape)} {a.doc}" for a in args)
        return (f"{self.name} {self.source_name} {self.equations} {self.summary} bind={self.bind} "
                f"composes={self.composes} symbolic={self.symbolic}: ({text(self.inputs)}) -> ({text(self.outputs)})")


def A(name, *shape, doc=""):
    return Arg(name, tuple(shape), doc)


q, qdot = A("q", N_Q, doc="m, rad"), A("qdot", N_Q, doc="m/s, rad/s")
prop, Jp = A("prop", N_PROP_STATE, 4, doc="propeller state"), A("J", 3, doc="kg m², propeller principal inertia")
r_C, I = A("r_C", 3, doc="m, J"), A("I", 3, 3, doc="kg m², about A, J")
m, g = A("m", doc="kg"), A("g", doc="m/s²")
geom = (A("Lx", doc="m"), A("Ly", doc="m"), A("Lz", doc="m"), A("kT", doc="m"))
e = A("e", N_E)
th = (N_PHI, N_THETA_COLS)
theta_hat, theta_bar, dtheta = A("theta_hat", *th), A("theta_bar", *th), A("dtheta", *th)
phi = A("phi", N_PHI)
P, M = A("P", N_E, N_E), A("M", N_E, N_E)
gamma, h_max, sigma, p_exp = A("gamma", N_PHI), A("h_max"), A("sigma"), A("p")


def _mrac_rk4(cs, ins):
    """RK4 of (46) through mrac.rk4_step on the CasADi form of mrac_rhs."""
    rhs, hfun = cs("mrac_rhs"), cs("constraint_h")
    x = ins["theta_hat"]
    args = [ins[k] for k in ("e", "phi", "theta_bar", "P", "M", "gamma", "h_max", "sigma", "p")]
    x_next, stages = mrac.rk4_step(lambda s: rhs(s, *args), x, ins["dt"])
    hs = [hfun(ins["e"], s - ins["theta_bar"], ins["M"], ins["gamma"], ins["h_max"]) for s in stages]
    h_min = hs[0]
    for h in hs[1:]:
        h_min = _fmin(h_min, h)
    return [x_next, h_min]


def _fmin(a, b):
    import casadi as ca
    return ca.fmin(a, b)


def _beta_parts(never_inline=False):
    """CasADi SX Functions of the parts of (18) the manifest has no kernel for: the rigid
    forcing, one propeller's torque tau_i and I_{3,6}. never_inline keeps a call of tau_i a
    call inside an SX graph (one copy of it in the C, called once per propeller)."""
    import casadi as ca

    from .. import control, dynamics
    from ..symbols import N_PROP_STATE
    from . import casadi_c

    def sub(name, source, inputs, outputs):
        return casadi_c.casadi_function(Kernel(name, source, "", "", inputs, outputs), None)

    rigid = sub("beta_rigid_forcing", dynamics.rigid_forcing, (q, qdot, r_C, I, m, g), (A("f", 6),))
    torque = sub("beta_propeller_torque", dynamics.propeller_torque,
                 (A("col", N_PROP_STATE), Jp, A("omega", 3)), (A("tau", 3),))
    if never_inline:
        sym = torque.sx_in()
        torque = ca.Function(torque.name(), sym, torque.call(sym), torque.name_in(), torque.name_out(),
                             {"never_inline": True})
    guard = sub("beta_guard", lambda v, kappa: control.guard_component(v, 3, kappa),
                (A("v", 6), A("kappa")), (A("v_guarded", 6),))
    return rigid, torque, guard


def _beta_law(cs, ins, a_hat, parts):
    """v of (18) from the estimated term a_hat (6,), on the CasADi forms of the parts:

        acc = qddot_ref - [0; Gamma_dot omega] - KP (q - q_ref) - KD (qdot - qdot_ref) - a_hat
        v   = I_{3,6}(M [acc_tran; Gamma^-1 acc_rot] - rigid_forcing + [0; sum_i tau_i])"""
    import casadi as ca

    rigid, torque, guard = parts
    mass, gdot, rates = cs("mass_matrix"), cs("euler_rates_matrix_dot"), cs("body_rates")
    x, xd = ins["q"], ins["qdot"]
    omega = rates(x, xd)
    acc = (ins["qddot_ref"] - ca.vertcat(ca.DM.zeros(3, 1), ca.mtimes(gdot(x, xd), omega))
           - ca.mtimes(ins["KP"], x - ins["q_ref"]) - ca.mtimes(ins["KD"], xd - ins["qdot_ref"]) - a_hat)
    # Gamma^-1 acc_rot is body_rates(q, acc): body_rates reads only the rotational half
    b_acc = ca.vertcat(acc[0:3], rates(x, acc))
    f = rigid(x, xd, ins["r_C"], ins["I"], ins["m"], ins["g"])
    for i in range(ins["prop"].shape[1]):
        f = f - ca.vertcat(ca.DM.zeros(3, 1), torque(ins["prop"][:, i], ins["J"], omega))
    v = ca.mtimes(mass(x, ins["r_C"], ins["I"], ins["m"]), b_acc) - f
    return guard(v, ins["kappa"])


def _beta(cs, ins):
    """(18) assembled in MX from smaller kernels, called rather than inlined: the same
    function as control.beta (its SymPy form, the reference), with
    a_hat = theta_bar^T Phi - w, so the C holds M, the rigid forcing, one propeller's
    torque tau_i (called once per propeller) and Phi as separate functions and the
    products as loops, instead of the fully expanded SX of (18). The paper's signature,
    bound for the tests; the control step calls beta_given."""
    import casadi as ca

    a_hat = ca.mtimes(cs("regressor")(ins["q"], ins["qdot"], ins["m"], ins["g"]).T, ins["theta_bar"]).T - ins["w"]
    return [_beta_law(cs, ins, a_hat, _beta_parts())]


def _beta_given(cs, ins):
    """(18) given a_hat (control.beta_given) as ONE SX graph composed from the parts' SX
    Functions (products stay factored as the parts write them, not SymPy-expanded), with
    common subexpressions merged by casadi_c (casadi.cse): sin/cos of q are evaluated once.
    Each propeller's torque stays a call of one static copy (four calls): decision D-36."""
    return [_beta_law(cs, ins, ins["a_hat"], _beta_parts(never_inline=True))]


def _emod_rk4(cs, ins):
    """RK4 of (47) through mrac.rk4_step on the CasADi form of emod_rhs."""
    rhs = cs("emod_rhs")
    args = [ins[k] for k in ("e", "phi", "P", "gamma", "sigma")]
    x_next, _ = mrac.rk4_step(lambda s: rhs(s, *args), ins["theta_hat"], ins["dt"])
    return [x_next]


KERNELS = (
    Kernel("rotation", kinematics.rotation, "§III-A", "R(q), body to inertial",
           (q,), (A("R", 3, 3),)),
    Kernel("euler_rates_matrix", kinematics.euler_rates_matrix, "(1)", "Gamma(q)",
           (q,), (A("Gamma", 3, 3),)),
    Kernel("euler_rates_matrix_dot", kinematics.euler_rates_matrix_dot, "(17)", "dGamma/dt",
           (q, qdot), (A("Gamma_dot", 3, 3),)),
    Kernel("body_rates", kinematics.body_rates, "(1)", "omega = Gamma^-1 qdot[3:6], rad/s, J",
           (q, qdot), (A("omega", 3, doc="rad/s, J"),)),
    Kernel("mass_matrix", dynamics.mass_matrix, "(3)", "generalized mass matrix",
           (q, r_C, I, m), (A("M", 6, 6),)),
    Kernel("vehicle_inertia", propellers.vehicle_mass_properties, "(7)-(11)",
           "mass, centre of mass and inertia about A of frame + propellers",
           (A("alpha", 4), A("Omega", 4), A("m_f"), A("r_f", 3), A("I_f", 3, 3), A("m_p"), Jp) + geom[:3],
           (A("m"), A("r_C", 3), A("I", 3, 3))),
    Kernel("rotor_terms", dynamics.rotor_terms, "(5), (7)-(11)",
           "propeller terms of (5): counter-torque, tilt-rotor gyroscopic, gyroscopic, I_dot omega",
           (q, qdot, prop, Jp), (A("terms", 4, 3),)),
    Kernel("dynamics_forces", dynamics.forcing, "(4)-(5)", "[f_dyn,tran; f_dyn,rot]",
           (q, qdot, r_C, I, m, g, prop, Jp), (A("f", 6),)),
    Kernel("input_matrix", dynamics.input_matrix, "(6)", "G(q)",
           (q,), (A("G", 6, N_U),)),
    Kernel("regressor", regressor.regressor, "(21)-(22)", "regressor Phi",
           (q, qdot, m, g), (A("Phi", N_PHI),)),
    Kernel("theta", regressor.theta, "(19)-(20)", "parameter matrix Theta",
           (r_C, I), (A("Theta", *th),)),
    Kernel("phi_ref", control.phi_ref, "(12)-(13)", "reference roll angle",
           (A("v_tran", 3, doc="N, inertial"), A("theta_ref", doc="rad"), A("psi_ref", doc="rad"), A("kappa", doc="N")),
           (A("phi_ref", doc="rad"),)),
    Kernel("beta", control.beta, "(18)", "feedback-linearizing law",
           (q, qdot, A("q_ref", N_Q), A("qdot_ref", N_Q), A("qddot_ref", N_Q), A("w", 6), theta_bar,
            r_C, I, m, g, prop, Jp, A("KP", 6, 6), A("KD", 6, 6), A("kappa")),
           (A("v", 6),), compose=_beta, composes=("regressor", "mass_matrix", "euler_rates_matrix_dot",
                                                  "body_rates"), symbolic="MX"),
    Kernel("beta_given", control.beta_given, "(18)", "feedback-linearizing law given a_hat = Theta_bar^T Phi - w",
           (q, qdot, A("q_ref", N_Q), A("qdot_ref", N_Q), A("qddot_ref", N_Q),
            A("a_hat", 6, doc="m/s², rad/s²: Theta_hat^T Phi"), r_C, I, m, g, prop, Jp, A("KP", 6, 6), A("KD", 6, 6),
            A("kappa")),
           (A("v", 6),), compose=_beta_given, composes=("mass_matrix", "euler_rates_matrix_dot", "body_rates")),
    Kernel("control_input", control.control_input, "(14), (16)", "u from v",
           (A("v", 6), A("q_ref", N_Q)), (A("u", N_U, doc="[u5, u1, u2, u3, u4]"),)),
    Kernel("allocation_matrix", allocation.allocation_matrix, "(29)", "Q from geometry",
           geom, (A("Q", N_U, 8),)),
    Kernel("allocate_independent", allocation.independent_tilts, "(30)-(32)", "Theorem 4.2",
           (A("u", N_U),) + geom, (A("T", 4), A("alpha", 4)), bind=False),
    Kernel("allocate_equal", allocation.equal_tilts, "(34)-(35)", "Theorem 4.3",
           (A("u", N_U),) + geom, (A("T", 4), A("alpha", 4)), bind=False),
    Kernel("lyapunov_p", mrac.lyapunov_p, "(40)", "P for diagonal K_P, K_D, Q_1",
           (A("kp", 6, doc="diagonal of K_P"), A("kd", 6, doc="diagonal of K_D"), A("q1", N_E, doc="diagonal of Q_1")),
           (A("P", N_E, N_E),)),
    Kernel("constraint_h", mrac.constraint_h, "(38)", "constraint function h",
           (e, dtheta, M, gamma, h_max), (A("h"),)),
    Kernel("barrier_v", mrac.barrier_v, "(39)", "barrier Lyapunov function V",
           (e, dtheta, P, M, gamma, h_max), (A("V"),)),
    Kernel("eta", mrac.eta, "(44)", "eta = e^T [P + V M] B",
           (e, dtheta, P, M, gamma, h_max), (A("eta", 6),)),
    Kernel("adaptive_w", mrac.adaptive_w, "(36)", "virtual input w",
           (theta_hat, theta_bar, phi), (A("w", 6),)),
    Kernel("mrac_rhs", mrac.constrained_rhs, "(46)", "constrained robust MRAC right-hand side",
           (theta_hat, e, phi, theta_bar, P, M, gamma, h_max, sigma, p_exp), (A("theta_hat_dot", *th),)),
    Kernel("emod_rhs", mrac.emod_rhs, "(47)", "e-modification right-hand side",
           (theta_hat, e, phi, P, gamma, sigma), (A("theta_hat_dot", *th),)),
    Kernel("mrac_rk4", mrac.rk4_step, "(46)", "one RK4 step of (46); h_min over the stages",
           (theta_hat, e, phi, theta_bar, P, M, gamma, h_max, sigma, p_exp, A("dt", doc="s")),
           (A("theta_hat_next", *th), A("h_min")), compose=_mrac_rk4, composes=("mrac_rhs", "constraint_h")),
    Kernel("emod_rk4", mrac.rk4_step, "(47)", "one RK4 step of (47)",
           (theta_hat, e, phi, P, gamma, sigma, A("dt", doc="s")),
           (A("theta_hat_next", *th),), compose=_emod_rk4, composes=("emod_rhs",)),
    # The simulator's plant (derive/plant.py, Kane's method): not the controller's model.
    Kernel("plant_dynamics", plant.plant_equations, "(2)-(11) by Kane's method",
           "plant: M_k u' = F_k of frame + 4 propellers + an external force (the rope)",
           (q, A("u", 6, doc="[v_A (m/s, inertial); omega (rad/s, body)]"), A("m_f", doc="kg"),
            A("r_f", 3, doc="m, body"), A("I_f", 3, 3, doc="kg m², frame's central inertia"), A("m_p", doc="kg"),
            Jp) + geom + (g, prop, A("T", 4, doc="N"), A("F_ext", 3, doc="N, inertial"),
                          A("r_ext", 3, doc="m, body")),
           (A("M_k", 6, 6), A("F_k", 6))),
)
