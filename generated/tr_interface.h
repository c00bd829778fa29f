/* ========================================================================
 * GENERATED FILE - DO NOT EDIT BY HAND.
 * Contents:    the structs, enums, status bits and field tables of the control step's C API
 * Derived by:  derive.interface
 * Template:    derive/codegen/templates/tr_interface.h.jinja
 * Inputs:      derivation sha256 e46441a1f547b9c6 over derive/codegen/generate.py,
 *              derive/codegen/render_interface.py, derive/codegen/templates/_box.jinja,
 *              derive/interface.py, derive/symbols.py; sympy 1.14.0, casadi 3.8.2, jinja2 3.1.6
 * Regenerate:  make derive
 * ======================================================================== */
/* The C interface of the control step (cpp/tr_controller.h): the parameters, measurements,
 * reference and command of one step, their enums and status bits, and tables of their fields
 * as X-macros (X(name, rows, cols, ...): rows = 0 for a scalar, cols = 0 for a vector; matrices
 * row-major), expanded by cpp/tr_controller.c and the Python binding. Declared once in
 * derive/interface.py; the dimensions are those of derive/symbols.py (tr_dims.h). */
#ifndef TR_INTERFACE_H
#define TR_INTERFACE_H

#include <stdint.h>

#include "tr_dims.h"
#include "tr_real.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Which adaptive law drives w (36) (tr_params.law). */
typedef enum {
  TR_LAW_NONE = 0,
  TR_LAW_MRAC = 1,  /* (46) */
  TR_LAW_EMOD = 2  /* (47) */
} tr_law;
#define TR_CHOICES_law "none", "mrac", "emod"

/* Which allocation realizes u (tr_params.alloc). */
typedef enum {
  TR_ALLOC_INDEPENDENT = 0,  /* Theorem 4.2 */
  TR_ALLOC_EQUAL = 1,  /* Theorem 4.3 */
  TR_ALLOC_BOUNDED = 2,  /* equal tilts, 0 <= T <= T_max (errata 11) */
  TR_ALLOC_LOCKED = 3  /* every alpha_i held at 0 (the conventional quadcopter, a baseline): T realizes [F_z, M_x, M_y, M_z] exactly and the F_x demand u5 is left unrealized */
} tr_alloc;
#define TR_CHOICES_alloc "independent", "equal", "bounded", "locked"

/* Which entries of Theta_hat adapt (decision D-19) (tr_params.adapt). */
typedef enum {
  TR_ADAPT_BLOCKS = 0,  /* the 117 entries the structure of Theta in (18) admits (theta_bar, theta0 must be zero elsewhere) */
  TR_ADAPT_FULL = 1  /* all 234 */
} tr_adapt;
#define TR_CHOICES_adapt "blocks", "full"

