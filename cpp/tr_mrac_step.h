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

/* Caller-owned scratch of one step: dTheta at t0 and the stage state (2 x 234 reals). Each pass of a
 * stage reads an entry of the stage state before it writes that entry's next value, and touches no
 * other entry, so one array holds both (the same operations in the same order as with two). */
typedef struct {
  casadi_real d0[TR_NTHETA];
  casadi_real d[TR_NTHETA];
} tr_mrac_work;

/* e (12,), P, M (12 x 12, column-major): the invariants of the step. */
void tr_mrac_step_invariants(const casadi_real* e, const casadi_real* P, const casadi_real* M, casadi_real sigma,
                             casadi_real p, tr_mrac_invariants* out);

/* 1 when X (12 x 12) couples each axis only with itself: X_ij = 0 unless i = j mod 6 (P of (40) for
 * diagonal gains, M = 1 or M = P). */
int tr_mrac_axis_coupled(const casadi_real* X);

/* tr_mrac_step_invariants for axis-coupled P and M: the same numbers from their 48 nonzero entries. */
void tr_mrac_step_invariants_axis(const casadi_real* e, const casadi_real* P, const casadi_real* M, casadi_real sigma,
                                  casadi_real p, tr_mrac_invariants* out);

/* s = tr(dTheta^T Gamma^-1 dTheta) over the adapted entries (all, or the blocks), dTheta = x - Theta_bar. */
casadi_real tr_mrac_gain_weight(int block, const casadi_real* x, const casadi_real* theta_bar,
                                const casadi_real* inv_gamma);

/* One RK4 step of (46) over dt; Theta column-major 39 x 6; s0 = tr_mrac_gain_weight at theta_hat,
 * inv_gamma = 1 / gamma; theta_next may be theta_hat (the step then advances it in place). One pass
 * over the adapted entries per stage. Returns the smallest h of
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

/* w of (36) over the adapted rows only (block as for (46)): equal to tr_mrac_adaptive_w when dTheta is
 * zero off the blocks, as D-19 keeps it; and from the same pass beta's estimated term of (18),
 * a_hat = Theta_bar^T Phi - w = Theta_hat^T Phi (6,), m/s², rad/s², summed over the adapted rows
 * (off them Theta_hat = Theta_bar = 0 under block = 1: tr_controller_init refuses anything else). */
void tr_mrac_adaptive_w_rows(int block, const casadi_real* theta_hat, const casadi_real* theta_bar,
                             const casadi_real* phi, casadi_real* w, casadi_real* a_hat);

/* tr_mrac_adaptive_w_rows (w and a_hat) and, from the same pass, the gain weight sum dTheta_ij^2 * inv_gamma
 * of a uniform Gamma (the span path's s at the sample, summed afresh from the entries every step). */
casadi_real tr_mrac_adaptive_w_weight(int block, const casadi_real* theta_hat, const casadi_real* theta_bar,
                                      const casadi_real* phi, casadi_real inv_gamma, casadi_real* w,
                                      casadi_real* a_hat);

/* One RK4 step of (47) over dt (block as for (46)); theta_next must not be theta_hat. */
void tr_mrac_rk4_47(int block, const casadi_real* theta_hat, const casadi_real* phi, const casadi_real* gamma,
                    const tr_mrac_invariants* iv, casadi_real dt, casadi_real* theta_next, tr_mrac_work* wk);

/* ---- The span path: Gamma = gamma 1 (decision D-35, derive.mrac.span_*) ----------------------------
 * With e, Phi held over the step, every RK4 stage of (46) is dTheta = c0 E0 + c1 E1 + c2 E2 with
 * E0 = dTheta(t_k), E1 = mask o Phi a^T, E2 = mask o Phi b^T (the D-19 mask with block = 1), and (47)'s
 * Theta_hat = c0 Theta_hat(t_k) + c1 E1. The step is then an ODE in c, the gain weight s = c^T G c,
 * and one pass rebuilds Theta_hat(t_{k+1}). The coordinates are kept as the increment
 * delta = c - (1, 0, 0) (a zero increment leaves Theta_hat bit for bit). */

/* 1 when every gamma_i equals gamma_0: the span path applies. */
int tr_mrac_gamma_uniform(const casadi_real* gamma);

/* The Gram matrix of E0, E1, E2 divided by gamma (symmetric; G00, G01, G02, G11, G12, G22). */
typedef struct {
  casadi_real G[6];
  casadi_real gamma;
  casadi_real phi_norm; /* |Phi|, for tr_mrac_span_bound_46 */
} tr_mrac_span;

/* s0 = the gain weight at Theta_hat(t_k) (G00); u (6,) = Phi^T dTheta(t_k) column by column over the
 * adapted rows (= -w of (36), since dTheta is zero off the blocks, D-19); a, b = e^T P B, e^T M B. */
void tr_mrac_span_gram(int block, casadi_real s0, const casadi_real* u, const casadi_real* phi, casadi_real gamma,
                       const casadi_real* a, const casadi_real* b, tr_mrac_span* sp);

/* c^T G c: the gain weight of c0 E0 + c1 E1 + c2 E2 (c (3,)). */
casadi_real tr_mrac_span_weight(const tr_mrac_span* sp, const casadi_real* c);

/* One RK4 step of (46) over dt in the coordinates: delta (3,) advanced in place; returns the smallest
 * h of the four stages (derive.mrac.span_rates_46). */
casadi_real tr_mrac_span_rk4_46(const tr_mrac_span* sp, casadi_real h_max, const tr_mrac_invariants* iv,
                                casadi_real dt, casadi_real* delta);

/* One RK4 step of (47) over dt in the coordinates: delta (2,) advanced in place (derive.mrac.span_rates_47). */
void tr_mrac_span_rk4_47(casadi_real gamma, casadi_real c_emod, casadi_real dt, casadi_real* delta);

/* A bound on |Theta_hat_ij| after tr_mrac_span_rebuild_46 with delta: 4 times it finite means no
 * entry can overflow (theta_bar_max = max |Theta_bar|). */
casadi_real tr_mrac_span_bound_46(const tr_mrac_span* sp, casadi_real theta_bar_max, const casadi_real* a,
                                  const casadi_real* b, const casadi_real* delta);

/* theta_hat += delta0 (theta_hat - theta_bar) + Phi (delta1 a + delta2 b)^T on the adapted entries, in
 * place; its gain weight is then tr_mrac_span_weight at (1 + delta0, delta1, delta2). */
void tr_mrac_span_rebuild_46(int block, casadi_real* theta_hat, const casadi_real* theta_bar, const casadi_real* phi,
                             const casadi_real* a, const casadi_real* b, const casadi_real* delta);

/* theta_next = theta_hat + delta0 theta_hat + Phi delta1 a^T; returns its gain weight and sets *w to
 * tr((theta_next - theta_hat)^T Gamma^-1 (theta_next - theta_hat)). */
casadi_real tr_mrac_span_rebuild_47(int block, const casadi_real* theta_hat, const casadi_real* theta_bar,
                                    const casadi_real* phi, const casadi_real* a, const casadi_real* delta,
                                    casadi_real inv_gamma, casadi_real* theta_next, casadi_real* w);

#ifdef __cplusplus
}
#endif
#endif /* TR_MRAC_STEP_H */
