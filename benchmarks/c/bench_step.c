/*
 * bench_step.c - native benchmark of one control step (tr_controller_step), for
 * benchmarks/step_bench.py.  Not a test: it prints figures, it asserts nothing.
 *
 * Parameters: the paper's flight test (K_P = diag(4, 7, 5.5, 35, 20, 60),
 * K_D = diag(2.2, 2, 3, 9, 4.5, 10), h_max = 185.5, M = 1_12, p = 1, Gamma = 2 1_39,
 * Q_1 = 1_12, sigma = 1e-5, dt = 1/150, m = 2, I = diag(0.0208, 0.0468, 0.0303),
 * Lx = 0.2, Ly = 0.25, Lz = 0.05, kT = 0.016, k = 1.5e-5, T_max = 15, alpha_max = pi/2,
 * theta_max = 80 deg, phi_filter_hz = 10, kappa = 1e-3, J = (1e-6, 3e-5, 3e-5));
 * g = 9.81, r_C = 0, Theta_bar = Theta_hat(t0) = 0 (D-5), law (46), allocation
 * Theorem 4.2; P left zero so tr_controller_init computes it for the diagonal gains.
 *
 * Measurements: a deterministic, varying near-hover sequence (bench_sample below;
 * benchmarks/step_bench.py has the same formulas), precomputed before any timing, so
 * the compiler sees data it cannot fold.  Every batch restarts from the same
 * initialized controller (a struct copy outside the timed region), so every batch does
 * the same work: steps 0 .. n-1 of the sequence.
 *
 * Theta_hat adapts in full (39 x 6, the paper's (46), as the NumPy and CasADi paths of step_bench.py);
 * --adapt=blocks selects the 117 entries of D-19 where tr_params has the adapt field.
 *
 * --path=general keeps the loops of every RK4 stage (tr_controller.mrac_span = 0) where the controller
 * would take the span path of the uniform Gamma (D-35): the "before" of benchmarks/step_bench.py.
 *
 * Modes (one line of JSON on stdout for each), after the optional --adapt=full|blocks, --path=span|general:
 *   bench_step time  [n_steps [batches]]  median ns per step over batches (CLOCK_MONOTONIC)
 *   bench_step count [n_steps]            n_steps steps once from init (for callgrind)
 *   bench_step parts [n_steps [batches]]  isolated timings of the kernels of one step
 *   bench_step first                      the command of sample 0 (%.17g) and the last one
 *   bench_step seq   [n_steps]            the measurement sequence (%.17g) to cross-check
 *
 * Build (step_bench.py does this): gcc -std=c99 -O2 -Igenerated -Icpp bench_step.c
 *   cpp/tr_controller.c cpp/tr_bvls.c generated/<the kernels tr_controller.c and this file use>.c -lm
 *   [-DBENCH_MRAC_ADAPTIVE_W when tr_controller.c computes w with tr_mrac_adaptive_w]
 *   [-DBENCH_HAVE_ADAPT when tr_params has the adapt field (D-19)]
 *   [-DBENCH_RK4_BLOCK_ARG when tr_mrac_rk4_46 takes a leading 'block' flag]
 *   [-DBENCH_HAVE_SPAN when tr_controller has the mrac_span switch (D-35)]
 *   [-DBENCH_NO_PARTS leaves out the isolated kernel timings, which call kernel APIs directly:
 *    step_bench.py falls back to it when those APIs changed and the full build fails]
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "tr_controller.h"
#include "tr_kernels.h"
#include "tr_mrac_step.h"

#define BENCH_PI 3.14159265358979323846
/* the propellers' spin signs, runtime/core/geometry.py's SPIN_SIGNS: step_bench.py defines them */
#ifndef BENCH_SPIN_SIGNS
#error "BENCH_SPIN_SIGNS (SPIN_SIGNS, comma-separated) is defined by benchmarks/step_bench.py"
#endif
#define MAX_STEPS 100000

typedef struct {
  double t;
  tr_meas meas;
  tr_ref ref;
} bench_sample;