/* Parameters; validated by tr_controller_init. Row-major matrices. */
typedef struct {
  casadi_real Lx;               /* m, propeller geometry (docs/conventions.md) */
  casadi_real Ly;               /* m, propeller geometry (docs/conventions.md) */
  casadi_real Lz;               /* m, height of the rotor plane above A */
  casadi_real k;                /* N s^2, thrust coefficient of (27): T = k Omega_dot^2 */
  casadi_real kT;               /* m, drag-to-thrust ratio of (28) */
  casadi_real m;                /* kg, the UAV's mass (decision D-12) */
  casadi_real g;                /* m/s^2, gravity */
  casadi_real r_C[3];           /* m, estimate r_C_bar of the centre of mass from A, body frame */
  casadi_real I[9];             /* kg m^2, estimate I_bar of the inertia about A (symmetric PD) (3 x 3, row-major) */
  casadi_real J[3];             /* kg m^2, propeller principal inertia (Jx blade axis, Jy, Jz) */
  casadi_real KP[36];           /* 1/s^2, PD gain of (18), symmetric PD (6 x 6, row-major) */
  casadi_real KD[36];           /* 1/s, PD gain of (18), symmetric PD (6 x 6, row-major) */
  casadi_real P[144];           /* solution of (40) for KP, KD, Q1 (computed on the host, SciPy) (12 x 12, row-major) */
  casadi_real Q1[144];          /* weight of (40); init checks the residual of (40) (12 x 12, row-major) */
  casadi_real M[144];           /* constraint weight of (38), symmetric PD (12 x 12, row-major) */
  casadi_real gamma[39];        /* Gamma = diag(gamma) > 0 */
  casadi_real theta_bar[234];   /* Theta_bar, acceleration level (39 x 6, row-major) */
  casadi_real theta0[234];      /* Theta_hat(t0) (39 x 6, row-major) */
  casadi_real h_max;            /* barrier level of (38), > 0 */
  casadi_real sigma;            /* robustness gain of (46), (47), >= 0 */
  casadi_real p;                /* exponent of (46), a natural number */
  casadi_real kappa;            /* N, mu_kappa threshold of I_{3,3}, I_{3,6}, > 0 */
  casadi_real dt;               /* s, control period (RK4 step of Theta_hat) */
  casadi_real T_max;            /* N, per-propeller thrust limit */
  casadi_real alpha_max;        /* rad, tilt limit |alpha_i| <= alpha_max (<= pi/2) */
  casadi_real theta_max;        /* rad, |theta| limit for a valid measurement (< pi/2) */
  casadi_real phi_filter_hz;    /* Hz, bandwidth of the filter giving phi_ref_dot, phi_ref_ddot; wn = 2 pi phi_filter_hz: wn dt <= 0.8 (the discretization is stable below 0.83) and wn^2 |r_C| <= g / 2 (phi_ref_ddot feeds back into v_tran through r_C^x: loop gain ~ wn^2 |r_C| / g, decision D-9) */
  int32_t law;                  /* tr_law: which adaptive law drives w (36) */
  int32_t alloc;                /* tr_alloc: which allocation realizes u */
  int32_t adapt;                /* tr_adapt: which entries of Theta_hat adapt (decision D-19) */
} tr_params;

/* Measurements at one sample. */
typedef struct {
  casadi_real q[6];             /* m, rad, position of A (m, inertial), roll, pitch, yaw (rad) */
  casadi_real qdot[6];          /* m/s, rad/s, inertial velocity, Euler angle rates */
  casadi_real alpha[4];         /* rad, tilt angles */
  casadi_real alpha_dot[4];     /* rad/s, tilt rates */
  casadi_real Omega[4];         /* rad, blade angles */
  casadi_real Omega_dot[4];     /* rad/s, signed spin rates */
} tr_meas;

/* Reference at one sample: r_ref, theta_ref, psi_ref and their derivatives. */
typedef struct {
  casadi_real r[3];             /* m, position, inertial */
  casadi_real r_dot[3];         /* m/s, velocity, inertial */
  casadi_real r_ddot[3];        /* m/s^2, acceleration, inertial */
  casadi_real theta;            /* rad, pitch */
  casadi_real theta_dot;        /* rad/s, pitch rate */
  casadi_real theta_ddot;       /* rad/s^2, pitch acceleration */
  casadi_real psi;              /* rad, yaw */
  casadi_real psi_dot;          /* rad/s, yaw rate */
  casadi_real psi_ddot;         /* rad/s^2, yaw acceleration */
} tr_ref;

/* The command of one step. */
typedef struct {
  casadi_real T[4];             /* N, thrusts, 0 <= T_i <= T_max */
  casadi_real alpha[4];         /* rad, tilts, |alpha_i| <= alpha_max */
  casadi_real u[5];             /* [u5, u1, u2, u3, u4] demanded by beta (before saturation) */
  casadi_real v[6];             /* beta (18) */
  casadi_real e[12];            /* tracking error [q - q_ref; qdot - qdot_ref] of the step (q_ref with phi_ref) */
  casadi_real phi_ref;          /* rad, reference roll used in this step */
  casadi_real h;                /* constraint function (38) at the sample */
  casadi_real V;                /* barrier Lyapunov function (39) at the sample (0 if h <= 0) */
  casadi_real dtheta_norm;      /* |Theta_hat - Theta_bar|_{F, Gamma^-1} */
  int32_t status;               /* TR_* bits */
} tr_cmd;

