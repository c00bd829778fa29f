/*
 * tr_controller.h - one control step of the paper's Fig. 2, for firmware and hosts.
 *
 *   measurements + reference -> phi_ref -> e -> beta (18) with w (36) -> u (14), (16)
 *   -> allocation (Theorem 4.2 / 4.3 / bounded / locked) -> thrusts T_i, tilts alpha_i,
 *   and Theta_hat advanced by one RK4 step of (46) or (47).
 *
 * C99, no heap, no statics that mutate, no threads, nothing from libc beyond
 * <math.h>, <string.h>, <stdint.h>; deterministic. The caller owns the state
 * struct. Every exported symbol starts with tr_. casadi_real is double by
 * default, float with TR_REAL_FLOAT (tr_real.h). Units SI, angles rad, frames
 * as in docs/conventions.md; matrices row-major here (the C API), column-major
 * only inside the generated kernels.
 */
#ifndef TR_CONTROLLER_H
#define TR_CONTROLLER_H

#include <stdint.h>

#include "tr_mrac_step.h"
#include "tr_real.h"

#ifdef __cplusplus
extern "C" {
#endif

#define TR_NQ_ 6
#define TR_NE_ 12
#define TR_NPHI_ 39
#define TR_NTHETA_ (39 * 6)

/* Which adaptive law drives w (36). */
typedef enum { TR_LAW_NONE = 0, TR_LAW_MRAC = 1, TR_LAW_EMOD = 2 } tr_law;

/* Which allocation realizes u. LOCKED holds every alpha_i at 0 (the conventional quadcopter, a
 * baseline): T realizes [F_z, M_x, M_y, M_z] exactly and the F_x demand u5 is left unrealized. */
typedef enum { TR_ALLOC_INDEPENDENT = 0, TR_ALLOC_EQUAL = 1, TR_ALLOC_BOUNDED = 2, TR_ALLOC_LOCKED = 3 } tr_alloc;

/* Which entries of Theta_hat adapt (decision D-19). */
typedef enum { TR_ADAPT_BLOCKS = 0, TR_ADAPT_FULL = 1 } tr_adapt;

/* Parameters; validated by tr_controller_init. Row-major matrices. */
typedef struct {
  casadi_real Lx, Ly, Lz;       /* m, propeller geometry (docs/conventions.md) */
  casadi_real k;                /* N s^2, thrust coefficient of (27): T = k Omega_dot^2 */
  casadi_real kT;               /* m, drag-to-thrust ratio of (28) */
  casadi_real m;                /* kg, the UAV's mass (decision D-12) */
  casadi_real g;                /* m/s^2 */
  casadi_real r_C[3];           /* m, estimate r_C_bar of the centre of mass from A, body frame */
  casadi_real I[9];             /* kg m^2, estimate I_bar of the inertia about A (symmetric PD) */
  casadi_real J[3];             /* kg m^2, propeller principal inertia (Jx blade axis, Jy, Jz) */
  casadi_real KP[36], KD[36];   /* PD gains of (18), symmetric PD */
  casadi_real P[144];           /* solution of (40) for KP, KD, Q1 (computed on the host, SciPy) */
  casadi_real Q1[144];          /* weight of (40); init checks the residual of (40) */
  casadi_real M[144];           /* constraint weight of (38), symmetric PD */
  casadi_real gamma[39];        /* Gamma = diag(gamma) > 0 */
  casadi_real theta_bar[TR_NTHETA_]; /* Theta_bar (39 x 6, row-major), acceleration level */
  casadi_real theta0[TR_NTHETA_];    /* Theta_hat(t0) (39 x 6, row-major) */
  casadi_real h_max;            /* > 0 */
  casadi_real sigma;            /* >= 0 */
  casadi_real p;                /* exponent of (46), a natural number */
  casadi_real kappa;            /* > 0, mu_kappa threshold of I_{3,3}, I_{3,6} */
  casadi_real dt;               /* s, control period (RK4 step of Theta_hat) */
  casadi_real T_max;            /* N, per-propeller thrust limit */
  casadi_real alpha_max;        /* rad, tilt limit |alpha_i| <= alpha_max (<= pi/2) */
  casadi_real theta_max;        /* rad, |theta| limit for a valid measurement (< pi/2) */
  casadi_real phi_filter_hz;    /* Hz, bandwidth of the filter giving phi_ref_dot, phi_ref_ddot;
                                   wn = 2 pi phi_filter_hz: wn dt <= 0.8 (the discretization is stable below
                                   0.83) and wn^2 |r_C| <= g / 2 (phi_ref_ddot feeds back into v_tran through
                                   r_C^x: loop gain ~ wn^2 |r_C| / g, decision D-9) */
  int32_t law;                  /* tr_law */
  int32_t alloc;                /* tr_alloc */
  int32_t adapt;                /* tr_adapt: BLOCKS adapts the 117 entries the structure of Theta in (18)
                                   admits (theta_bar, theta0 must be zero elsewhere); FULL all 234 */
} tr_params;

/* Measurements at one sample. */
typedef struct {
  casadi_real q[6];             /* position of A (m, inertial), roll, pitch, yaw (rad) */
  casadi_real qdot[6];          /* m/s, Euler angle rates rad/s */
  casadi_real alpha[4];         /* rad, tilt angles */
  casadi_real alpha_dot[4];     /* rad/s */
  casadi_real Omega[4];         /* rad, blade angles */
  casadi_real Omega_dot[4];     /* rad/s, signed spin rates */
} tr_meas;

/* Reference at one sample: r_ref, theta_ref, psi_ref and their derivatives. */
typedef struct {
  casadi_real r[3], r_dot[3], r_ddot[3];        /* m, m/s, m/s^2, inertial */
  casadi_real theta, theta_dot, theta_ddot;     /* rad, rad/s, rad/s^2 */
  casadi_real psi, psi_dot, psi_ddot;
} tr_ref;

/* Status bits of one step (0 = nominal). Errors (>= TR_ERR_*) mean the command is the
 * last good one (hover trim before the first good step) and nothing was advanced: Theta_hat,
 * the phi_ref filter, t_prev and the step count are as before the step. */
enum {
  TR_OK = 0,
  TR_WARN_THRUST_SATURATED = 1 << 0,   /* some T_i clipped to [0, T_max] */
  TR_WARN_TILT_SATURATED = 1 << 1,     /* some alpha_i clipped to [-alpha_max, alpha_max] */
  TR_WARN_UNREALIZED = 1 << 2,         /* the saturated command misses u by more than 1 % of |u| */
  TR_WARN_LOW_THRUST = 1 << 3,         /* vertical demand u1 or v_z at or below kappa (zero or negative
                                          thrust asked; allocation and saturation keep T_i >= 0) */
  TR_WARN_BARRIER_STEP = 1 << 4,       /* (46): RK4 crossed h <= 0 even with 16 substeps: Theta_hat frozen */
  TR_WARN_BARRIER_SUBSTEP = 1 << 5,    /* (46): step split into substeps to stay inside h > 0 */
  TR_WARN_OUTSIDE_BARRIER = 1 << 6,    /* h <= 0 at the sample: (46) undefined, Theta_hat frozen, V = 0 */
  TR_ERR_INPUT = 1 << 8,               /* non-finite measurement or reference, or t not increasing */
  TR_ERR_ATTITUDE = 1 << 9,            /* |theta| >= theta_max (Gamma singular at 90 deg) */
  TR_ERR_ADAPT_STEP = 1 << 10,         /* the adaptive law's step would move Theta_hat by more than the diameter
                                          2 sqrt(h_max) of the constraint set (37) in the Gamma^-1 norm: the
                                          sample is refused as implausible (docs/controller.md) */
  TR_ERR_NUMERIC = 1 << 11             /* a non-finite intermediate; last good command held */
};
#define TR_ERR_MASK 0xFF00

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

/* Caller-owned controller state. */
typedef struct {
  tr_params par;
  casadi_real theta_hat[TR_NTHETA_];  /* 39 x 6, COLUMN-major (as the kernels) */
  casadi_real theta_bar[TR_NTHETA_];  /* 39 x 6, column-major copy of par.theta_bar */
  casadi_real P[144], M[144], KP[36], KD[36], I[9]; /* column-major copies for the kernels */
  casadi_real inv_gamma[39];          /* 1 / gamma */
  casadi_real s_theta;                /* tr(dTheta^T Gamma^-1 dTheta) at theta_hat, kept with it */
  casadi_real Q[40];                  /* allocation matrix (29), column-major 5 x 8 */
  casadi_real locked_lu[16];          /* alloc LOCKED: LU factors of rows 1-4 of Q A(0) (tr_locked_factor) */
  int locked_perm[4];                 /* ... and their row permutation */
  casadi_real v_tran_prev[3];         /* v_tran of the previous step (decision D-9) */
  casadi_real phi_f[2];               /* phi_ref filter state: value, rate */
  casadi_real phi_f_next[2];          /* the filter state of the step in progress (kept if it succeeds) */
  casadi_real alpha_dot_prev[4], Omega_dot_prev[4]; /* for the first differences giving accelerations */
  casadi_real t_prev;
  tr_cmd last_good;
  int32_t steps;
  casadi_real work[256];              /* scratch of the generated kernels (>= every TR_*_SZ_W used) */
  tr_mrac_work mrac_work;             /* scratch of the RK4 stages */
  casadi_real theta_next[TR_NTHETA_], theta_cur[TR_NTHETA_]; /* scratch of the (sub)steps */
} tr_controller;

/* Init return codes: 0 ok, else the 1-based code of an invalid field (tr_controller_field_name(code)
 * names it): the first out of its range (tr_controller_check_ranges), else the first breaking
 * a structural rule (symmetric PD, (40), kappa < m g, the filter's bounds, D-19's blocks, (37)). */
int tr_controller_init(tr_controller* c, const tr_params* par);
const char* tr_controller_field_name(int code);

/* The physical range of a real parameter (decision D-28, docs/controller.md "Parameter ranges"):
 * lo <= x <= hi (strict where lo_open, hi_open) for every entry of a scalar or vector field (ENTRIES), or for
 * the diagonal of a matrix that must also be symmetric PD (DIAGONAL: its off-diagonal entries are
 * then bounded by |a_ij| <= sqrt(a_ii a_jj)). Fields without one (P, law, alloc, adapt) have NONE. */
enum { TR_RANGE_NONE = 0, TR_RANGE_ENTRIES = 1, TR_RANGE_DIAGONAL = 2 };
typedef struct {
  casadi_real lo, hi;           /* in the field's unit */
  int8_t lo_open, hi_open;      /* 1: that bound itself is excluded */
  int8_t scope;                 /* TR_RANGE_* */
  const char* unit;             /* SI unit of the field, "" if dimensionless */
  const char* why;              /* the physical reason for the bounds */
  const char* rule;             /* what init also requires of the field ("must ..."), "" if nothing */
} tr_param_range;

/* The range and rule of field code (1-based, as tr_controller_field_name); scope NONE, texts "" for
 * an unknown code.
 * (The texts live apart from the bounds, so a firmware that never asks links only the bounds.) */
tr_param_range tr_controller_field_range(int code);

/* The code of the first field with an entry outside its range (tr_controller_field_range), or 0;
 * then *entry (if not null) gets the row-major index of that entry (-1 for a scalar field) and
 * *value (if not null) its value. tr_controller_init checks this first. */
int tr_controller_check_ranges(const tr_params* par, int* entry, casadi_real* value);

/* One step at time t (s). Always fills cmd with finite, saturated values; returns cmd->status. */
int32_t tr_controller_step(tr_controller* c, casadi_real t, const tr_meas* meas, const tr_ref* ref, tr_cmd* cmd);

#ifdef __cplusplus
}
#endif

#endif /* TR_CONTROLLER_H */