/* Sample k of the sequence (t = (k + 1) dt); the same formulas as step_bench.py. */
static void bench_sample_at(int k, double dt, bench_sample* s) {
  static const double spin[4] = {BENCH_SPIN_SIGNS};
  const double t = (double)(k + 1) * dt;
  tr_ref* r = &s->ref;
  tr_meas* m = &s->meas;
  int i;
  memset(s, 0, sizeof *s);
  s->t = t;
  r->r[0] = 0.3 * sin(0.5 * t), r->r[1] = 0.2 * sin(0.7 * t), r->r[2] = 1.0 + 0.1 * sin(0.3 * t);
  r->r_dot[0] = 0.15 * cos(0.5 * t), r->r_dot[1] = 0.14 * cos(0.7 * t), r->r_dot[2] = 0.03 * cos(0.3 * t);
  r->r_ddot[0] = -0.075 * sin(0.5 * t), r->r_ddot[1] = -0.098 * sin(0.7 * t), r->r_ddot[2] = -0.009 * sin(0.3 * t);
  r->theta = 0.05 * sin(0.4 * t), r->theta_dot = 0.02 * cos(0.4 * t), r->theta_ddot = -0.008 * sin(0.4 * t);
  r->psi = 0.3 * sin(0.2 * t), r->psi_dot = 0.06 * cos(0.2 * t), r->psi_ddot = -0.012 * sin(0.2 * t);
  m->q[0] = r->r[0] + 0.02 * sin(3.1 * t);
  m->q[1] = r->r[1] + 0.02 * cos(2.3 * t);
  m->q[2] = r->r[2] + 0.01 * sin(1.7 * t);
  m->q[3] = 0.03 * sin(2.9 * t);
  m->q[4] = r->theta + 0.02 * cos(3.7 * t);
  m->q[5] = r->psi + 0.01 * sin(4.3 * t);
  m->qdot[0] = r->r_dot[0] + 0.05 * cos(3.1 * t);
  m->qdot[1] = r->r_dot[1] - 0.04 * sin(2.3 * t);
  m->qdot[2] = r->r_dot[2] + 0.02 * cos(1.7 * t);
  m->qdot[3] = 0.08 * cos(2.9 * t);
  m->qdot[4] = r->theta_dot - 0.07 * sin(3.7 * t);
  m->qdot[5] = r->psi_dot + 0.04 * cos(4.3 * t);
  for (i = 0; i < 4; ++i) {
    m->alpha[i] = 0.05 * sin(1.3 * t + (double)i);
    m->alpha_dot[i] = 0.065 * cos(1.3 * t + (double)i);
    m->Omega[i] = fmod(610.0 * t + (double)i, 2.0 * BENCH_PI);
    m->Omega_dot[i] = spin[i] * (600.0 + 20.0 * sin(0.9 * t + (double)i));
  }
}

/* --adapt=full|blocks (tr_params.adapt, when tr_controller.h has it: -DBENCH_HAVE_ADAPT) */
static int g_adapt_full = 1;
/* --path=general keeps the loops of every RK4 stage although Gamma is uniform (D-35's "before";
 * tr_controller.mrac_span, where it exists: -DBENCH_HAVE_SPAN) */
static int g_path_general = 0;

static void bench_params(tr_params* p) {
  static const double kp[6] = {4.0, 7.0, 5.5, 35.0, 20.0, 60.0};
  static const double kd[6] = {2.2, 2.0, 3.0, 9.0, 4.5, 10.0};
  int i;
  memset(p, 0, sizeof *p); /* P, r_C, theta_bar, theta0 stay zero */
  p->Lx = 0.2, p->Ly = 0.25, p->Lz = 0.05, p->k = 1.5e-5, p->kT = 0.016;
  p->m = 2.0, p->g = 9.81;
  p->I[0] = 0.0208, p->I[4] = 0.0468, p->I[8] = 0.0303;
  p->J[0] = 1e-6, p->J[1] = 3e-5, p->J[2] = 3e-5;
  for (i = 0; i < 6; ++i) p->KP[7 * i] = kp[i], p->KD[7 * i] = kd[i];
  for (i = 0; i < 12; ++i) p->Q1[13 * i] = 1.0, p->M[13 * i] = 1.0;
  for (i = 0; i < 39; ++i) p->gamma[i] = 2.0;
  p->h_max = 185.5, p->sigma = 1e-5, p->p = 1.0, p->kappa = 1e-3, p->dt = 1.0 / 150.0;
  p->T_max = 15.0, p->alpha_max = BENCH_PI / 2.0, p->theta_max = 80.0 * BENCH_PI / 180.0;
  p->phi_filter_hz = 10.0;
  p->law = TR_LAW_MRAC, p->alloc = TR_ALLOC_INDEPENDENT;
#ifdef BENCH_HAVE_ADAPT
  p->adapt = g_adapt_full ? TR_ADAPT_FULL : TR_ADAPT_BLOCKS;
#endif
}

