/*
 * tr_mrac_step.c - one RK4 step of (46) and of (47) as structured loops (the controller's).
 *
 * Written by hand from derive/mrac.py (step_invariants, constrained_rhs_structured, rk4_step,
 * adaptive_w); tests/test_mrac_invariants.py and tests/test_mrac_structured.py check it against
 * the derivation evaluated numerically and against the flat generated kernels.
 *
 * One RK4 step of (46) and of (47) that keeps the structure of the laws instead of
 * one flat expansion: e and Phi are fixed over the step, so only the scalar
 * s = tr(dTheta^T Gamma^-1 dTheta) changes between stages (derive.mrac.step_invariants);
 * every stage is one reduction and one pass of 39 x 6 element updates.
 * Theta is column-major (theta[i + 39 j]), as in the CasADi kernels. */
#include "tr_mrac_step.h"

#include <string.h>

#define NR TR_NPHI
#define NC TR_NTHETA_COLS
#define NT TR_NTHETA
#define NR_TRAN TR_NPHI_TRAN
#define NE TR_NE

/* Row range [lo, hi) of column j that may adapt: all rows, or with block = 1 only the
 * entries the structure of Theta in (18) admits (Theta^T = blockdiag(Theta_tran, Theta_rot)). */
static void tr_mrac_rows(int block, int j, int* lo, int* hi) {
  *lo = (block && j >= 3) ? NR_TRAN : 0;
  *hi = (block && j < 3) ? NR_TRAN : NR;
}

/* e^T X e and (X e)[6:12] for a 12 x 12 column-major X. */
static casadi_real tr_mrac_quadratic(const casadi_real* X, const casadi_real* e, casadi_real* tail) {
  casadi_real xe[NE], q = TR_C(0.0);
  int i, j;
  for (i = 0; i < NE; ++i) xe[i] = TR_C(0.0);
  for (j = 0; j < NE; ++j)
    for (i = 0; i < NE; ++i) xe[i] += X[i + NE * j] * e[j];
  for (i = 0; i < NE; ++i) q += e[i] * xe[i];
  for (i = 0; i < NC; ++i) tail[i] = xe[NE - NC + i];
  return q;
}

casadi_real tr_mrac_gain_weight(int block, const casadi_real* x, const casadi_real* theta_bar,
                                const casadi_real* inv_gamma) {
  casadi_real s = TR_C(0.0);
  int i, j, lo, hi;
  for (j = 0; j < NC; ++j) {
    casadi_real acc = TR_C(0.0);
    tr_mrac_rows(block, j, &lo, &hi);
    for (i = lo; i < hi; ++i) {
      const casadi_real d = x[i + NR * j] - theta_bar[i + NR * j];
      acc += d * d * inv_gamma[i];
    }
    s += acc;
  }
  return s;
}

/* derive.mrac.step_invariants (46) and emod_invariants (47) as loops: ePe, eMe, a = (P e)[6:12],
 * b = (M e)[6:12], c = sigma |a|^p, c_emod = sigma |a|; tests/test_mrac_invariants.py checks
 * the steps built on them against the derivation evaluated numerically. */
void tr_mrac_step_invariants(const casadi_real* e, const casadi_real* P, const casadi_real* M, casadi_real sigma,
                             casadi_real p, tr_mrac_invariants* out) {
  casadi_real n2 = TR_C(0.0);
  int j;
  out->ePe = tr_mrac_quadratic(P, e, out->a);
  out->eMe = tr_mrac_quadratic(M, e, out->b);
  for (j = 0; j < NC; ++j) n2 += out->a[j] * out->a[j];
  out->c = sigma * TR_POW(TR_SQRT(n2), p);
  out->c_emod = sigma * TR_SQRT(n2);
}

