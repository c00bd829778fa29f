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
 * inside the generated kernels and in the state init keeps (tr_controller.par).
 */
#ifndef TR_CONTROLLER_H
#define TR_CONTROLLER_H

#include <stdint.h>

#include "tr_interface.h"
#include "tr_mrac_step.h"
#include "tr_real.h"

#ifdef __cplusplus
extern "C" {
#endif

/* tr_params, tr_meas, tr_ref, tr_cmd, the enums tr_law, tr_alloc, tr_adapt, the status bits
 * (TR_WARN_*, TR_ERR_*, TR_ERR_MASK) and the parameter codes TR_FIELD_<name>: generated from
 * derive/interface.py into tr_interface.h. */

/* Entries of the kernels' work space: the largest tr_<name>_SZ_W (generated/tr_dims.h) of the kernels
 * the controller calls (TR_RUN refuses at compile time a call to a kernel that needs more). */
#define TR_MAX_(a, b) ((a) > (b) ? (a) : (b))
#define TR_WORK                                                                                      \
  TR_MAX_(TR_MAX_(TR_MAX_(TR_PHI_REF_SZ_W, TR_REGRESSOR_SZ_W), TR_MAX_(TR_BETA_GIVEN_SZ_W, TR_CONTROL_INPUT_SZ_W)),  \
          TR_MAX_(TR_MAX_(TR_ALLOCATE_INDEPENDENT_SZ_W, TR_ALLOCATE_EQUAL_SZ_W),                     \
                  TR_MAX_(TR_ALLOCATION_MATRIX_SZ_W, TR_LYAPUNOV_P_SZ_W)))

/* Caller-owned controller state.
 *
 * par holds the parameters init accepted (P as computed where it was given all zero), each matrix
 * once, in the order the kernels read it: theta_bar column-major (39 x 6, theta_bar[i + TR_NPHI j]);
 * I, KP, KD, P, M transposed in place as well, which leaves them as given when they are exactly
 * symmetric (init requires them symmetric to a relative 1e3 eps, and the kernels see exactly the
 * column-major copies they used to get). theta0 and Q1 are read by init only.
 *
 * scratch: what the step needs for the length of one call only, the parts that are never live at once
 * in one union: the kernels' work (a kernel call), the general path's RK4 stages and end state
 * (tr_advance_mrac / tr_advance_emod), init's validation (a Cholesky factor, A_ref of (40); theta_bar's
 * transpose goes through rk4.next). */
typedef struct {
  tr_params par;                      /* matrices column-major, see above */
  casadi_real theta_hat[TR_NTHETA];   /* TR_NPHI x TR_NTHETA_COLS, COLUMN-major (as the kernels) */
  casadi_real inv_gamma[TR_NPHI];     /* 1 / gamma */
  casadi_real s_theta;                /* tr(dTheta^T Gamma^-1 dTheta) at theta_hat, kept with it */
  int32_t mrac_axis;                  /* 1: P and M couple each axis only with itself (tr_mrac_axis_coupled) */
  casadi_real theta_bar_max;          /* max |Theta_bar_ij|, for the span path's overflow bound */
  int32_t mrac_span;                  /* 1: Gamma = gamma 1, (46)/(47) stepped in their span (D-35; set by init,
                                         0 keeps the loops of every stage, as for a general diagonal Gamma) */
  casadi_real Q[TR_ALLOCATION_MATRIX_OUT_Q_NUMEL]; /* allocation matrix (29), column-major 5 x 8 */
  casadi_real locked_lu[16];          /* alloc LOCKED: LU factors of rows 1-4 of Q A(0) (tr_locked_factor) */
  int locked_perm[4];                 /* ... and their row permutation */
  casadi_real v_tran_prev[3];         /* v_tran of the previous step (decision D-9) */
  casadi_real phi_f[2];               /* phi_ref filter state: value, rate */
  casadi_real phi_f_next[2];          /* the filter state of the step in progress (kept if it succeeds) */
  casadi_real alpha_dot_prev[4], Omega_dot_prev[4]; /* for the first differences giving accelerations */
  casadi_real t_prev;
  tr_cmd last_good;
  int32_t steps;
  union {
    casadi_real work[TR_WORK];        /* the generated kernels' (TR_RUN) */
    struct {
      tr_mrac_work stages;            /* dTheta at the (sub)step's start and the stage state */
      casadi_real next[TR_NTHETA];    /* the end state, advanced in place over the substeps */
    } rk4;
    struct {
      casadi_real L[TR_NE * TR_NE];   /* Cholesky factor (tr_spd) */
      casadi_real A[TR_NE * TR_NE];   /* A_ref of (40) */
    } init;
  } scratch;
} tr_controller;

/* Init return codes: 0 ok, else the 1-based code TR_FIELD_<name> of an invalid field
 * (tr_controller_field_name(code) names it): the first out of its range (tr_controller_check_ranges), else the first breaking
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
