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
/* c = sigma |a|^p and c_emod = sigma |a| from out->a (both invariants functions end with it). */
static void tr_mrac_leakage(casadi_real sigma, casadi_real p, tr_mrac_invariants* out) {
  casadi_real n2 = TR_C(0.0);
  int j;
  for (j = 0; j < NC; ++j) n2 += out->a[j] * out->a[j];
  out->c = sigma * TR_POW(TR_SQRT(n2), p);
  out->c_emod = sigma * TR_SQRT(n2);
}

void tr_mrac_step_invariants(const casadi_real* e, const casadi_real* P, const casadi_real* M, casadi_real sigma,
                             casadi_real p, tr_mrac_invariants* out) {
  out->ePe = tr_mrac_quadratic(P, e, out->a);
  out->eMe = tr_mrac_quadratic(M, e, out->b);
  tr_mrac_leakage(sigma, p, out);
}

int tr_mrac_axis_coupled(const casadi_real* X) {
  int i, j;
  for (j = 0; j < NE; ++j)
    for (i = 0; i < NE; ++i)
      if (i % NC != j % NC && X[i + NE * j] != TR_C(0.0)) return 0;
  return 1;
}

/* tr_mrac_quadratic for an axis-coupled X: row i of X e has its two nonzero terms only, in the
 * dense loop's order, so the sums are those of tr_mrac_quadratic (the zero terms added exactly). */
static casadi_real tr_mrac_quadratic_axis(const casadi_real* X, const casadi_real* e, casadi_real* tail) {
  casadi_real xe[NE], q = TR_C(0.0);
  int i, k;
  for (k = 0; k < NC; ++k) { /* axis k: rows k and k + 6 of X e, columns k and k + 6 */
    xe[k] = X[k + NE * k] * e[k] + X[k + NE * (k + NC)] * e[k + NC];
    xe[k + NC] = X[k + NC + NE * k] * e[k] + X[k + NC + NE * (k + NC)] * e[k + NC];
  }
  for (i = 0; i < NE; ++i) q += e[i] * xe[i];
  for (i = 0; i < NC; ++i) tail[i] = xe[NE - NC + i];
  return q;
}

void tr_mrac_step_invariants_axis(const casadi_real* e, const casadi_real* P, const casadi_real* M, casadi_real sigma,
                                  casadi_real p, tr_mrac_invariants* out) {
  out->ePe = tr_mrac_quadratic_axis(P, e, out->a);
  out->eMe = tr_mrac_quadratic_axis(M, e, out->b);
  tr_mrac_leakage(sigma, p, out);
}

/* One RK4 stage of (46) in one pass over the adapted entries, in dTheta = Theta - Theta_bar:
 * k = gamma_i (Phi_i eta_j - c d_ij) / (1 + V) at the stage's d, accumulated into x_next with
 * weight wdt; then the next stage's d = d0 + cdt k (or, at the last stage, d = x_next - Theta_bar)
 * and its gain weight s, which the function returns. Three specialized passes (the first forms
 * d0 from x0, the last finishes x_next) keep branches out of the inner loop. Entry (i, j) of x0 and
 * d_in is read before that of x_next and d_out is written, and no other entry is touched: x0 may be
 * x_next and d_in may be d_out (hence no restrict on them), with the same operations in the same order. */