/* One RK4 stage of (46) in one pass over the adapted entries, in dTheta = Theta - Theta_bar:
 * k = gamma_i (Phi_i eta_j - c d_ij) / (1 + V) at the stage's d, accumulated into x_next with
 * weight wdt; then the next stage's d = d0 + cdt k (or, at the last stage, d = x_next - Theta_bar)
 * and its gain weight s, which the function returns. Three specialized passes (the first forms
 * d0 from x0, the last finishes x_next) keep branches out of the inner loop. */
#define TR_STAGE46_PASS(name, LOAD_D, NEXT_D)                                                                \
  static casadi_real name(int block, const casadi_real* TR_RESTRICT x0, const casadi_real* TR_RESTRICT tb,     \
                          casadi_real* TR_RESTRICT d0, const casadi_real* TR_RESTRICT d_in,                    \
                          const casadi_real* TR_RESTRICT gphi, const casadi_real* TR_RESTRICT gc,              \
                          const casadi_real* TR_RESTRICT inv_gamma, const casadi_real* TR_RESTRICT eta,        \
                          casadi_real wdt, casadi_real cdt, casadi_real* TR_RESTRICT x_next,                   \
                          casadi_real* TR_RESTRICT d_out) {                                                    \
    casadi_real s = TR_C(0.0);                                                                                 \
    int i, j, lo, hi;                                                                                          \
    (void)x0, (void)tb, (void)d0, (void)d_in, (void)cdt, (void)d_out;                                          \
    for (j = 0; j < NC; ++j) {                                                                                 \
      const int o = NR * j;                                                                                    \
      const casadi_real e_j = eta[j];                                                                          \
      casadi_real acc = TR_C(0.0);                                                                             \
      tr_mrac_rows(block, j, &lo, &hi);                                                                        \
      for (i = lo; i < hi; ++i) {                                                                              \
        casadi_real d = LOAD_D;                                                                                \
        const casadi_real k = e_j * gphi[i] - gc[i] * d;                                                       \
        x_next[o + i] += wdt * k;                                                                              \
        d = NEXT_D;                                                                                            \
        acc += d * d * inv_gamma[i];                                                                           \
      }                                                                                                        \
      s += acc;                                                                                                \
    }                                                                                                          \
    return s;                                                                                                  \
  }
TR_STAGE46_PASS(tr_mrac_pass_first, (d0[o + i] = x0[o + i] - tb[o + i]), (d_out[o + i] = d0[o + i] + cdt * k))
TR_STAGE46_PASS(tr_mrac_pass_mid, d_in[o + i], (d_out[o + i] = d0[o + i] + cdt * k))
TR_STAGE46_PASS(tr_mrac_pass_last, d_in[o + i], (x_next[o + i] - tb[o + i]))
#undef TR_STAGE46_PASS

/* The row and column factors of one stage: gamma_i Phi_i / (1 + V), gamma_i c / (1 + V), eta_j. */
static void tr_mrac_stage_factors(const casadi_real* phi, const casadi_real* gamma, const tr_mrac_invariants* iv,
                                  casadi_real V, casadi_real* gphi, casadi_real* gc, casadi_real* eta) {
  const casadi_real scale = TR_C(1.0) / (TR_C(1.0) + V);
  int i;
  for (i = 0; i < NR; ++i) {
    gphi[i] = gamma[i] * scale * phi[i];
    gc[i] = gamma[i] * scale * iv->c;
  }
  for (i = 0; i < NC; ++i) eta[i] = iv->a[i] + V * iv->b[i];
}

static void tr_mrac_stage47(int block, int last, const casadi_real* x0, const casadi_real* x, const casadi_real* phi,
                            const casadi_real* gamma, const tr_mrac_invariants* iv, casadi_real wdt, casadi_real cdt,
                            casadi_real* TR_RESTRICT x_next, casadi_real* TR_RESTRICT stage) {
  int i, j, lo, hi;
  for (j = 0; j < NC; ++j) {
    const casadi_real aj = iv->a[j];
    tr_mrac_rows(block, j, &lo, &hi);
    for (i = lo; i < hi; ++i) {
      const casadi_real k = gamma[i] * (phi[i] * aj - iv->c_emod * x[i + NR * j]);
      x_next[i + NR * j] += wdt * k;
      if (!last) stage[i + NR * j] = x0[i + NR * j] + cdt * k;
    }
  }
}