static double now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static int cmp_double(const void* a, const void* b) {
  const double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}

/* q-quantile (0..1) of a sorted array. */
static double quantile(const double* sorted, int n, double q) {
  const int i = (int)(q * (n - 1) + 0.5);
  return sorted[i < 0 ? 0 : (i >= n ? n - 1 : i)];
}

static volatile double g_sink; /* keeps every command observable */

static bench_sample* g_seq;
static tr_controller g_init; /* the controller right after tr_controller_init */

static void setup(int n) {
  tr_params p;
  int k, bad;
  bench_params(&p);
  bad = tr_controller_init(&g_init, &p);
  if (bad) {
    fprintf(stderr, "tr_controller_init: invalid field '%s'\n", tr_controller_field_name(bad));
    exit(2);
  }
#ifdef BENCH_HAVE_SPAN
  if (g_path_general) g_init.mrac_span = 0;
#endif
  g_seq = (bench_sample*)malloc(sizeof(bench_sample) * (size_t)n);
  if (!g_seq) exit(3);
  for (k = 0; k < n; ++k) bench_sample_at(k, p.dt, &g_seq[k]);
}

/* n steps from init; returns a checksum of the commands, ORs the status bits into *status_or
 * and counts steps with a nonzero status. */
static double run_steps(tr_controller* c, int n, int* status_or, int* n_flagged) {
  tr_cmd cmd;
  double sum = 0.0;
  int k;
  for (k = 0; k < n; ++k) {
    const int32_t st = tr_controller_step(c, g_seq[k].t, &g_seq[k].meas, &g_seq[k].ref, &cmd);
    sum += cmd.T[0] + cmd.T[1] + cmd.T[2] + cmd.T[3] + cmd.alpha[0] + cmd.alpha[3];
    *status_or |= st;
    *n_flagged += st != 0;
  }
  return sum;
}

static void print_stats(const char* mode, int n, int batches, double* per_step) {
  qsort(per_step, (size_t)batches, sizeof(double), cmp_double);
  printf("{\"mode\": \"%s\", \"n_steps\": %d, \"batches\": %d, \"median_ns\": %.2f, \"min_ns\": %.2f, "
         "\"p10_ns\": %.2f, \"p90_ns\": %.2f, \"max_ns\": %.2f",
         mode, n, batches, quantile(per_step, batches, 0.5), per_step[0], quantile(per_step, batches, 0.1),
         quantile(per_step, batches, 0.9), per_step[batches - 1]);
}

static int mode_time(int n, int batches) {
  static tr_controller c;
  double* per_step = (double*)malloc(sizeof(double) * (size_t)batches);
  int b, status_or = 0, n_flagged = 0;
  if (!per_step) return 3;
  for (b = 0; b < 5; ++b) { /* warm-up */
    int so = 0, nf = 0;
    c = g_init;
    g_sink = run_steps(&c, n, &so, &nf);
  }
  for (b = 0; b < batches; ++b) {
    double t0, t1;
    int so = 0, nf = 0;
    c = g_init;
    t0 = now_ns();
    g_sink = run_steps(&c, n, &so, &nf);
    t1 = now_ns();
    per_step[b] = (t1 - t0) / n;
    status_or |= so;
    n_flagged = nf;
  }
  print_stats("time", n, batches, per_step);
  printf(", \"status_or\": %d, \"flagged_steps_per_batch\": %d, \"checksum\": %.17g}\n", status_or, n_flagged,
         (double)g_sink);
  free(per_step);
  return 0;
}

static int mode_count(int n) {
  static tr_controller c;
  int so = 0, nf = 0;
  c = g_init;
  g_sink = run_steps(&c, n, &so, &nf);
  printf("{\"mode\": \"count\", \"n_steps\": %d, \"status_or\": %d, \"flagged_steps\": %d, \"checksum\": %.17g}\n", n,
         so, nf, (double)g_sink);
  return 0;
}

static void print_vec(const char* name, const double* x, int n) {
  int i;
  printf("\"%s\": [", name);
  for (i = 0; i < n; ++i) printf("%s%.17g", i ? ", " : "", x[i]);
  printf("]");
}

