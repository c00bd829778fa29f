/*
 * tr_mrac_step.h - structured RK4 steps of (46) and (47), and w of (36), for the control step.
 *
 * Theta is column-major (theta[i + TR_NPHI j]), as in the generated kernels; the dimensions
 * come from generated/tr_dims.h (derive/symbols.py).
 */
#ifndef TR_MRAC_STEP_H
#define TR_MRAC_STEP_H
#include "tr_dims.h"
#include "tr_real.h"

#ifdef __cplusplus
extern "C" {
#endif

/* What one RK4 step of (46)/(47) holds fixed (derive.mrac.step_invariants). */
typedef struct {
  casadi_real ePe, eMe;   /* e^T P e, e^T M e */
  casadi_real a[TR_NTHETA_COLS]; /* e^T P B */
  casadi_real b[TR_NTHETA_COLS]; /* e^T M B */
  casadi_real c;          /* sigma |e^T P B|^p   (46) */
  casadi_real c_emod;     /* sigma |e^T P B|     (47) */
} tr_mrac_invariants;

/* Caller-owned scratch of one step: dTheta at t0 and two stage states (3 x 234 reals). */
typedef struct {
  casadi_real d0[TR_NTHETA];
  casadi_real d[2][TR_NTHETA];
} tr_mrac_work;

/* e (12,), P, M (12 x 12, column-major): the invariants of the step. */
void tr_mrac_step_invariants(const casadi_real* e, const casadi_real* P, const casadi_real* M, casadi_real sigma,
                             casadi_real p, tr_mrac_invariants* out);

/* s = tr(dTheta^T Gamma^-1 dTheta) over the adapted entries (all, or the blocks), dTheta = x - Theta_bar. */
casadi_real tr_mrac_gain_weight(int block, const casadi_real* x, const casadi_real* theta_bar,
                                const casadi_real* inv_gamma);

/* One RK4 step of (46) over dt; Theta column-major 39 x 6; s0 = tr_mrac_gain_weight at theta_hat,
 * inv_gamma = 1 / gamma. One pass over the adapted entries per stage. Returns the smallest h of
 * the four stages and sets *s_end to the gain weight at theta_next.
 * block = 0 adapts all 39 x 6 entries; block = 1 only those the structure of Theta in (18) admits
 * (rows 0..TR_NPHI_TRAN - 1 of columns 0..2, rows TR_NPHI_TRAN..TR_NPHI - 1 of columns 3..5; decision D-19). */
casadi_real tr_mrac_rk4_46(int block, const casadi_real* theta_hat, casadi_real s0, const casadi_real* phi,
                           const casadi_real* theta_bar, const casadi_real* gamma, const casadi_real* inv_gamma,
                           casadi_real h_max, const tr_mrac_invariants* iv, casadi_real dt, casadi_real* theta_next,
                           casadi_real* s_end, tr_mrac_work* wk);

/* w = -(Theta_hat - Theta_bar)^T Phi (36), (6,): the loop form of the kernel tr_adaptive_w. */
void tr_mrac_adaptive_w(const casadi_real* theta_hat, const casadi_real* theta_bar, const casadi_real* phi,
                        casadi_real* w);

/* One RK4 step of (47) over dt (block as for (46)). */
void tr_mrac_rk4_47(int block, const casadi_real* theta_hat, const casadi_real* phi, const casadi_real* gamma,
                    const tr_mrac_invariants* iv, casadi_real dt, casadi_real* theta_next, tr_mrac_work* wk);

#ifdef __cplusplus
}
#endif
#endif /* TR_MRAC_STEP_H */