/* Status bits of tr_cmd.status (0 = nominal). Errors (within TR_ERR_MASK) mean the command is
 * the last good one (hover trim before the first good step) and nothing was advanced: Theta_hat,
 * the phi_ref filter, t_prev and the step count are as before the step. */
enum {
  TR_OK = 0,
  TR_WARN_THRUST_SATURATED = 1 << 0,  /* some T_i clipped to [0, T_max] */
  TR_WARN_TILT_SATURATED = 1 << 1,  /* some alpha_i clipped to [-alpha_max, alpha_max] */
  TR_WARN_UNREALIZED = 1 << 2,  /* the saturated command misses u by more than 1 % of |u| */
  TR_WARN_LOW_THRUST = 1 << 3,  /* vertical demand u1 or v_z at or below kappa (zero or negative thrust asked; allocation and saturation keep T_i >= 0) */
  TR_WARN_BARRIER_STEP = 1 << 4,  /* (46): RK4 crossed h <= 0 even with 16 substeps: Theta_hat frozen */
  TR_WARN_BARRIER_SUBSTEP = 1 << 5,  /* (46): step split into substeps to stay inside h > 0 */
  TR_WARN_OUTSIDE_BARRIER = 1 << 6,  /* h <= 0 at the sample: (46) undefined, Theta_hat frozen, V = 0 */
  TR_ERR_INPUT = 1 << 8,  /* non-finite measurement or reference, or t not increasing */
  TR_ERR_ATTITUDE = 1 << 9,  /* |theta| >= theta_max (Gamma singular at 90 deg) */
  TR_ERR_ADAPT_STEP = 1 << 10,  /* the adaptive law's step would move Theta_hat by more than the diameter 2 sqrt(h_max) of the constraint set (37) in the Gamma^-1 norm: the sample is refused as implausible (docs/controller.md) */
  TR_ERR_NUMERIC = 1 << 11  /* a non-finite intermediate; last good command held */
};
#define TR_ERR_MASK 0xFF00
/* X(flag, bit): Command.flags() names, STATUS_<flag> in Python */
#define TR_STATUS_BITS(X) X(THRUST_SATURATED, TR_WARN_THRUST_SATURATED) X(TILT_SATURATED, TR_WARN_TILT_SATURATED) X(UNREALIZED, TR_WARN_UNREALIZED) X(LOW_THRUST, TR_WARN_LOW_THRUST) X(BARRIER_STEP, TR_WARN_BARRIER_STEP) X(BARRIER_SUBSTEP, TR_WARN_BARRIER_SUBSTEP) X(OUTSIDE_BARRIER, TR_WARN_OUTSIDE_BARRIER) X(ERR_INPUT, TR_ERR_INPUT) X(ERR_ATTITUDE, TR_ERR_ATTITUDE) X(ERR_ADAPT_STEP, TR_ERR_ADAPT_STEP) X(ERR_NUMERIC, TR_ERR_NUMERIC)

/* Codes of the parameters (1-based, struct order; tr_controller_field_name(code) names one). */
enum {
  TR_FIELD_Lx = 1,
  TR_FIELD_Ly,
  TR_FIELD_Lz,
  TR_FIELD_k,
  TR_FIELD_kT,
  TR_FIELD_m,
  TR_FIELD_g,
  TR_FIELD_r_C,
  TR_FIELD_I,
  TR_FIELD_J,
  TR_FIELD_KP,
  TR_FIELD_KD,
  TR_FIELD_P,
  TR_FIELD_Q1,
  TR_FIELD_M,
  TR_FIELD_gamma,
  TR_FIELD_theta_bar,
  TR_FIELD_theta0,
  TR_FIELD_h_max,
  TR_FIELD_sigma,
  TR_FIELD_p,
  TR_FIELD_kappa,
  TR_FIELD_dt,
  TR_FIELD_T_max,
  TR_FIELD_alpha_max,
  TR_FIELD_theta_max,
  TR_FIELD_phi_filter_hz,
  TR_FIELD_law,
  TR_FIELD_alloc,
  TR_FIELD_adapt
};
#define TR_PARAMS_NFIELDS 30
#define TR_FIELD_NAME_SIZE 14  /* the longest field name + 1 */
#define TR_FIELD_TEXT_SIZE 100  /* the longest unit, why or rule text + 1 */