static void print_cmd(const char* name, const tr_cmd* cmd) {
  printf("\"%s\": {", name);
  print_vec("T", cmd->T, 4);
  printf(", ");
  print_vec("alpha", cmd->alpha, 4);
  printf(", ");
  print_vec("u", cmd->u, 5);
  printf(", ");
  print_vec("v", cmd->v, 6);
  printf(", \"phi_ref\": %.17g, \"h\": %.17g, \"V\": %.17g, \"dtheta_norm\": %.17g, \"status\": %d}", cmd->phi_ref,
         cmd->h, cmd->V, cmd->dtheta_norm, (int)cmd->status);
}

/* The command of sample 0, and of sample n - 1 after n steps from init. */
static int mode_first(int n) {
  static tr_controller c;
  tr_cmd cmd0, cmd;
  int k;
  c = g_init;
  for (k = 0; k < n; ++k) {
    tr_controller_step(&c, g_seq[k].t, &g_seq[k].meas, &g_seq[k].ref, &cmd);
    if (k == 0) cmd0 = cmd;
  }
  printf("{\"mode\": \"first\", \"n_steps\": %d, ", n);
  print_cmd("first", &cmd0);
  printf(", ");
  print_cmd("last", &cmd);
  printf(", ");
  print_vec("P_row0", g_init.par.P, 12);
  printf("}\n");
  return 0;
}

static void print_flat(const double* x, int n) {
  int i;
  for (i = 0; i < n; ++i) printf(", %.17g", x[i]);
}

/* One flat row per sample: t, q, qdot, alpha, alpha_dot, Omega, Omega_dot, r, r_dot, r_ddot,
 * theta, theta_dot, theta_ddot, psi, psi_dot, psi_ddot. */
static int mode_seq(int n) {
  int k;
  printf("{\"mode\": \"seq\", \"n_steps\": %d, \"samples\": [", n);
  for (k = 0; k < n; ++k) {
    const bench_sample* s = &g_seq[k];
    const double tail[6] = {s->ref.theta, s->ref.theta_dot, s->ref.theta_ddot,
                            s->ref.psi,   s->ref.psi_dot,   s->ref.psi_ddot};
    printf("%s[%.17g", k ? ", " : "", s->t);
    print_flat(s->meas.q, 6), print_flat(s->meas.qdot, 6), print_flat(s->meas.alpha, 4);
    print_flat(s->meas.alpha_dot, 4), print_flat(s->meas.Omega, 4), print_flat(s->meas.Omega_dot, 4);
    print_flat(s->ref.r, 3), print_flat(s->ref.r_dot, 3), print_flat(s->ref.r_ddot, 3), print_flat(tail, 6);
    printf("]");
  }
  printf("]}\n");
  return 0;
}

#ifndef BENCH_NO_PARTS
/* ---------------------------------------------------------------------------------------------
 * Isolated kernel timings: each public kernel of one step, called n times per batch over the
 * inputs the step would give it (rebuilt here from the sequence: phi_ref from the previous
 * sample's v, the filtered rates taken as 0, Theta_hat from the end of a run). The glue of
 * tr_controller_step (validation, filter, saturation, copies) is what remains of the total.
 * ------------------------------------------------------------------------------------------- */
typedef struct {
  double q_ref[6], qd_ref[6], qdd_ref[6], e[12], phi[39], w[6], a_hat[6], v[6], u[5], prop[24], T[4], alpha[4];
  double v_tran_prev[3];
} bench_inputs;

static bench_inputs* g_in;
static double g_theta_alt[TR_NTHETA];

/* beta (18) as tr_controller_step calls it: tr_beta_given of a_hat = Theta_bar^T Phi - w (D-36; a_hat
 * formed in build_inputs, as the step forms it in the pass of w, outside the kernel timed here) */
#define BENCH_BETA_NAME "tr_beta_given"
static void bench_beta(const bench_inputs* x, const tr_meas* m, double* out, double* wk) {
  const tr_params* p = &g_init.par;
  int iw[1];
  const double* arg[TR_BETA_GIVEN_SZ_ARG] = {m->q, m->qdot, x->q_ref, x->qd_ref, x->qdd_ref, x->a_hat, p->r_C,
                                             p->I, &p->m, &p->g, x->prop, p->J, p->KP, p->KD, &p->kappa};
  double* res[TR_BETA_GIVEN_SZ_RES] = {out};
  tr_beta_given(arg, res, iw, wk, 0);
}

