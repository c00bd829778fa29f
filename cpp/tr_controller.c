/*
 * tr_controller.c - the control step of tr_controller.h over the generated kernels.
 *
 * Data flow of one step (the paper's Fig. 2):
 *   validate -> phi_ref from the previous v_tran (D-9) -> filtered phi_ref rates
 *   -> q_ref, e -> Phi (21)-(22) -> w (36) -> beta (18) -> u (14), (16)
 *   -> allocation -> saturation -> h, V -> Theta_hat by one RK4 step of (46)/(47).
 * What each failure does is documented in docs/controller.md.
 */
#include "tr_controller.h"

#include <stddef.h>
#include <string.h>

#include "tr_allocation.h"
#include "tr_kernels.h"
#include "tr_mrac_step.h"

#define TR_PI TR_C(3.14159265358979323846)
/* Calls the generated kernel f (tr_<name>) with the state's work space, refused at compile time unless
 * f's sizes (tr_<name>_SZ_*, generated/tr_dims.h) fit the work space, the one iw entry and the arg, res
 * arrays given. A direct call, not one through a pointer, so that the firmware's static stack bound
 * (benchmarks/firmware_report.py) sees every callee. */
#define TR_RUN(c, f, arg, res)                                                                         \
  do {                                                                                                 \
    int tr_iw_[1];                                                                                     \
    (void)sizeof(char[(f##_SZ_W <= TR_WORK && f##_SZ_IW <= 1 &&                                        \
                       f##_SZ_ARG <= (int)(sizeof arg / sizeof arg[0]) &&                               \
                       f##_SZ_RES <= (int)(sizeof res / sizeof res[0]))                                 \
                          ? 1                                                                          \
                          : -1]);                                                                      \
    (void)f(arg, res, tr_iw_, (c)->scratch.work, 0);                                                   \
  } while (0)

/* The field names in code order, each ended by its NUL ("Lx\0Ly\0..."): pure read-only data, packed
 * (a table of TR_FIELD_NAME_SIZE rows would be twice the flash). */
#define TR_NAME_(name) #name "\0"
static const char tr_field_names[] = TR_PARAMS_FIELDS(TR_NAME_);
#undef TR_NAME_

const char* tr_controller_field_name(int code) {
  const char* s = tr_field_names;
  if (code < 1 || code > TR_PARAMS_NFIELDS) return "";
  while (--code) s += strlen(s) + 1;
  return s;
}

/* Physical ranges, in field order (decision D-28): the one definition every caller meets
 * (tr_controller_init, the Python binding, runtime/params.py through it, the firmware). They are
 * wide: any multirotor from a 1 g micro air vehicle to a 100 kg lifter fits; what they keep out
 * are values no airframe has, at which a step cannot give a finite command. */
typedef struct {
  casadi_real lo, hi;
  int8_t lo_open, hi_open, scope;
} tr_bounds;
#define TR_BOUNDS_(name, lo, hi, lo_open, hi_open, scope) {lo, hi, lo_open, hi_open, scope},
static const tr_bounds tr_ranges[] = {TR_PARAMS_RANGES(TR_BOUNDS_)};
#undef TR_BOUNDS_
#define TR_TEXTS_(name, unit, why, rule) {unit, why, rule},
static const char tr_range_texts[][3][TR_FIELD_TEXT_SIZE] = {TR_PARAMS_TEXTS(TR_TEXTS_)}; /* unit, why, rule */
#undef TR_TEXTS_
typedef char tr_ranges_match_fields_[(sizeof tr_ranges / sizeof tr_ranges[0] == TR_PARAMS_NFIELDS &&
                                      sizeof tr_range_texts / sizeof tr_range_texts[0] == TR_PARAMS_NFIELDS)
                                         ? 1
                                         : -1];

tr_param_range tr_controller_field_range(int code) {
  tr_param_range r;
  memset(&r, 0, sizeof r);
  r.unit = r.why = r.rule = "";
  if (code >= 1 && code <= (int)(sizeof tr_ranges / sizeof tr_ranges[0])) {
    const tr_bounds* b = &tr_ranges[code - 1];
    r.lo = b->lo, r.hi = b->hi, r.lo_open = b->lo_open, r.hi_open = b->hi_open, r.scope = b->scope;
    r.unit = tr_range_texts[code - 1][0], r.why = tr_range_texts[code - 1][1], r.rule = tr_range_texts[code - 1][2];
  }
  return r;
}

/* Where each real field lies in tr_params, its number of entries and its matrix dimension (0 for a
 * scalar or vector), in field order (the enum fields: all zero): a table, not a switch, for flash. */
typedef struct {
  uint16_t offset;
  uint8_t n, dim;
} tr_field_shape;
#define TR_SHAPE_(name, rows, cols, opt)                                                  \
  [TR_FIELD_##name - 1] = {(uint16_t)offsetof(tr_params, name), (uint8_t)((rows ? rows : 1) * (cols ? cols : 1)), \
                           (uint8_t)(rows == cols ? cols : 0)},
static const tr_field_shape tr_field_shapes[TR_PARAMS_NFIELDS] = {TR_PARAMS_REAL_FIELDS(TR_SHAPE_)};
#undef TR_SHAPE_
typedef char tr_field_shapes_fit_[(sizeof(tr_params) <= 65535 && TR_NTHETA <= 255) ? 1 : -1];

/* The values of field code: pointer (0 for a field that is not real), number of entries, matrix
 * dimension. */
static const casadi_real* tr_field_values(const tr_params* p, int code, int* n, int* dim) {
  const tr_field_shape* f = &tr_field_shapes[code - 1];
  *n = f->n, *dim = f->dim;
  return f->n ? (const casadi_real*)((const char*)p + f->offset) : 0;
}

/* lo <= x <= hi, strict where open; NaN fails. Compared in casadi_real, so that float(pi/2)
 * is pi/2 in a float build. */
static int tr_in_range(const tr_bounds* r, casadi_real x) {
  return (r->lo_open ? x > r->lo : x >= r->lo) && (r->hi_open ? x < r->hi : x <= r->hi);
}

int tr_controller_check_ranges(const tr_params* p, int* entry, casadi_real* value) {
  int code, i, n, dim;
  for (code = 1; code <= (int)(sizeof tr_ranges / sizeof tr_ranges[0]); ++code) {
    const tr_bounds* r = &tr_ranges[code - 1];
    const casadi_real* x = tr_field_values(p, code, &n, &dim);
    if (r->scope == TR_RANGE_NONE || !x) continue;
    for (i = 0; i < n; ++i) {
      if (r->scope == TR_RANGE_DIAGONAL && i % (dim + 1) != 0) continue;
      if (!tr_in_range(r, x[i])) {
        if (entry) *entry = n == 1 ? -1 : i;
        if (value) *value = x[i];
        return code;
      }
    }
  }
  return 0;
}

static int tr_finite(const casadi_real* x, int n) {
  int i;
  for (i = 0; i < n; ++i)
    if (!isfinite(x[i])) return 0;
  return 1;
}

/* Row-major rows x cols -> column-major (the transpose). */
static void tr_transpose(const casadi_real* a, int rows, int cols, casadi_real* out) {
  int i, j;
  for (i = 0; i < rows; ++i)
    for (j = 0; j < cols; ++j) out[i + rows * j] = a[j + cols * i];
}

/* Row-major n x n -> column-major in place: a no-op for an exactly symmetric a. */
static void tr_transpose_square(casadi_real* a, int n) {
  int i, j;
  for (i = 0; i < n; ++i)
    for (j = 0; j < i; ++j) {
      const casadi_real x = a[i * n + j];
      a[i * n + j] = a[j * n + i], a[j * n + i] = x;
    }
}

/* Symmetric (to a relative tolerance) and positive definite (Cholesky into L, n x n), n <= 12,
 * row-major. */
static int tr_spd(const casadi_real* a, int n, casadi_real* L) {
  casadi_real scale = TR_C(0.0);
  int i, j, k;
  for (i = 0; i < n * n; ++i) scale = TR_FMAX(scale, TR_FABS(a[i]));
  if (!(scale > TR_C(0.0))) return 0;
  for (i = 0; i < n; ++i)
    for (j = 0; j < i; ++j)
      if (TR_FABS(a[i * n + j] - a[j * n + i]) > TR_C(1e3) * TR_REAL_EPS * scale) return 0;
  for (j = 0; j < n; ++j) {
    casadi_real d = a[j * n + j];
    for (k = 0; k < j; ++k) d -= L[j * n + k] * L[j * n + k];
    if (!(d > TR_C(0.0))) return 0;
    L[j * n + j] = TR_SQRT(d);
    for (i = j + 1; i < n; ++i) {
      casadi_real s = a[i * n + j];
      for (k = 0; k < j; ++k) s -= L[i * n + k] * L[j * n + k];
      L[i * n + j] = s / L[j * n + j];
    }
  }
  return 1;
}

static int tr_is_diagonal(const casadi_real* a, int n) {
  int i, j;
  for (i = 0; i < n; ++i)
    for (j = 0; j < n; ++j)
      if (i != j && a[i * n + j] != TR_C(0.0)) return 0;
  return 1;
}

static int tr_all_zero(const casadi_real* a, int n) {
  int i;
  for (i = 0; i < n; ++i)
    if (a[i] != TR_C(0.0)) return 0;
  return 1;
}

/* P of (40) from the generated closed form when K_P, K_D, Q_1 are diagonal (row-major out). */
static void tr_lyapunov_diagonal(tr_controller* c, const tr_params* p, casadi_real* P) {
  casadi_real kp[6], kd[6], q1[12];
  int i;
  for (i = 0; i < 6; ++i) kp[i] = p->KP[7 * i], kd[i] = p->KD[7 * i];
  for (i = 0; i < 12; ++i) q1[i] = p->Q1[13 * i];
  {
    const casadi_real* arg[3] = {kp, kd, q1};
    casadi_real* res[1] = {P}; /* symmetric: row- and column-major agree */
    TR_RUN(c, tr_lyapunov_p, arg, res);
  }
}

/* max |A_ref^T P + P A_ref + Q_1| <= tol max|Q_1| (row-major P, Q_1; A (12 x 12) is scratch). */
static int tr_lyapunov_residual_ok(const tr_params* p, const casadi_real* P, casadi_real* A) {
  casadi_real worst = TR_C(0.0), scale = TR_C(0.0);
  int i, j, k;
  memset(A, 0, TR_NE * TR_NE * sizeof *A);
  for (i = 0; i < 6; ++i) {
    A[i * 12 + 6 + i] = TR_C(1.0);
    for (j = 0; j < 6; ++j) A[(6 + i) * 12 + j] = -p->KP[i * 6 + j], A[(6 + i) * 12 + 6 + j] = -p->KD[i * 6 + j];
  }
  for (i = 0; i < 12; ++i)
    for (j = 0; j < 12; ++j) {
      casadi_real r = p->Q1[i * 12 + j];
      for (k = 0; k < 12; ++k) r += A[k * 12 + i] * P[k * 12 + j] + P[i * 12 + k] * A[k * 12 + j];
      worst = TR_FMAX(worst, TR_FABS(r));
      scale = TR_FMAX(scale, TR_FABS(p->Q1[i * 12 + j]));
    }
  {
    /* rounding of 24-term sums of |A| |P| products, with a wide safety factor */
    casadi_real pmax = TR_C(0.0), amax = TR_C(1.0);
    for (i = 0; i < TR_NE * TR_NE; ++i) pmax = TR_FMAX(pmax, TR_FABS(P[i])), amax = TR_FMAX(amax, TR_FABS(A[i]));
    return worst <= TR_C(1e3) * TR_REAL_EPS * (TR_C(24.0) * amax * pmax + scale);
  }
}

/* The rules of tr_controller_init on c->par, the parameters as given (row-major); computes c->par.P
 * where it is all zero. Works in c->scratch.init, so that init's stack stays small. */
static int tr_validate(tr_controller* c) {
  tr_params* p = &c->par;
  casadi_real* L = c->scratch.init.L;
  int i;
  const int out_of_range = tr_controller_check_ranges(p, 0, 0); /* also every non-finite entry */
  if (out_of_range) return out_of_range;
  /* the ranges of a matrix bound its diagonal; the rest must be finite and make it symmetric PD */
  if (!tr_finite(p->I, 9) || !tr_spd(p->I, 3, L)) return TR_FIELD_I;
  if (!tr_finite(p->KP, TR_NQ * TR_NQ) || !tr_spd(p->KP, TR_NQ, L)) return TR_FIELD_KP;
  if (!tr_finite(p->KD, TR_NQ * TR_NQ) || !tr_spd(p->KD, TR_NQ, L)) return TR_FIELD_KD;
  if (!tr_finite(p->Q1, TR_NE * TR_NE) || !tr_spd(p->Q1, TR_NE, L)) return TR_FIELD_Q1;
  if (!tr_finite(p->P, TR_NE * TR_NE)) return TR_FIELD_P;
  if (tr_all_zero(p->P, TR_NE * TR_NE)) {
    if (!(tr_is_diagonal(p->KP, 6) && tr_is_diagonal(p->KD, 6) && tr_is_diagonal(p->Q1, 12))) return TR_FIELD_P;
    tr_lyapunov_diagonal(c, p, p->P);
  }
  if (!tr_spd(p->P, 12, L) || !tr_lyapunov_residual_ok(p, p->P, c->scratch.init.A)) return TR_FIELD_P;
  if (!tr_finite(p->M, TR_NE * TR_NE) || !tr_spd(p->M, TR_NE, L)) return TR_FIELD_M;
  if (!(p->p == TR_FLOOR(p->p))) return TR_FIELD_p;
  /* mu_kappa counts a vertical demand at or below kappa as no thrust: hover must not be one */
  if (!(p->kappa < p->m * p->g)) return TR_FIELD_kappa;
  {
    /* the filter's discretization is stable for wn dt < 0.83; and phi_ref_ddot feeds back into
       v_tran through -m R r_C^x omega_dot_ref with a loop gain of about wn^2 |r_C| / g (D-9) */
    const casadi_real wn = TR_C(2.0) * TR_PI * p->phi_filter_hz;
    const casadi_real rc = TR_SQRT(p->r_C[0] * p->r_C[0] + p->r_C[1] * p->r_C[1] + p->r_C[2] * p->r_C[2]);
    if (!(wn * p->dt <= TR_C(0.8) && wn * wn * rc <= TR_C(0.5) * p->g))
      return TR_FIELD_phi_filter_hz;
  }
  if (p->law < TR_LAW_NONE || p->law > TR_LAW_EMOD) return TR_FIELD_law;
  if (p->alloc < TR_ALLOC_INDEPENDENT || p->alloc > TR_ALLOC_LOCKED) return TR_FIELD_alloc;
  if (p->adapt != TR_ADAPT_BLOCKS && p->adapt != TR_ADAPT_FULL) return TR_FIELD_adapt;
  if (p->adapt == TR_ADAPT_BLOCKS) {
    /* row-major 39 x 6: entry (i, j) outside the blocks of (18) must be zero */
    for (i = 0; i < TR_NTHETA; ++i)
      if (((i / TR_NTHETA_COLS) < TR_NPHI_TRAN) != ((i % TR_NTHETA_COLS) < 3)) {
        if (p->theta_bar[i] != TR_C(0.0)) return TR_FIELD_theta_bar;
        if (p->theta0[i] != TR_C(0.0)) return TR_FIELD_theta0;
      }
  }
  {
    /* (e0 = 0, Theta_hat(t0)) inside the constraint set (37) */
    casadi_real s = TR_C(0.0);
    for (i = 0; i < TR_NTHETA; ++i) {
      const casadi_real d = p->theta0[i] - p->theta_bar[i];
      s += d * d / p->gamma[i / TR_NTHETA_COLS];
    }
    if (!(p->h_max - s > 0)) return TR_FIELD_theta0;
  }
  return 0;
}

static void tr_hover_command(const tr_params* p, tr_cmd* cmd) {
  int i;
  memset(cmd, 0, sizeof *cmd);
  for (i = 0; i < 4; ++i) cmd->T[i] = TR_FMIN(p->m * p->g / TR_C(4.0), p->T_max);
  cmd->u[1] = p->m * p->g;
  cmd->v[2] = p->m * p->g;
  cmd->h = p->h_max;
}

/* Q of (29); for alloc LOCKED also the factors of its untilted rows, so that a singular geometry
 * is refused here (naming alloc) and the step never meets a zero pivot. */
static int tr_allocation_setup(tr_controller* c, const tr_params* p) {
  const casadi_real* arg[4] = {&p->Lx, &p->Ly, &p->Lz, &p->kT};
  casadi_real* res[1] = {c->Q};
  TR_RUN(c, tr_allocation_matrix, arg, res);
  if (p->alloc == TR_ALLOC_LOCKED && tr_locked_factor(c->Q, c->locked_lu, c->locked_perm) != 0) return TR_FIELD_alloc;
  return 0;
}

/* c->par's matrices into the kernels' column-major order, in place (tr_controller.h). */
static void tr_store_column_major(tr_controller* c) {
  tr_params* p = &c->par;
  casadi_real* buf = c->scratch.rk4.next;
  memcpy(buf, p->theta_bar, sizeof p->theta_bar);
  tr_transpose(buf, TR_NPHI, TR_NTHETA_COLS, p->theta_bar);
  tr_transpose_square(p->I, 3);
  tr_transpose_square(p->KP, TR_NQ);
  tr_transpose_square(p->KD, TR_NQ);
  tr_transpose_square(p->P, TR_NE);
  tr_transpose_square(p->M, TR_NE);
}

int tr_controller_init(tr_controller* c, const tr_params* par) {
  tr_params* p = &c->par;
  int bad, i;
  memset(c, 0, sizeof *c);
  *p = *par; /* validated (and P computed) in place */
  bad = tr_validate(c);
  if (!bad) bad = tr_allocation_setup(c, p);
  if (bad) {
    memset(c, 0, sizeof *c);
    return bad;
  }
  tr_transpose(p->theta0, TR_NPHI, TR_NTHETA_COLS, c->theta_hat);
  tr_store_column_major(c);
  for (i = 0; i < TR_NPHI; ++i) c->inv_gamma[i] = TR_C(1.0) / p->gamma[i];
  c->s_theta = tr_mrac_gain_weight(p->adapt == TR_ADAPT_BLOCKS, c->theta_hat, p->theta_bar, c->inv_gamma);
  c->mrac_span = tr_mrac_gamma_uniform(p->gamma);
  c->mrac_axis = tr_mrac_axis_coupled(p->P) && tr_mrac_axis_coupled(p->M);
  for (i = 0; i < TR_NTHETA; ++i) c->theta_bar_max = TR_FMAX(c->theta_bar_max, TR_FABS(p->theta_bar[i]));
  c->v_tran_prev[2] = p->m * p->g;
  tr_hover_command(p, &c->last_good);
  c->last_good.h = p->h_max - c->s_theta; /* at e = 0 */
  c->last_good.dtheta_norm = TR_SQRT(c->s_theta);
  memset(&c->scratch, 0, sizeof c->scratch);
  return 0;
}

static int tr_inputs_finite(casadi_real t, const tr_meas* m, const tr_ref* r) {
  return isfinite(t) && tr_finite(m->q, 6) && tr_finite(m->qdot, 6) && tr_finite(m->alpha, 4) &&
         tr_finite(m->alpha_dot, 4) && tr_finite(m->Omega, 4) && tr_finite(m->Omega_dot, 4) && tr_finite(r->r, 3) &&
         tr_finite(r->r_dot, 3) && tr_finite(r->r_ddot, 3) && isfinite(r->theta) && isfinite(r->theta_dot) &&
         isfinite(r->theta_ddot) && isfinite(r->psi) && isfinite(r->psi_dot) && isfinite(r->psi_ddot);
}

/* Reference roll from the previous v_tran (D-9) and its filtered rate and acceleration. */
static void tr_reference_roll(tr_controller* c, const tr_ref* ref, casadi_real* phi, casadi_real* rate,
                              casadi_real* acc) {
  const tr_params* p = &c->par;
  const casadi_real* arg[4] = {c->v_tran_prev, &ref->theta, &ref->psi, &p->kappa};
  casadi_real* res[1] = {phi};
  const casadi_real wn = TR_C(2.0) * TR_PI * p->phi_filter_hz;
  TR_RUN(c, tr_phi_ref, arg, res);
  {
    /* critically damped second-order tracking filter, semi-implicit Euler over dt; the new
       filter state goes to phi_f_next and is kept only if the step ends without an error */
    const casadi_real x = c->steps ? c->phi_f[0] : *phi, xd = c->steps ? c->phi_f[1] : TR_C(0.0);
    *acc = wn * wn * (*phi - x) - TR_C(2.0) * wn * xd;
    c->phi_f_next[1] = xd + p->dt * *acc;
    c->phi_f_next[0] = x + p->dt * c->phi_f_next[1];
    *rate = c->phi_f_next[1];
  }
}

/* T_i in [0, T_max], alpha_i in [-alpha_max, alpha_max]; returns the warning bits. */
static int32_t tr_saturate(const tr_params* p, casadi_real* T, casadi_real* alpha) {
  int32_t st = 0;
  int i;
  for (i = 0; i < 4; ++i) {
    if (!(T[i] >= TR_C(0.0))) T[i] = TR_C(0.0), st |= TR_WARN_THRUST_SATURATED;
    if (T[i] > p->T_max) T[i] = p->T_max, st |= TR_WARN_THRUST_SATURATED;
    if (alpha[i] > p->alpha_max) alpha[i] = p->alpha_max, st |= TR_WARN_TILT_SATURATED;
    if (alpha[i] < -p->alpha_max) alpha[i] = -p->alpha_max, st |= TR_WARN_TILT_SATURATED;
  }
  return st;
}

/* Q A(alpha) (5 x 4, column-major). */
static void tr_tilted_allocation(const tr_controller* c, const casadi_real* alpha, casadi_real* QA) {
  tr_tilted_map(c->Q, alpha, QA);
}

/* Theorem 4.2, 4.3, the bounded or the locked allocation; returns 0, or TR_ERR_NUMERIC if the
 * bounded solver refused. */
static int32_t tr_allocate(tr_controller* c, const casadi_real* u, casadi_real* T, casadi_real* alpha) {
  const tr_params* p = &c->par;
  const casadi_real* arg[5] = {u, &p->Lx, &p->Ly, &p->Lz, &p->kT};
  casadi_real* res[2] = {T, alpha};
  if (p->alloc == TR_ALLOC_INDEPENDENT) {
    TR_RUN(c, tr_allocate_independent, arg, res);
  } else if (p->alloc == TR_ALLOC_EQUAL) {
    TR_RUN(c, tr_allocate_equal, arg, res);
  } else if (p->alloc == TR_ALLOC_LOCKED) {
    tr_allocate_locked(c->locked_lu, c->locked_perm, u, T, alpha);
  } else if (tr_allocate_bounded(c->Q, u, p->T_max, T, alpha) != 0) {
    return TR_ERR_NUMERIC;
  }
  return 0;
}

/* |Q A(alpha) T - u| > 1 % of |u| (plus 1 mN) after saturation. */
static int tr_unrealized(tr_controller* c, const casadi_real* u, const casadi_real* T, const casadi_real* alpha) {
  casadi_real QA[20], miss[5];
  int r, i;
  tr_tilted_allocation(c, alpha, QA);
  for (r = 0; r < 5; ++r) {
    miss[r] = -u[r];
    for (i = 0; i < 4; ++i) miss[r] += QA[r + 5 * i] * T[i];
  }
  /* scaled norms: squares of absurd demands would overflow and compare inf with inf */
  return !(tr_scaled_norm(miss, 5) <= TR_C(0.01) * tr_scaled_norm(u, 5) + TR_C(1e-3));
}

/* tr(dTheta^T Gamma^-1 dTheta) of the step theta_hat -> next (both column-major 39 x 6): the
 * squared size of one step in the norm of the constraint set (37). inf (or NaN) for an absurd step. */
static casadi_real tr_step_weight(const tr_controller* c, const casadi_real* next) {
  casadi_real s = TR_C(0.0);
  int i, j;
  for (j = 0; j < TR_NTHETA_COLS; ++j)
    for (i = 0; i < TR_NPHI; ++i) {
      const casadi_real d = next[i + TR_NPHI * j] - c->theta_hat[i + TR_NPHI * j];
      s += d * d * c->inv_gamma[i];
    }
  return s;
}

/* One step may move Theta_hat by at most 2 sqrt(h_max) in the Gamma^-1 norm, the diameter of the
 * set (37) that (46) keeps Theta_hat - Theta_bar in for all time: (46) never meets the bound (both
 * ends lie inside the set), and under (47) a larger step is no adaptation but the answer to an
 * absurd, if finite, sample (e.g. a 1e10 rad/s reference). */
static int tr_step_admissible(const tr_controller* c, const casadi_real* next) {
  return tr_step_weight(c, next) <= TR_C(4.0) * c->par.h_max;
}

/* (46): one RK4 step from the sample's gain weight s0, split into 2, 4, 8, 16 substeps while a
 * stage or the end state would reach h <= 0; TR_ERR_ADAPT_STEP (Theta_hat kept) if the step is
 * not admissible (tr_step_admissible). */
static int32_t tr_advance_mrac(tr_controller* c, const casadi_real* phi, const tr_mrac_invariants* iv,
                               casadi_real s0) {
  const tr_params* p = &c->par;
  const int block = p->adapt == TR_ADAPT_BLOCKS;
  int n, k;
  for (n = 1; n <= 16; n *= 2) {
    const casadi_real* from = c->theta_hat;
    casadi_real s = s0;
    int ok = 1;
    for (k = 0; k < n && ok; ++k) {
      casadi_real* to = c->scratch.rk4.next; /* substep k > 0 advances it in place */
      const casadi_real h_min = tr_mrac_rk4_46(block, from, s, phi, p->theta_bar, p->gamma, c->inv_gamma, p->h_max,
                                               iv, p->dt / (casadi_real)n, to, &s, &c->scratch.rk4.stages);
      ok = h_min > TR_C(0.0) && p->h_max - iv->eMe - s > TR_C(0.0) && tr_finite(to, TR_NTHETA);
      from = to;
    }
    if (ok) {
      if (!tr_step_admissible(c, from)) return TR_ERR_ADAPT_STEP;
      memcpy(c->theta_hat, from, sizeof c->theta_hat);
      c->s_theta = s; /* the last pass's gain weight is that of the new theta_hat, bit for bit */
      return n > 1 ? TR_WARN_BARRIER_SUBSTEP : 0;
    }
  }
  return TR_WARN_BARRIER_STEP;
}

/* (46) on the span path (Gamma = gamma 1, D-35): the step and its 2..16 substeps in the three span
 * coordinates, then one pass rebuilds Theta_hat; the same checks as tr_advance_mrac, the end state's
 * and the step's weights from the Gram matrix. w (6,) is (36) at theta_hat: -w = Phi^T dTheta. */
static int32_t tr_advance_mrac_span(tr_controller* c, const casadi_real* phi, const tr_mrac_invariants* iv,
                                    casadi_real s0, const casadi_real* w) {
  const tr_params* p = &c->par;
  const int block = p->adapt == TR_ADAPT_BLOCKS;
  casadi_real u[TR_NTHETA_COLS];
  tr_mrac_span sp;
  int n, k, i;
  for (i = 0; i < TR_NTHETA_COLS; ++i) u[i] = -w[i];
  tr_mrac_span_gram(block, s0, u, phi, p->gamma[0], iv->a, iv->b, &sp);
  for (n = 1; n <= 16; n *= 2) {
    casadi_real delta[3] = {TR_C(0.0), TR_C(0.0), TR_C(0.0)}, end[3], s = s0;
    int ok = 1;
    for (k = 0; k < n && ok; ++k) {
      const casadi_real h_min = tr_mrac_span_rk4_46(&sp, p->h_max, iv, p->dt / (casadi_real)n, delta);
      end[0] = TR_C(1.0) + delta[0], end[1] = delta[1], end[2] = delta[2];
      s = tr_mrac_span_weight(&sp, end);
      ok = h_min > TR_C(0.0) && p->h_max - iv->eMe - s > TR_C(0.0) && tr_finite(delta, 3);
    }
    if (!ok) continue;
    if (!(tr_mrac_span_weight(&sp, delta) <= TR_C(4.0) * p->h_max)) return TR_ERR_ADAPT_STEP; /* tr_step_admissible */
    /* an end state that could overflow counts as non-finite, as in tr_advance_mrac; otherwise the
       rebuild cannot fail and writes theta_hat in place */
    if (!isfinite(TR_C(4.0) * tr_mrac_span_bound_46(&sp, c->theta_bar_max, iv->a, iv->b, delta))) continue;
    tr_mrac_span_rebuild_46(block, c->theta_hat, p->theta_bar, phi, iv->a, iv->b, delta);
    c->s_theta = s;
    return n > 1 ? TR_WARN_BARRIER_SUBSTEP : 0;
  }
  return TR_WARN_BARRIER_STEP;
}

/* (47): one RK4 step; TR_ERR_NUMERIC for a non-finite Theta_hat, TR_ERR_ADAPT_STEP for a step beyond
 * tr_step_admissible's bound (Theta_hat kept for both). On the span path (D-35) the step is taken in
 * two coordinates and one pass rebuilds Theta_hat with its gain weight and the step's. */
static int32_t tr_advance_emod(tr_controller* c, const casadi_real* phi, const tr_mrac_invariants* iv) {
  const tr_params* p = &c->par;
  const int block = p->adapt == TR_ADAPT_BLOCKS;
  casadi_real* next = c->scratch.rk4.next;
  casadi_real s, weight;
  if (c->mrac_span) {
    casadi_real delta[2] = {TR_C(0.0), TR_C(0.0)};
    tr_mrac_span_rk4_47(p->gamma[0], iv->c_emod, p->dt, delta);
    s = tr_mrac_span_rebuild_47(block, c->theta_hat, p->theta_bar, phi, iv->a, delta, c->inv_gamma[0], next, &weight);
    /* a non-finite entry makes both sums inf or NaN; only then is the entry check needed */
    if (!(isfinite(s) && isfinite(weight)) && !tr_finite(next, TR_NTHETA)) return TR_ERR_NUMERIC;
    if (!(weight <= TR_C(4.0) * p->h_max)) return TR_ERR_ADAPT_STEP;
  } else {
    tr_mrac_rk4_47(block, c->theta_hat, phi, p->gamma, iv, p->dt, next, &c->scratch.rk4.stages);
    if (!tr_finite(next, TR_NTHETA)) return TR_ERR_NUMERIC;
    if (!tr_step_admissible(c, next)) return TR_ERR_ADAPT_STEP;
    s = tr_mrac_gain_weight(block, next, p->theta_bar, c->inv_gamma);
  }
  memcpy(c->theta_hat, next, sizeof c->theta_hat);
  c->s_theta = s;
  return 0;
}

static void tr_propeller_state(tr_controller* c, const tr_meas* m, casadi_real* prop) {
  int i;
  for (i = 0; i < 4; ++i) {
    const casadi_real add = c->steps ? (m->alpha_dot[i] - c->alpha_dot_prev[i]) / c->par.dt : TR_C(0.0);
    const casadi_real Odd = c->steps ? (m->Omega_dot[i] - c->Omega_dot_prev[i]) / c->par.dt : TR_C(0.0);
    prop[6 * i + 0] = m->alpha[i];
    prop[6 * i + 1] = m->alpha_dot[i];
    prop[6 * i + 2] = add;
    prop[6 * i + 3] = m->Omega[i];
    prop[6 * i + 4] = m->Omega_dot[i];
    prop[6 * i + 5] = Odd;
  }
}

static int32_t tr_hold(tr_controller* c, int32_t status, tr_cmd* cmd) {
  *cmd = c->last_good;
  cmd->status = status;
  return status;
}

int32_t tr_controller_step(tr_controller* c, casadi_real t, const tr_meas* meas, const tr_ref* ref, tr_cmd* cmd) {
  const tr_params* p = &c->par;
  casadi_real q_ref[6], qd_ref[6], qdd_ref[6], e[TR_NE], phi[TR_NPHI], w[6], v[6], u[5], prop[24], T[4], alpha[4];
  casadi_real phi_ref, phi_rate, phi_acc, s0 = c->s_theta, two_pi = TR_C(2.0) * TR_PI;
  casadi_real a_hat[6]; /* beta's estimated term Theta_bar^T Phi - w, m/s², rad/s² */
  tr_mrac_invariants iv;
  int32_t status = 0;
  int i;

  if (!tr_inputs_finite(t, meas, ref) || (c->steps > 0 && !(t > c->t_prev))) return tr_hold(c, TR_ERR_INPUT, cmd);
  if (!(TR_FABS(meas->q[4]) < p->theta_max)) return tr_hold(c, TR_ERR_ATTITUDE, cmd);

  tr_reference_roll(c, ref, &phi_ref, &phi_rate, &phi_acc);
  for (i = 0; i < 3; ++i) q_ref[i] = ref->r[i], qd_ref[i] = ref->r_dot[i], qdd_ref[i] = ref->r_ddot[i];
  q_ref[3] = phi_ref, qd_ref[3] = phi_rate, qdd_ref[3] = phi_acc;
  q_ref[4] = ref->theta, qd_ref[4] = ref->theta_dot, qdd_ref[4] = ref->theta_ddot;
  /* D-15: the yaw reference nearest to the measured yaw */
  q_ref[5] = ref->psi + two_pi * TR_FLOOR((meas->q[5] - ref->psi) / two_pi + TR_C(0.5));
  qd_ref[5] = ref->psi_dot, qdd_ref[5] = ref->psi_ddot;
  for (i = 0; i < 6; ++i) e[i] = meas->q[i] - q_ref[i], e[6 + i] = meas->qdot[i] - qd_ref[i];

  {
    const casadi_real* arg[4] = {meas->q, meas->qdot, &p->m, &p->g};
    casadi_real* res[1] = {phi};
    TR_RUN(c, tr_regressor, arg, res);
  }
  /* w (36) and beta's a_hat = Theta_bar^T Phi - w in one pass over the adapted rows; no law: w = 0 */
  if (p->law == TR_LAW_NONE) {
    tr_mrac_adaptive_w_rows(p->adapt == TR_ADAPT_BLOCKS, p->theta_bar, p->theta_bar, phi, w, a_hat);
  } else if (c->mrac_span) {
    /* the gain weight summed afresh with w: the span path's end weight comes from the Gram matrix,
       whose rounding must not accumulate from step to step (D-35) */
    s0 = tr_mrac_adaptive_w_weight(p->adapt == TR_ADAPT_BLOCKS, c->theta_hat, p->theta_bar, phi,
                                           c->inv_gamma[0], w, a_hat);
  } else {
    tr_mrac_adaptive_w_rows(p->adapt == TR_ADAPT_BLOCKS, c->theta_hat, p->theta_bar, phi, w, a_hat); /* D-19: zero off the blocks */
  }
  tr_propeller_state(c, meas, prop);
  {
    /* (18) as one SX graph given a_hat (D-36) */
    const casadi_real* arg[TR_BETA_GIVEN_SZ_ARG] = {meas->q, meas->qdot, q_ref, qd_ref, qdd_ref, a_hat, p->r_C,
                                                    p->I, &p->m, &p->g, prop, p->J, p->KP, p->KD, &p->kappa};
    casadi_real* res[TR_BETA_GIVEN_SZ_RES] = {v};
    TR_RUN(c, tr_beta_given, arg, res);
  }
  {
    const casadi_real* arg[2] = {v, q_ref};
    casadi_real* res[1] = {u};
    TR_RUN(c, tr_control_input, arg, res);
  }
  if (tr_allocate(c, u, T, alpha) != 0) return tr_hold(c, TR_ERR_NUMERIC, cmd);
  if (!(tr_finite(v, 6) && tr_finite(u, 5) && tr_finite(T, 4) && tr_finite(alpha, 4)))
    return tr_hold(c, TR_ERR_NUMERIC, cmd);
  if (u[1] <= p->kappa || v[2] <= p->kappa) status |= TR_WARN_LOW_THRUST;
  status |= tr_saturate(p, T, alpha);
  /* Theorem 4.2 reproduces u exactly (Q A(alpha*) T* = Q Q^+ u = u): without saturation there
     is nothing to check, and the check's four sines and cosines are saved */
  if ((p->alloc != TR_ALLOC_INDEPENDENT || (status & (TR_WARN_THRUST_SATURATED | TR_WARN_TILT_SATURATED))) &&
      tr_unrealized(c, u, T, alpha))
    status |= TR_WARN_UNREALIZED;

  /* h, V, |dTheta| at the sample, then Theta_hat by one RK4 step */
  if (c->mrac_axis) /* a direct call either way, so that the firmware's stack bound sees the callee */
    tr_mrac_step_invariants_axis(e, p->P, p->M, p->sigma, p->p, &iv);
  else
    tr_mrac_step_invariants(e, p->P, p->M, p->sigma, p->p, &iv);
  {
    const casadi_real s = s0, h = p->h_max - iv.eMe - s;
    cmd->h = h;
    cmd->V = h > TR_C(0.0) ? (iv.ePe + s) / h : TR_C(0.0);
    cmd->dtheta_norm = TR_SQRT(s);
    if (!(isfinite(cmd->h) && isfinite(cmd->V) && isfinite(cmd->dtheta_norm) && isfinite(iv.c)))
      return tr_hold(c, TR_ERR_NUMERIC, cmd);
    if (!(h > TR_C(0.0))) status |= TR_WARN_OUTSIDE_BARRIER;
  }
  if (p->law == TR_LAW_MRAC && !(status & TR_WARN_OUTSIDE_BARRIER)) {
    const int32_t adv = c->mrac_span ? tr_advance_mrac_span(c, phi, &iv, s0, w) : tr_advance_mrac(c, phi, &iv, s0);
    if (adv & TR_ERR_MASK) return tr_hold(c, adv, cmd);
    status |= adv;
  } else if (p->law == TR_LAW_EMOD) {
    const int32_t adv = tr_advance_emod(c, phi, &iv);
    if (adv & TR_ERR_MASK) return tr_hold(c, adv, cmd);
  }

  memcpy(cmd->T, T, sizeof T);
  memcpy(cmd->alpha, alpha, sizeof alpha);
  memcpy(cmd->u, u, sizeof u);
  memcpy(cmd->v, v, sizeof v);
  memcpy(cmd->e, e, sizeof e);
  cmd->phi_ref = phi_ref;
  cmd->status = status;
  for (i = 0; i < 3; ++i) c->v_tran_prev[i] = v[i];
  c->phi_f[0] = c->phi_f_next[0], c->phi_f[1] = c->phi_f_next[1];
  for (i = 0; i < 4; ++i) c->alpha_dot_prev[i] = meas->alpha_dot[i], c->Omega_dot_prev[i] = meas->Omega_dot[i];
  c->t_prev = t;
  c->steps++;
  if (!(status & TR_ERR_MASK)) c->last_good = *cmd;
  return status;
}