static const casadi_real tr_rk4_c[4] = {TR_C(0.5), TR_C(0.5), TR_C(1.0), TR_C(0.0)};
static const casadi_real tr_rk4_w[4] = {TR_C(1.0), TR_C(2.0), TR_C(2.0), TR_C(1.0)};

casadi_real tr_mrac_rk4_46(int block, const casadi_real* theta_hat, casadi_real s0, const casadi_real* phi,
                           const casadi_real* theta_bar, const casadi_real* gamma, const casadi_real* inv_gamma,
                           casadi_real h_max, const tr_mrac_invariants* iv, casadi_real dt, casadi_real* theta_next,
                           casadi_real* s_end, tr_mrac_work* wk) {
  casadi_real gphi[NR], gc[NR], eta[NC], s = s0, h, h_min = h_max - iv->eMe - s0;
  memcpy(theta_next, theta_hat, NT * sizeof(casadi_real));
#define TR_FACTORS()                                   \
  h = h_max - iv->eMe - s;                             \
  h_min = TR_FMIN(h_min, h);                           \
  tr_mrac_stage_factors(phi, gamma, iv, (iv->ePe + s) / h, gphi, gc, eta)
  TR_FACTORS();
  s = tr_mrac_pass_first(block, theta_hat, theta_bar, wk->d0, wk->d[1], gphi, gc, inv_gamma, eta,
                         dt / TR_C(6.0), dt * TR_C(0.5), theta_next, wk->d[0]);
  TR_FACTORS();
  s = tr_mrac_pass_mid(block, theta_hat, theta_bar, wk->d0, wk->d[0], gphi, gc, inv_gamma, eta,
                       dt / TR_C(3.0), dt * TR_C(0.5), theta_next, wk->d[1]);
  TR_FACTORS();
  s = tr_mrac_pass_mid(block, theta_hat, theta_bar, wk->d0, wk->d[1], gphi, gc, inv_gamma, eta,
                       dt / TR_C(3.0), dt, theta_next, wk->d[0]);
  TR_FACTORS();
  s = tr_mrac_pass_last(block, theta_hat, theta_bar, wk->d0, wk->d[0], gphi, gc, inv_gamma, eta,
                        dt / TR_C(6.0), TR_C(0.0), theta_next, wk->d[1]);
#undef TR_FACTORS
  *s_end = s;
  return h_min;
}

void tr_mrac_adaptive_w(const casadi_real* theta_hat, const casadi_real* theta_bar, const casadi_real* phi,
                        casadi_real* w) {
  int i, j;
  for (j = 0; j < NC; ++j) {
    casadi_real s = TR_C(0.0);
    for (i = 0; i < NR; ++i) s += (theta_hat[i + NR * j] - theta_bar[i + NR * j]) * phi[i];
    w[j] = -s;
  }
}

void tr_mrac_rk4_47(int block, const casadi_real* theta_hat, const casadi_real* phi, const casadi_real* gamma,
                    const tr_mrac_invariants* iv, casadi_real dt, casadi_real* theta_next, tr_mrac_work* wk) {
  const casadi_real* x = theta_hat;
  int st;
  memcpy(theta_next, theta_hat, NT * sizeof(casadi_real));
  for (st = 0; st < 4; ++st) {
    casadi_real* out = wk->d[st % 2];
    tr_mrac_stage47(block, st == 3, theta_hat, x, phi, gamma, iv, dt * tr_rk4_w[st] / TR_C(6.0), dt * tr_rk4_c[st],
                    theta_next, out);
    x = out;
  }
}
