"""The C interface of the control step, declared once.

The four structs of ``cpp/tr_controller.h``'s API (``tr_params``, ``tr_meas``,
``tr_ref``, ``tr_cmd``), their fields with shapes and units, the physical range
and rule of every parameter (decision D-28), the choices of the enumerated
parameters and the status bits of a step. ``make derive`` writes from this
module the C structs, enums and field tables (``generated/tr_interface.h``), the
binding's field tables (X-macros of that header, expanded by
``cpp/bind_controller.cpp``), the typing stubs (``generated/kernels.pyi``,
``generated/kernels_f32.pyi``) and the Python field lists the runtime imports
(``generated/interface.py``, installed as ``tiltmrac.interface``). The
dimensions are those of ``derive/symbols.py``.

Shapes: ``()`` a scalar, ``(n,)`` a vector, ``(r, c)`` a matrix, row-major in
these structs (column-major only inside the generated kernels). Units SI,
angles rad, frames as in docs/conventions.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .symbols import N_E, N_PHI, N_PROP, N_Q, N_THETA_COLS, N_U

#: The interval of a range's scope: every entry, or the diagonal of a symmetric PD matrix
#: (whose off-diagonal entries are then bounded by |a_ij| <= sqrt(a_ii a_jj)).
ENTRIES, DIAGONAL = "entries", "diagonal"


@dataclass(frozen=True)
class Range:
    """lo <= x <= hi (strict where lo_open / hi_open) over scope, and why these bounds."""
    lo: float
    hi: float
    lo_open: bool
    hi_open: bool
    scope: str
    why: str


@dataclass(frozen=True)
class Choice:
    """One value of an enumerated parameter: its TOML/Python name and what it means."""
    name: str
    doc: str = ""


@dataclass(frozen=True)
class Field:
    """One field of a struct.

    shape: () scalar, (n,) vector, (r, c) row-major matrix; unit: SI unit ("" for none);
    doc: the C comment. A parameter may carry a range (checked by tr_controller_init
    first), a rule (what init also requires: "must ..." text without "must "), choices
    (an enumerated int32 field, C enum ``ctype``) and optional (the binding may omit it).
    ``int32`` marks an int32_t field that is not enumerated (tr_cmd.status).
    """
    name: str
    shape: tuple
    unit: str
    doc: str
    range: Range | None = None
    rule: str = ""
    choices: tuple = ()
    ctype: str = ""
    optional: bool = False
    int32: bool = False

    @property
    def numel(self) -> int:
        return math.prod(self.shape)

    @property
    def is_real(self) -> bool:
        return not (self.choices or self.int32)


@dataclass(frozen=True)
class Struct:
    """A C struct of the API: C name, binding class name, doc, fields in struct order."""
    c_name: str
    py_name: str
    doc: str
    fields: tuple

    def field(self, name: str) -> Field:
        return next(f for f in self.fields if f.name == name)


@dataclass(frozen=True)
class Bit:
    """A status bit of tr_cmd.status: its flag name (Command.flags(), STATUS_<flag>), bit, doc."""
    flag: str
    bit: int
    doc: str

    @property
    def c_name(self) -> str:
        """TR_WARN_<flag> for a warning, TR_<flag> (TR_ERR_...) for an error."""
        return f"TR_{self.flag}" if self.flag.startswith("ERR_") else f"TR_WARN_{self.flag}"

    @property
    def is_error(self) -> bool:
        return self.bit & ERROR_MASK != 0


def _r(lo, hi, lo_open, hi_open, why, scope=ENTRIES):
    return Range(float(lo), float(hi), bool(lo_open), bool(hi_open), scope, why)


_SPD = "be finite, symmetric and positive definite"
_ARM = "rotor arm of a multirotor: centimetres to a few metres"
_THETA = "acceleration-level gain (D-5): 1e6 m/s^2 per unit of Phi is no airframe's"
_PI_2 = 1.5707963267948966
NTH = (N_PHI, N_THETA_COLS)

#: Parameters; validated by tr_controller_init (decision D-28: the ranges are wide, any multirotor
#: from a 1 g micro air vehicle to a 100 kg lifter fits; they keep out values no airframe has).
PARAMS = Struct("tr_params", "", "Parameters; validated by tr_controller_init. Row-major matrices.", (
    Field("Lx", (), "m", "propeller geometry (docs/conventions.md)", _r(0, 5, 1, 0, _ARM)),
    Field("Ly", (), "m", "propeller geometry (docs/conventions.md)", _r(0, 5, 1, 0, _ARM)),
    Field("Lz", (), "m", "height of the rotor plane above A",
          _r(0, 5, 0, 0, "rotor plane above A: zero to a few metres")),
    Field("k", (), "N s^2", "thrust coefficient of (27): T = k Omega_dot^2",
          _r(1e-9, 1, 0, 0, "T = k Omega^2 (rad/s): 1e-9 for a 3 cm propeller, 1 far beyond a 2 m one")),
    Field("kT", (), "m", "drag-to-thrust ratio of (28)",
          _r(0, 0.5, 1, 0, "drag torque per thrust: 0.01-0.05 m for real propellers")),
    Field("m", (), "kg", "the UAV's mass (decision D-12)",
          _r(1e-3, 100, 0, 0, "from a 1 g micro air vehicle to a 100 kg heavy-lift multirotor")),
    Field("g", (), "m/s^2", "gravity",
          _r(1, 25, 0, 0, "surface gravity from the Moon (1.62) to Jupiter (24.8)")),
    Field("r_C", (3,), "m", "estimate r_C_bar of the centre of mass from A, body frame",
          _r(-5, 5, 0, 0, "the centre of mass lies within the airframe (arms <= 5 m)")),
    Field("I", (3, 3), "kg m^2", "estimate I_bar of the inertia about A (symmetric PD)",
          _r(1e-7, 1e3, 0, 0, "a 27 g quadcopter has 1.4e-5, a 100 kg one over 3 m about 1e2", DIAGONAL), _SPD),
    Field("J", (3,), "kg m^2", "propeller principal inertia (Jx blade axis, Jy, Jz)",
          _r(0, 1, 0, 0, "propeller inertia: 0 (massless) to far beyond a 2 m blade")),
    Field("KP", (6, 6), "1/s^2", "PD gain of (18), symmetric PD",
          _r(0, 1e4, 1, 0, "PD gain: a natural frequency sqrt(KP) below 100 rad/s, far beyond any airframe's",
             DIAGONAL), _SPD),
    Field("KD", (6, 6), "1/s", "PD gain of (18), symmetric PD",
          _r(0, 1e3, 1, 0, "PD gain: a damping rate below 1000 1/s, far beyond any airframe's", DIAGONAL), _SPD),
    Field("P", (N_E, N_E), "", "solution of (40) for KP, KD, Q1 (computed on the host, SciPy)", None,
          "be finite and solve (40) for KP, KD, Q1, or be all zero with KP, KD, Q1 diagonal (init computes it)",
          optional=True),
    Field("Q1", (N_E, N_E), "", "weight of (40); init checks the residual of (40)",
          _r(1e-6, 1e6, 0, 0, "a weight of (40): six decades either side of 1 cover any choice of units",
             DIAGONAL), _SPD),
    Field("M", (N_E, N_E), "", "constraint weight of (38), symmetric PD",
          _r(1e-6, 1e6, 0, 0, "a weight of (38): six decades either side of 1 cover any choice of units",
             DIAGONAL), _SPD),
    Field("gamma", (N_PHI,), "", "Gamma = diag(gamma) > 0",
          _r(1e-6, 1e9, 0, 0, "adaptation rate: below 1e-6 nothing adapts, above 1e9 one step jumps")),
    Field("theta_bar", NTH, "", "Theta_bar, acceleration level", _r(-1e6, 1e6, 0, 0, _THETA),
          "be zero outside the block structure of (18) when adapt is blocks (D-19)"),
    Field("theta0", NTH, "", "Theta_hat(t0)", _r(-1e6, 1e6, 0, 0, _THETA),
          "be zero outside the block structure of (18) when adapt is blocks, and inside the set (37) at e = 0"),
    Field("h_max", (), "", "barrier level of (38), > 0",
          _r(1e-9, 1e9, 0, 0, "barrier level of (38): h compares it with e^T M e, finite within nine decades of 1")),
    Field("sigma", (), "", "robustness gain of (46), (47), >= 0",
          _r(0, 1e3, 0, 0, "robustness gain of (46), (47): leakage faster than 1e3 erases any adaptation")),
    Field("p", (), "", "exponent of (46), a natural number",
          _r(1, 10, 0, 0, "exponent of (46): a power of the norm of e^T P B, finite in double up to 10"),
          "be a natural number"),
    Field("kappa", (), "N", "mu_kappa threshold of I_{3,3}, I_{3,6}, > 0",
          _r(0, 1e3, 1, 0, "thrust threshold of mu_kappa, a fraction of the hover thrust"),
          "be below the hover thrust m g"),
    Field("dt", (), "s", "control period (RK4 step of Theta_hat)",
          _r(1e-4, 0.1, 0, 0, "control period: from a 10 kHz to a 10 Hz loop")),
    Field("T_max", (), "N", "per-propeller thrust limit",
          _r(0, 1e4, 1, 0, "per-propeller thrust limit: up to a tonne")),
    Field("alpha_max", (), "rad", "tilt limit |alpha_i| <= alpha_max (<= pi/2)",
          _r(0, _PI_2, 1, 0, "tilt limit in (0, pi/2]")),
    Field("theta_max", (), "rad", "|theta| limit for a valid measurement (< pi/2)",
          _r(0, _PI_2, 1, 1, "pitch limit below pi/2, where Gamma(q) is singular")),
    Field("phi_filter_hz", (), "Hz",
          "bandwidth of the filter giving phi_ref_dot, phi_ref_ddot; wn = 2 pi phi_filter_hz: wn dt <= 0.8 "
          "(the discretization is stable below 0.83) and wn^2 |r_C| <= g / 2 (phi_ref_ddot feeds back into "
          "v_tran through r_C^x: loop gain ~ wn^2 |r_C| / g, decision D-9)",
          _r(0, 1e3, 1, 0, "phi_ref filter bandwidth; also bounded by dt and r_C (the rule)"),
          "keep 2 pi f dt <= 0.8 (a stable filter) and (2 pi f)^2 |r_C| <= g / 2 (D-9)"),
    Field("law", (), "", "which adaptive law drives w (36)", None, "be none, mrac or emod",
          (Choice("none"), Choice("mrac", "(46)"), Choice("emod", "(47)")), "tr_law"),
    Field("alloc", (), "", "which allocation realizes u", None,
          "be independent, equal, bounded or locked (locked: a regular untilted allocation)",
          (Choice("independent", "Theorem 4.2"), Choice("equal", "Theorem 4.3"),
           Choice("bounded", "equal tilts, 0 <= T <= T_max (errata 11)"),
           Choice("locked", "every alpha_i held at 0 (the conventional quadcopter, a baseline): T realizes "
                            "[F_z, M_x, M_y, M_z] exactly and the F_x demand u5 is left unrealized")), "tr_alloc"),
    Field("adapt", (), "", "which entries of Theta_hat adapt (decision D-19)", None, "be blocks or full",
          (Choice("blocks", "the 117 entries the structure of Theta in (18) admits (theta_bar, theta0 must be "
                            "zero elsewhere)"), Choice("full", "all 234")), "tr_adapt"),
))

MEAS = Struct("tr_meas", "Measurement", "Measurements at one sample.", (
    Field("q", (N_Q,), "m, rad", "position of A (m, inertial), roll, pitch, yaw (rad)"),
    Field("qdot", (N_Q,), "m/s, rad/s", "inertial velocity, Euler angle rates"),
    Field("alpha", (N_PROP,), "rad", "tilt angles"),
    Field("alpha_dot", (N_PROP,), "rad/s", "tilt rates"),
    Field("Omega", (N_PROP,), "rad", "blade angles"),
    Field("Omega_dot", (N_PROP,), "rad/s", "signed spin rates"),
))

REF = Struct("tr_ref", "Reference", "Reference at one sample: r_ref, theta_ref, psi_ref and their derivatives.", (
    Field("r", (3,), "m", "position, inertial"),
    Field("r_dot", (3,), "m/s", "velocity, inertial"),
    Field("r_ddot", (3,), "m/s^2", "acceleration, inertial"),
    Field("theta", (), "rad", "pitch"),
    Field("theta_dot", (), "rad/s", "pitch rate"),
    Field("theta_ddot", (), "rad/s^2", "pitch acceleration"),
    Field("psi", (), "rad", "yaw"),
    Field("psi_dot", (), "rad/s", "yaw rate"),
    Field("psi_ddot", (), "rad/s^2", "yaw acceleration"),
))

CMD = Struct("tr_cmd", "Command", "The command of one step.", (
    Field("T", (N_PROP,), "N", "thrusts, 0 <= T_i <= T_max"),
    Field("alpha", (N_PROP,), "rad", "tilts, |alpha_i| <= alpha_max"),
    Field("u", (N_U,), "", "[u5, u1, u2, u3, u4] demanded by beta (before saturation)"),
    Field("v", (N_Q,), "", "beta (18)"),
    Field("e", (N_E,), "", "tracking error [q - q_ref; qdot - qdot_ref] of the step (q_ref with phi_ref)"),
    Field("phi_ref", (), "rad", "reference roll used in this step"),
    Field("h", (), "", "constraint function (38) at the sample"),
    Field("V", (), "", "barrier Lyapunov function (39) at the sample (0 if h <= 0)"),
    Field("dtheta_norm", (), "", "|Theta_hat - Theta_bar|_{F, Gamma^-1}"),
    Field("status", (), "", "TR_* bits", int32=True),
))

STRUCTS = (PARAMS, MEAS, REF, CMD)

#: Bits at or above 1 << 8 are errors: the command is the last good one and nothing advanced.
ERROR_MASK = 0xFF00

#: Status bits of one step (0 = nominal). Errors mean the command is the last good one (hover
#: trim before the first good step) and nothing was advanced: Theta_hat, the phi_ref filter,
#: t_prev and the step count are as before the step.
STATUS = (
    Bit("THRUST_SATURATED", 1 << 0, "some T_i clipped to [0, T_max]"),
    Bit("TILT_SATURATED", 1 << 1, "some alpha_i clipped to [-alpha_max, alpha_max]"),
    Bit("UNREALIZED", 1 << 2, "the saturated command misses u by more than 1 % of |u|"),
    Bit("LOW_THRUST", 1 << 3, "vertical demand u1 or v_z at or below kappa (zero or negative thrust asked; "
                              "allocation and saturation keep T_i >= 0)"),
    Bit("BARRIER_STEP", 1 << 4, "(46): RK4 crossed h <= 0 even with 16 substeps: Theta_hat frozen"),
    Bit("BARRIER_SUBSTEP", 1 << 5, "(46): step split into substeps to stay inside h > 0"),
    Bit("OUTSIDE_BARRIER", 1 << 6, "h <= 0 at the sample: (46) undefined, Theta_hat frozen, V = 0"),
    Bit("ERR_INPUT", 1 << 8, "non-finite measurement or reference, or t not increasing"),
    Bit("ERR_ATTITUDE", 1 << 9, "|theta| >= theta_max (Gamma singular at 90 deg)"),
    Bit("ERR_ADAPT_STEP", 1 << 10, "the adaptive law's step would move Theta_hat by more than the diameter "
                                   "2 sqrt(h_max) of the constraint set (37) in the Gamma^-1 norm: the sample is "
                                   "refused as implausible (docs/controller.md)"),
    Bit("ERR_NUMERIC", 1 << 11, "a non-finite intermediate; last good command held"),
)