#define TR_STAGE46_PASS(name, LOAD_D, NEXT_D)                                                                \
  static casadi_real name(int block, const casadi_real* x0, const casadi_real* TR_RESTRICT tb,                 \
                          casadi_real* TR_RESTRICT d0, const casadi_real* d_in,                                \
                          const casadi_real* TR_RESTRICT gphi, const casadi_real* TR_RESTRICT gc,              \
                          const casadi_real* TR_RESTRICT inv_gamma, const casadi_real* TR_RESTRICT eta,        \
                          casadi_real wdt, casadi_real cdt, casadi_real* x_next, casadi_real* d_out) {         \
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

/* One RK4 stage of (47) at the stage state x; the next stage's state goes to stage, which may be x
 * (entry (i, j) of x is read before that of stage is written; no restrict on either). */
static void tr_mrac_stage47(int block, int last, const casadi_real* x0, const casadi_real* x, const casadi_real* phi,
                            const casadi_real* gamma, const tr_mrac_invariants* iv, casadi_real wdt, casadi_real cdt,
                            casadi_real* TR_RESTRICT x_next, casadi_real* stage) {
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
  /* theta_hat is read only by the first pass, entry by entry before theta_next's is written */
  if (theta_next != theta_hat) memcpy(theta_next, theta_hat, NT * sizeof(casadi_real));
#define TR_FACTORS()                                   \
  h = h_max - iv->eMe - s;                             \
  h_min = TR_FMIN(h_min, h);                           \
  tr_mrac_stage_factors(phi, gamma, iv, (iv->ePe + s) / h, gphi, gc, eta)
  TR_FACTORS();
  s = tr_mrac_pass_first(block, theta_hat, theta_bar, wk->d0, wk->d, gphi, gc, inv_gamma, eta,
                         dt / TR_C(6.0), dt * TR_C(0.5), theta_next, wk->d);
  TR_FACTORS();
  s = tr_mrac_pass_mid(block, theta_hat, theta_bar, wk->d0, wk->d, gphi, gc, inv_gamma, eta,
                       dt / TR_C(3.0), dt * TR_C(0.5), theta_next, wk->d);
  TR_FACTORS();
  s = tr_mrac_pass_mid(block, theta_hat, theta_bar, wk->d0, wk->d, gphi, gc, inv_gamma, eta,
                       dt / TR_C(3.0), dt, theta_next, wk->d);
  TR_FACTORS();
  s = tr_mrac_pass_last(block, theta_hat, theta_bar, wk->d0, wk->d, gphi, gc, inv_gamma, eta,
                        dt / TR_C(6.0), TR_C(0.0), theta_next, wk->d);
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

void tr_mrac_adaptive_w_rows(int block, const casadi_real* theta_hat, const casadi_real* theta_bar,
                             const casadi_real* phi, casadi_real* w, casadi_real* a_hat) {
  int i, j, lo, hi;
  for (j = 0; j < NC; ++j) {
    casadi_real s = TR_C(0.0), a = TR_C(0.0);
    tr_mrac_rows(block, j, &lo, &hi);
    for (i = lo; i < hi; ++i) {
      const casadi_real th = theta_hat[i + NR * j];
      s += (th - theta_bar[i + NR * j]) * phi[i];
      a += th * phi[i];
    }
    w[j] = -s;
    a_hat[j] = a;
  }
}

casadi_real tr_mrac_adaptive_w_weight(int block, const casadi_real* theta_hat, const casadi_real* theta_bar,
                                      const casadi_real* phi, casadi_real inv_gamma, casadi_real* w,
                                      casadi_real* a_hat) {
  casadi_real s2 = TR_C(0.0);
  int i, j, lo, hi;
  for (j = 0; j < NC; ++j) {
    casadi_real s = TR_C(0.0), acc = TR_C(0.0), a = TR_C(0.0);
    tr_mrac_rows(block, j, &lo, &hi);
    for (i = lo; i < hi; ++i) {
      const casadi_real th = theta_hat[i + NR * j], d = th - theta_bar[i + NR * j];
      s += d * phi[i];
      acc += d * d;
      a += th * phi[i];
    }
    w[j] = -s;
    a_hat[j] = a;
    s2 += acc;
  }
  return s2 * inv_gamma;
}

void tr_mrac_rk4_47(int block, const casadi_real* theta_hat, const casadi_real* phi, const casadi_real* gamma,
                    const tr_mrac_invariants* iv, casadi_real dt, casadi_real* theta_next, tr_mrac_work* wk) {
  const casadi_real* x = theta_hat;
  int st;
  memcpy(theta_next, theta_hat, NT * sizeof(casadi_real));
  for (st = 0; st < 4; ++st) {
    tr_mrac_stage47(block, st == 3, theta_hat, x, phi, gamma, iv, dt * tr_rk4_w[st] / TR_C(6.0), dt * tr_rk4_c[st],
                    theta_next, wk->d);
    x = wk->d;
  }
}

/* ---------------------------------------------------------------------------------------------
 * The span of one step under a uniform Gamma = gamma 1 (decision D-35; derive.mrac.span_*).
 * e and Phi are held over the step, so every RK4 stage of (46) is
 *   dTheta = c0 dTheta(t_k) + c1 mask o Phi a^T + c2 mask o Phi b^T,
 * and (46) is the 3-D ODE of derive.mrac.span_rates_46 in c, with s = c^T G c. The step works on
 * the increment delta = c - (1, 0, 0), so a zero increment leaves Theta_hat bit for bit.
 * ------------------------------------------------------------------------------------------- */

int tr_mrac_gamma_uniform(const casadi_real* gamma) {
  int i;
  for (i = 1; i < NR; ++i)
    if (gamma[i] != gamma[0]) return 0;
  return 1;
}

void tr_mrac_span_gram(int block, casadi_real s0, const casadi_real* u, const casadi_real* phi, casadi_real gamma,
                       const casadi_real* a, const casadi_real* b, tr_mrac_span* sp) {
  casadi_real n_tran = TR_C(0.0), n_rot = TR_C(0.0), g01 = TR_C(0.0), g02 = TR_C(0.0),
              g11 = TR_C(0.0), g12 = TR_C(0.0), g22 = TR_C(0.0);
  const casadi_real inv = TR_C(1.0) / gamma;
  int i, j;
  for (i = 0; i < NR_TRAN; ++i) n_tran += phi[i] * phi[i];
  for (i = NR_TRAN; i + 1 < NR; i += 2) n_rot += phi[i] * phi[i] + phi[i + 1] * phi[i + 1];
  if (i < NR) n_rot += phi[i] * phi[i];
  for (j = 0; j < NC; ++j) {
    /* |Phi|^2 over the rows column j adapts: all, or its block's */
    const casadi_real nj = block ? (j < 3 ? n_tran : n_rot) : n_tran + n_rot;
    g01 += a[j] * u[j], g02 += b[j] * u[j];
    g11 += nj * a[j] * a[j], g12 += nj * a[j] * b[j], g22 += nj * b[j] * b[j];
  }
  sp->G[0] = s0, sp->G[1] = g01 * inv, sp->G[2] = g02 * inv;
  sp->G[3] = g11 * inv, sp->G[4] = g12 * inv, sp->G[5] = g22 * inv;
  sp->gamma = gamma;
  sp->phi_norm = TR_SQRT(n_tran + n_rot);
}

casadi_real tr_mrac_span_weight(const tr_mrac_span* sp, const casadi_real* c) {
  const casadi_real* G = sp->G;
  return c[0] * (G[0] * c[0] + TR_C(2.0) * (G[1] * c[1] + G[2] * c[2])) +
         c[1] * (G[3] * c[1] + TR_C(2.0) * G[4] * c[2]) + c[2] * G[5] * c[2];
}

/* derive.mrac.span_rates_46 at c (3,) whose gain weight is s; sets *h = h_max - eMe - s. */
static void tr_mrac_span_rates_46(const tr_mrac_span* sp, casadi_real h_max, const tr_mrac_invariants* iv,
                                  const casadi_real* c, casadi_real* h, casadi_real* rate) {
  const casadi_real s = tr_mrac_span_weight(sp, c);
  casadi_real V, g;
  *h = h_max - iv->eMe - s;
  V = (iv->ePe + s) / *h;
  g = sp->gamma / (TR_C(1.0) + V);
  rate[0] = -g * iv->c * c[0];
  rate[1] = g * (TR_C(1.0) - iv->c * c[1]);
  rate[2] = g * (V - iv->c * c[2]);
}

casadi_real tr_mrac_span_rk4_46(const tr_mrac_span* sp, casadi_real h_max, const tr_mrac_invariants* iv,
                                casadi_real dt, casadi_real* delta) {
  casadi_real c[3], k[3], acc[3] = {TR_C(0.0), TR_C(0.0), TR_C(0.0)}, h, h_min;
  int st, i;
  for (i = 0; i < 3; ++i) c[i] = delta[i];
  c[0] += TR_C(1.0);
  h_min = h_max; /* lowered by every stage's h below */
  for (st = 0; st < 4; ++st) {
    tr_mrac_span_rates_46(sp, h_max, iv, c, &h, k);
    h_min = TR_FMIN(h_min, h);
    for (i = 0; i < 3; ++i) {
      acc[i] += tr_rk4_w[st] * k[i];
      c[i] = delta[i] + dt * tr_rk4_c[st] * k[i];
    }
    c[0] += TR_C(1.0);
  }
  for (i = 0; i < 3; ++i) delta[i] += dt / TR_C(6.0) * acc[i];
  return h_min;
}

void tr_mrac_span_rk4_47(casadi_real gamma, casadi_real c_emod, casadi_real dt, casadi_real* delta) {
  casadi_real c[2], acc[2] = {TR_C(0.0), TR_C(0.0)};
  int st, i;
  c[0] = TR_C(1.0) + delta[0], c[1] = delta[1];
  for (st = 0; st < 4; ++st) {
    /* derive.mrac.span_rates_47 */
    const casadi_real k[2] = {-gamma * c_emod * c[0], gamma * (TR_C(1.0) - c_emod * c[1])};
    for (i = 0; i < 2; ++i) {
      acc[i] += tr_rk4_w[st] * k[i];
      c[i] = delta[i] + dt * tr_rk4_c[st] * k[i];
    }
    c[0] += TR_C(1.0);
  }
  for (i = 0; i < 2; ++i) delta[i] += dt / TR_C(6.0) * acc[i];
}

casadi_real tr_mrac_span_bound_46(const tr_mrac_span* sp, casadi_real theta_bar_max, const casadi_real* a,
                                  const casadi_real* b, const casadi_real* delta) {
  /* |dTheta_ij| <= sqrt(gamma s0) (s0 = G00 sums dTheta_ij^2 / gamma) */
  const casadi_real d_max = TR_SQRT(sp->gamma * sp->G[0]);
  casadi_real c_max = TR_C(0.0);
  int j;
  for (j = 0; j < NC; ++j) {
    const casadi_real x = TR_FABS(delta[1] * a[j] + delta[2] * b[j]);
    c_max = x > c_max ? x : c_max;
  }
  return theta_bar_max + d_max + TR_FABS(delta[0]) * d_max + c_max * sp->phi_norm; /* |Phi_i| <= |Phi| */
}

/* theta_hat += delta0 (theta_hat - theta_bar) + Phi (delta1 a + delta2 b)^T on the adapted entries, in
 * place: the end state of (46)'s step rebuilt from its span in one pass without a reduction (its gain
 * weight is tr_mrac_span_weight of the end coordinates). Two entries per iteration: the pass is the
 * step's largest loop. */
void tr_mrac_span_rebuild_46(int block, casadi_real* theta_hat, const casadi_real* TR_RESTRICT theta_bar,
                             const casadi_real* TR_RESTRICT phi, const casadi_real* TR_RESTRICT a,
                             const casadi_real* TR_RESTRICT b, const casadi_real* TR_RESTRICT delta) {
  const casadi_real d0 = delta[0];
  int i, j, lo, hi;
  for (j = 0; j < NC; ++j) {
    casadi_real* TR_RESTRICT x = theta_hat + NR * j;
    const casadi_real* TR_RESTRICT tb = theta_bar + NR * j;
    const casadi_real cj = delta[1] * a[j] + delta[2] * b[j];
    tr_mrac_rows(block, j, &lo, &hi);
    for (i = lo; i + 1 < hi; i += 2) {
      x[i] += d0 * (x[i] - tb[i]) + cj * phi[i];
      x[i + 1] += d0 * (x[i + 1] - tb[i + 1]) + cj * phi[i + 1];
    }
    if (i < hi) x[i] += d0 * (x[i] - tb[i]) + cj * phi[i];
  }
}

/* The same for (47): theta_next = theta_hat + delta0 theta_hat + Phi delta1 a^T; also sets *w to the
 * step's weight sum (theta_next - theta_hat)^2 / gamma, which (47) has no Gram matrix for. */
casadi_real tr_mrac_span_rebuild_47(int block, const casadi_real* TR_RESTRICT theta_hat,
                                    const casadi_real* TR_RESTRICT theta_bar, const casadi_real* TR_RESTRICT phi,
                                    const casadi_real* TR_RESTRICT a, const casadi_real* TR_RESTRICT delta,
                                    casadi_real inv_gamma, casadi_real* TR_RESTRICT theta_next,
                                    casadi_real* TR_RESTRICT w) {
  casadi_real s = TR_C(0.0), sw = TR_C(0.0);
  int i, j, lo, hi;
  if (block) memcpy(theta_next, theta_hat, NT * sizeof(casadi_real));
  for (j = 0; j < NC; ++j) {
    const int o = NR * j;
    const casadi_real cj = delta[1] * a[j], d0 = delta[0];
    casadi_real acc = TR_C(0.0), accw = TR_C(0.0);
    tr_mrac_rows(block, j, &lo, &hi);
    for (i = lo; i < hi; ++i) {
      const casadi_real x = theta_hat[o + i], step = d0 * x + cj * phi[i];
      const casadi_real xn = x + step, d = xn - theta_bar[o + i];
      theta_next[o + i] = xn;
      acc += d * d;
      accw += step * step;
    }
    s += acc, sw += accw;
  }
  *w = sw * inv_gamma;
  return s * inv_gamma;
}