/* tr_mrac_rk4_46 with its leading 'block' flag (D-19) when it has one: -DBENCH_RK4_BLOCK_ARG */
#ifdef BENCH_RK4_BLOCK_ARG
#define BENCH_RK4_46(...) tr_mrac_rk4_46(!g_adapt_full, __VA_ARGS__)
#else
#define BENCH_RK4_46(...) tr_mrac_rk4_46(__VA_ARGS__)
#endif

/* w (36) by the function tr_controller_step uses: step_bench.py defines BENCH_MRAC_ADAPTIVE_W
 * when tr_controller.c calls the structured tr_mrac_adaptive_w, else the CasADi tr_adaptive_w. */
#ifdef BENCH_MRAC_ADAPTIVE_W
#define BENCH_W_NAME "tr_mrac_adaptive_w"
static void bench_w(const tr_controller* c, const double* phi, double* w) {
  tr_mrac_adaptive_w(c->theta_hat, c->par.theta_bar, phi, w);
}
#else
#define BENCH_W_NAME "tr_adaptive_w"
static void bench_w(const tr_controller* c, const double* phi, double* w) {
  int iw[1];
  double wk[TR_ADAPTIVE_W_SZ_W + 1];
  const double* arg[3] = {c->theta_hat, c->par.theta_bar, phi};
  double* res[1] = {w};
  tr_adaptive_w(arg, res, iw, wk, 0);
}
#endif

static void build_inputs(int n, const tr_controller* c_end) {
  const tr_params* p = &g_init.par;
  int k, i;
  g_in = (bench_inputs*)calloc((size_t)n, sizeof(bench_inputs));
  if (!g_in) exit(3);
  for (k = 0; k < n; ++k) {
    bench_inputs* x = &g_in[k];
    const tr_meas* m = &g_seq[k].meas;
    const tr_ref* r = &g_seq[k].ref;
    int iw[1];
    double wk[TR_WORK], phi_ref = 0.0;
    if (k == 0) x->v_tran_prev[2] = p->m * p->g;
    else memcpy(x->v_tran_prev, g_in[k - 1].v, sizeof x->v_tran_prev);
    {
      const double* arg[4] = {x->v_tran_prev, &r->theta, &r->psi, &p->kappa};
      double* res[1] = {&phi_ref};
      tr_phi_ref(arg, res, iw, wk, 0);
    }
    for (i = 0; i < 3; ++i) x->q_ref[i] = r->r[i], x->qd_ref[i] = r->r_dot[i], x->qdd_ref[i] = r->r_ddot[i];
    x->q_ref[3] = phi_ref, x->q_ref[4] = r->theta, x->q_ref[5] = r->psi;
    x->qd_ref[4] = r->theta_dot, x->qd_ref[5] = r->psi_dot, x->qdd_ref[4] = r->theta_ddot, x->qdd_ref[5] = r->psi_ddot;
    for (i = 0; i < 6; ++i) x->e[i] = m->q[i] - x->q_ref[i], x->e[6 + i] = m->qdot[i] - x->qd_ref[i];
    for (i = 0; i < 4; ++i) {
      x->prop[6 * i + 0] = m->alpha[i], x->prop[6 * i + 1] = m->alpha_dot[i];
      x->prop[6 * i + 3] = m->Omega[i], x->prop[6 * i + 4] = m->Omega_dot[i];
    }
    {
      const double* arg[4] = {m->q, m->qdot, &p->m, &p->g};
      double* res[1] = {x->phi};
      tr_regressor(arg, res, iw, wk, 0);
    }
    bench_w(c_end, x->phi, x->w);
    for (i = 0; i < 6; ++i) {
      int j;
      x->a_hat[i] = -x->w[i];
      for (j = 0; j < TR_NPHI; ++j) x->a_hat[i] += p->theta_bar[j + TR_NPHI * i] * x->phi[j];
    }
    bench_beta(x, m, x->v, wk);
    {
      const double* arg[2] = {x->v, x->q_ref};
      double* res[1] = {x->u};
      tr_control_input(arg, res, iw, wk, 0);
    }
    {
      const double* arg[5] = {x->u, &p->Lx, &p->Ly, &p->Lz, &p->kT};
      double* res[2] = {x->T, x->alpha};
      tr_allocate_independent(arg, res, iw, wk, 0);
    }
  }
}