/* X(name): every parameter, in struct order */
#define TR_PARAMS_FIELDS(X) X(Lx) X(Ly) X(Lz) X(k) X(kT) X(m) X(g) X(r_C) X(I) X(J) X(KP) X(KD) X(P) X(Q1) X(M) X(gamma) X(theta_bar) X(theta0) X(h_max) X(sigma) X(p) X(kappa) X(dt) X(T_max) X(alpha_max) X(theta_max) X(phi_filter_hz) X(law) X(alloc) X(adapt)
/* X(name, rows, cols, optional): the real parameters (optional: the binding may omit it) */
#define TR_PARAMS_REAL_FIELDS(X) X(Lx, 0, 0, 0) X(Ly, 0, 0, 0) X(Lz, 0, 0, 0) X(k, 0, 0, 0) X(kT, 0, 0, 0) X(m, 0, 0, 0) X(g, 0, 0, 0) X(r_C, 3, 0, 0) X(I, 3, 3, 0) X(J, 3, 0, 0) X(KP, 6, 6, 0) X(KD, 6, 6, 0) X(P, 12, 12, 1) X(Q1, 12, 12, 0) X(M, 12, 12, 0) X(gamma, 39, 0, 0) X(theta_bar, 39, 6, 0) X(theta0, 39, 6, 0) X(h_max, 0, 0, 0) X(sigma, 0, 0, 0) X(p, 0, 0, 0) X(kappa, 0, 0, 0) X(dt, 0, 0, 0) X(T_max, 0, 0, 0) X(alpha_max, 0, 0, 0) X(theta_max, 0, 0, 0) X(phi_filter_hz, 0, 0, 0)
/* X(name, ctype): the enumerated parameters (values TR_CHOICES_<name>, in enum order) */
#define TR_PARAMS_ENUM_FIELDS(X) X(law, tr_law) X(alloc, tr_alloc) X(adapt, tr_adapt)
/* X(name, lo, hi, lo_open, hi_open, scope): the range of every parameter (decision D-28; scope
 * TR_RANGE_NONE where it has none) */