enum { P_PHI_REF, P_REGRESSOR, P_ADAPTIVE_W, P_BETA, P_CONTROL_INPUT, P_ALLOCATE, P_ALLOC_MATRIX_TRIG,
       P_INVARIANTS, P_RK4_46, P_GAIN_WEIGHT, P_N };
static const char* const part_names[P_N] = {
    "tr_phi_ref", "tr_regressor", BENCH_W_NAME, BENCH_BETA_NAME, "tr_control_input", "tr_allocate_independent",
    "tr_allocation_matrix + 4 cos/sin (unrealized check)", "tr_mrac_step_invariants", "tr_mrac_rk4_46",
    "h, V at the sample (234-term sum) + end-state check"};

static double time_part(int part, int n, const tr_controller* c_end) {
  const tr_params* p = &g_init.par;
  int iw[1];
  double wk[TR_WORK], acc = 0.0, t0, t1;
  int k;
  t0 = now_ns();
  for (k = 0; k < n; ++k) {
    const bench_inputs* x = &g_in[k];
    const tr_meas* m = &g_seq[k].meas;
    const tr_ref* r = &g_seq[k].ref;
    switch (part) {
      case P_PHI_REF: {
        double out;
        const double* arg[4] = {x->v_tran_prev, &r->theta, &r->psi, &p->kappa};
        double* res[1] = {&out};
        tr_phi_ref(arg, res, iw, wk, 0);
        acc += out;
      } break;
      case P_REGRESSOR: {
        double out[39];
        const double* arg[4] = {m->q, m->qdot, &p->m, &p->g};
        double* res[1] = {out};
        tr_regressor(arg, res, iw, wk, 0);
        acc += out[38];
      } break;
      case P_ADAPTIVE_W: {
        double out[6];
        bench_w(c_end, x->phi, out);
        acc += out[5];
      } break;
      case P_BETA: {
        double out[6];
        bench_beta(x, m, out, wk);
        acc += out[5];
      } break;
      case P_CONTROL_INPUT: {
        double out[5];
        const double* arg[2] = {x->v, x->q_ref};
        double* res[1] = {out};
        tr_control_input(arg, res, iw, wk, 0);
        acc += out[4];
      } break;
      case P_ALLOCATE: {
        double T[4], al[4];
        const double* arg[5] = {x->u, &p->Lx, &p->Ly, &p->Lz, &p->kT};
        double* res[2] = {T, al};
        tr_allocate_independent(arg, res, iw, wk, 0);
        acc += T[0] + al[0];
      } break;
      case P_ALLOC_MATRIX_TRIG: {
        double Q[40], QA[20];
        const double* arg[4] = {&p->Lx, &p->Ly, &p->Lz, &p->kT};
        double* res[1] = {Q};
        int i, row;
        tr_allocation_matrix(arg, res, iw, wk, 0);
        for (i = 0; i < 4; ++i) {
          const double ca = cos(x->alpha[i]), sa = sin(x->alpha[i]);
          for (row = 0; row < 5; ++row) QA[row + 5 * i] = ca * Q[row + 5 * (2 * i)] + sa * Q[row + 5 * (2 * i + 1)];
        }
        for (i = 0; i < 20; ++i) acc += QA[i] * x->T[i % 4];
      } break;
      case P_INVARIANTS: {
        tr_mrac_invariants iv;
        tr_mrac_step_invariants(x->e, g_init.par.P, g_init.par.M, p->sigma, p->p, &iv);
        acc += iv.ePe + iv.c;
      } break;
      case P_RK4_46: {
        tr_mrac_invariants iv;
        tr_mrac_work wkm;
        double next[TR_NTHETA], s_end;
        tr_mrac_step_invariants(x->e, g_init.par.P, g_init.par.M, p->sigma, p->p, &iv);
        /* from the gain weight kept with Theta_hat (s_theta), as tr_controller_step calls it */
        acc += BENCH_RK4_46(c_end->theta_hat, c_end->s_theta, x->phi, c_end->par.theta_bar, p->gamma, c_end->inv_gamma,
                            p->h_max, &iv, p->dt, next, &s_end, &wkm);
        acc += next[233];
      } break;
      case P_GAIN_WEIGHT: {
        double s = 0.0;
        int i;
        for (i = 0; i < TR_NTHETA; ++i) { /* h, V at the sample */
          const double d = c_end->theta_hat[i] - c_end->par.theta_bar[i];
          s += d * d / p->gamma[i % 39];
        }
        for (i = 0; i < TR_NTHETA; ++i) { /* the end-state check of tr_advance_mrac */
          const double d = g_theta_alt[i] - c_end->par.theta_bar[i];
          s += d * d / p->gamma[i % 39];
        }
        acc += s + x->e[k % 12];
      } break;
      default:
        break;
    }
  }
  t1 = now_ns();
  g_sink = acc;
  return (t1 - t0) / n;
}