#define TR_PARAMS_RANGES(X) \
  X(Lx, TR_C(0.0), TR_C(5.0), 1, 0, TR_RANGE_ENTRIES) \
  X(Ly, TR_C(0.0), TR_C(5.0), 1, 0, TR_RANGE_ENTRIES) \
  X(Lz, TR_C(0.0), TR_C(5.0), 0, 0, TR_RANGE_ENTRIES) \
  X(k, TR_C(1e-09), TR_C(1.0), 0, 0, TR_RANGE_ENTRIES) \
  X(kT, TR_C(0.0), TR_C(0.5), 1, 0, TR_RANGE_ENTRIES) \
  X(m, TR_C(0.001), TR_C(100.0), 0, 0, TR_RANGE_ENTRIES) \
  X(g, TR_C(1.0), TR_C(25.0), 0, 0, TR_RANGE_ENTRIES) \
  X(r_C, TR_C(-5.0), TR_C(5.0), 0, 0, TR_RANGE_ENTRIES) \
  X(I, TR_C(1e-07), TR_C(1000.0), 0, 0, TR_RANGE_DIAGONAL) \
  X(J, TR_C(0.0), TR_C(1.0), 0, 0, TR_RANGE_ENTRIES) \
  X(KP, TR_C(0.0), TR_C(10000.0), 1, 0, TR_RANGE_DIAGONAL) \
  X(KD, TR_C(0.0), TR_C(1000.0), 1, 0, TR_RANGE_DIAGONAL) \
  X(P, TR_C(0.0), TR_C(0.0), 0, 0, TR_RANGE_NONE) \
  X(Q1, TR_C(1e-06), TR_C(1000000.0), 0, 0, TR_RANGE_DIAGONAL) \
  X(M, TR_C(1e-06), TR_C(1000000.0), 0, 0, TR_RANGE_DIAGONAL) \
  X(gamma, TR_C(1e-06), TR_C(1000000000.0), 0, 0, TR_RANGE_ENTRIES) \
  X(theta_bar, TR_C(-1000000.0), TR_C(1000000.0), 0, 0, TR_RANGE_ENTRIES) \
  X(theta0, TR_C(-1000000.0), TR_C(1000000.0), 0, 0, TR_RANGE_ENTRIES) \
  X(h_max, TR_C(1e-09), TR_C(1000000000.0), 0, 0, TR_RANGE_ENTRIES) \
  X(sigma, TR_C(0.0), TR_C(1000.0), 0, 0, TR_RANGE_ENTRIES) \
  X(p, TR_C(1.0), TR_C(10.0), 0, 0, TR_RANGE_ENTRIES) \
  X(kappa, TR_C(0.0), TR_C(1000.0), 1, 0, TR_RANGE_ENTRIES) \
  X(dt, TR_C(0.0001), TR_C(0.1), 0, 0, TR_RANGE_ENTRIES) \
  X(T_max, TR_C(0.0), TR_C(10000.0), 1, 0, TR_RANGE_ENTRIES) \
  X(alpha_max, TR_C(0.0), TR_C(1.5707963267948966), 1, 0, TR_RANGE_ENTRIES) \
  X(theta_max, TR_C(0.0), TR_C(1.5707963267948966), 1, 1, TR_RANGE_ENTRIES) \
  X(phi_filter_hz, TR_C(0.0), TR_C(1000.0), 1, 0, TR_RANGE_ENTRIES) \
  X(law, TR_C(0.0), TR_C(0.0), 0, 0, TR_RANGE_NONE) \
  X(alloc, TR_C(0.0), TR_C(0.0), 0, 0, TR_RANGE_NONE) \
  X(adapt, TR_C(0.0), TR_C(0.0), 0, 0, TR_RANGE_NONE)
/* X(name, unit, why, rule): the texts of every parameter's range and rule */
#define TR_PARAMS_TEXTS(X) \
  X(Lx, "m", "rotor arm of a multirotor: centimetres to a few metres", "") \
  X(Ly, "m", "rotor arm of a multirotor: centimetres to a few metres", "") \
  X(Lz, "m", "rotor plane above A: zero to a few metres", "") \
  X(k, "N s^2", "T = k Omega^2 (rad/s): 1e-9 for a 3 cm propeller, 1 far beyond a 2 m one", "") \
  X(kT, "m", "drag torque per thrust: 0.01-0.05 m for real propellers", "") \
  X(m, "kg", "from a 1 g micro air vehicle to a 100 kg heavy-lift multirotor", "") \
  X(g, "m/s^2", "surface gravity from the Moon (1.62) to Jupiter (24.8)", "") \
  X(r_C, "m", "the centre of mass lies within the airframe (arms <= 5 m)", "") \
  X(I, "kg m^2", "a 27 g quadcopter has 1.4e-5, a 100 kg one over 3 m about 1e2", "be finite, symmetric and positive definite") \
  X(J, "kg m^2", "propeller inertia: 0 (massless) to far beyond a 2 m blade", "") \
  X(KP, "1/s^2", "PD gain: a natural frequency sqrt(KP) below 100 rad/s, far beyond any airframe's", "be finite, symmetric and positive definite") \
  X(KD, "1/s", "PD gain: a damping rate below 1000 1/s, far beyond any airframe's", "be finite, symmetric and positive definite") \
  X(P, "", "", "be finite and solve (40) for KP, KD, Q1, or be all zero with KP, KD, Q1 diagonal (init computes it)") \
  X(Q1, "", "a weight of (40): six decades either side of 1 cover any choice of units", "be finite, symmetric and positive definite") \
  X(M, "", "a weight of (38): six decades either side of 1 cover any choice of units", "be finite, symmetric and positive definite") \
  X(gamma, "", "adaptation rate: below 1e-6 nothing adapts, above 1e9 one step jumps", "") \
  X(theta_bar, "", "acceleration-level gain (D-5): 1e6 m/s^2 per unit of Phi is no airframe's", "be zero outside the block structure of (18) when adapt is blocks (D-19)") \
  X(theta0, "", "acceleration-level gain (D-5): 1e6 m/s^2 per unit of Phi is no airframe's", "be zero outside the block structure of (18) when adapt is blocks, and inside the set (37) at e = 0") \
  X(h_max, "", "barrier level of (38): h compares it with e^T M e, finite within nine decades of 1", "") \
  X(sigma, "", "robustness gain of (46), (47): leakage faster than 1e3 erases any adaptation", "") \
  X(p, "", "exponent of (46): a power of the norm of e^T P B, finite in double up to 10", "be a natural number") \
  X(kappa, "N", "thrust threshold of mu_kappa, a fraction of the hover thrust", "be below the hover thrust m g") \
  X(dt, "s", "control period: from a 10 kHz to a 10 Hz loop", "") \
  X(T_max, "N", "per-propeller thrust limit: up to a tonne", "") \
  X(alpha_max, "rad", "tilt limit in (0, pi/2]", "") \
  X(theta_max, "rad", "pitch limit below pi/2, where Gamma(q) is singular", "") \
  X(phi_filter_hz, "Hz", "phi_ref filter bandwidth; also bounded by dt and r_C (the rule)", "keep 2 pi f dt <= 0.8 (a stable filter) and (2 pi f)^2 |r_C| <= g / 2 (D-9)") \
  X(law, "", "", "be none, mrac or emod") \
  X(alloc, "", "", "be independent, equal, bounded or locked (locked: a regular untilted allocation)") \
  X(adapt, "", "", "be blocks or full")
/* X(name, rows, cols): the real fields of tr_meas */
#define TR_MEAS_REAL_FIELDS(X) X(q, 6, 0) X(qdot, 6, 0) X(alpha, 4, 0) X(alpha_dot, 4, 0) X(Omega, 4, 0) X(Omega_dot, 4, 0)
/* X(name, rows, cols): the real fields of tr_ref */
#define TR_REF_REAL_FIELDS(X) X(r, 3, 0) X(r_dot, 3, 0) X(r_ddot, 3, 0) X(theta, 0, 0) X(theta_dot, 0, 0) X(theta_ddot, 0, 0) X(psi, 0, 0) X(psi_dot, 0, 0) X(psi_ddot, 0, 0)
/* X(name, rows, cols): the real fields of tr_cmd */
#define TR_CMD_REAL_FIELDS(X) X(T, 4, 0) X(alpha, 4, 0) X(u, 5, 0) X(v, 6, 0) X(e, 12, 0) X(phi_ref, 0, 0) X(h, 0, 0) X(V, 0, 0) X(dtheta_norm, 0, 0)
#define TR_MEAS_NREAL 28
#define TR_REF_NREAL 15

/* The tables agree with the structs: every real field holds rows x cols casadi_real, and the
 * all-real structs have no padding (the binding addresses fields by offset and entry count). */
#define TR_FIELD_NUMEL_(rows, cols) (((rows) ? (rows) : 1) * ((cols) ? (cols) : 1))
#define TR_PARAMS_SIZE_OK_(name, rows, cols, opt) \
  &&sizeof(((tr_params*)0)->name) == TR_FIELD_NUMEL_(rows, cols) * sizeof(casadi_real)
typedef char tr_params_fields_fit_[(1 TR_PARAMS_REAL_FIELDS(TR_PARAMS_SIZE_OK_)) ? 1 : -1];
#undef TR_PARAMS_SIZE_OK_
typedef char tr_meas_fields_fit_[(sizeof(tr_meas) == TR_MEAS_NREAL * sizeof(casadi_real)) ? 1 : -1];
typedef char tr_ref_fields_fit_[(sizeof(tr_ref) == TR_REF_NREAL * sizeof(casadi_real)) ? 1 : -1];

#ifdef __cplusplus
}
#endif
#endif /* TR_INTERFACE_H */