static int mode_parts(int n, int batches) {
  static tr_controller c;
  double* per = (double*)malloc(sizeof(double) * (size_t)batches);
  double med[P_N];
  int part, b, i, so = 0, nf = 0;
  if (!per) return 3;
  c = g_init;
  (void)run_steps(&c, n, &so, &nf); /* Theta_hat after n steps: a realistic, nonzero state */
  for (i = 0; i < TR_NTHETA; ++i) g_theta_alt[i] = 1.001 * c.theta_hat[i];
  build_inputs(n, &c);
  for (part = 0; part < P_N; ++part) {
    (void)time_part(part, n, &c); /* warm-up */
    for (b = 0; b < batches; ++b) per[b] = time_part(part, n, &c);
    qsort(per, (size_t)batches, sizeof(double), cmp_double);
    med[part] = quantile(per, batches, 0.5);
  }
  med[P_RK4_46] -= med[P_INVARIANTS]; /* the RK4 part recomputes the invariants it needs */
  printf("{\"mode\": \"parts\", \"n_steps\": %d, \"batches\": %d, \"parts\": [", n, batches);
  for (part = 0; part < P_N; ++part)
    printf("%s{\"name\": \"%s\", \"median_ns\": %.2f}", part ? ", " : "", part_names[part], med[part]);
  printf("]}\n");
  free(per);
  return 0;
}
#else
static int mode_parts(int n, int batches) { /* built without the isolated timings */
  printf("{\"mode\": \"parts\", \"n_steps\": %d, \"batches\": %d, \"parts\": []}\n", n, batches);
  return 0;
}
#endif /* BENCH_NO_PARTS */

static int usage(const char* prog) {
  fprintf(stderr, "usage: %s [--adapt=full|blocks] [--path=span|general] time|count|parts|first|seq [n_steps (1..%d) [batches]]\n",
          prog, MAX_STEPS);
  return 1;
}

int main(int argc, char** argv) {
  const char* mode;
  int n, batches;
  while (argc > 1 && !strncmp(argv[1], "--", 2)) {
    if (!strncmp(argv[1], "--adapt=", 8)) {
      g_adapt_full = !strcmp(argv[1] + 8, "full");
      if (!g_adapt_full && strcmp(argv[1] + 8, "blocks")) return usage(argv[0]);
#ifndef BENCH_HAVE_ADAPT
      if (!g_adapt_full) return usage(argv[0]); /* this tr_params has no adapt field: always the full 39 x 6 */
#endif
    } else if (!strncmp(argv[1], "--path=", 7)) {
      g_path_general = !strcmp(argv[1] + 7, "general");
      if (!g_path_general && strcmp(argv[1] + 7, "span")) return usage(argv[0]);
#ifndef BENCH_HAVE_SPAN
      if (g_path_general) return usage(argv[0]); /* no span path: every step is the general one */
#endif
    } else {
      return usage(argv[0]);
    }
    argv++, argc--;
  }
  mode = argc > 1 ? argv[1] : "time";
  n = argc > 2 ? atoi(argv[2]) : 1000;
  batches = argc > 3 ? atoi(argv[3]) : 300;
  if (n < 1 || n > MAX_STEPS || batches < 1) return usage(argv[0]);
  setup(n);
  if (!strcmp(mode, "time")) return mode_time(n, batches);
  if (!strcmp(mode, "count")) return mode_count(n);
  if (!strcmp(mode, "parts")) return mode_parts(n, batches);
  if (!strcmp(mode, "first")) return mode_first(n);
  if (!strcmp(mode, "seq")) return mode_seq(n);
  fprintf(stderr, "unknown mode '%s'\n", mode);
  return 1;
}
