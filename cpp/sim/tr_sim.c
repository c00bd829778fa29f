/*
 * tr_sim.c - the flight simulation (see tr_sim.h and docs/simulation.md).
 *
 * One control period: sensors sample the plant (with the mocap ring buffer giving
 * the delayed position), tr_controller_step computes the command, the motors' PWM
 * map and the servos' goal quantization turn it into actuator set-points, and the
 * plant integrates `substeps` RK4 steps holding them. The log row of the period is
 * written at its start (the state the controller saw, the command it gave).
 */
#include "tr_sim.h"

#include <math.h>
#include <string.h>

#include "tr_dims.h"
#include "tr_plant_dynamics.h"

static const double kSpin[4] = {-1.0, 1.0, -1.0, 1.0}; /* spin signs s_i (docs/conventions.md) */
static const double kThrustFloor = 1e-3;               /* N, below it the spin-up torque is not modelled */
static const double kCartVeps = 0.01;                  /* m/s, regularizes sign(v) of rolling resistance */

/* ------------------------------------------------------------------ random numbers */

/* splitmix64: a full-period 64-bit generator; deterministic for a seed. */
static uint64_t next_u64(uint64_t* x) {
  uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/* Uniform in (0, 1). */
static double uniform01(tr_sim* s) { return ((double)(next_u64(&s->rng) >> 11) + 0.5) * (1.0 / 9007199254740992.0); }

/* Standard normal by Box-Muller (the second value kept for the next call). */
static double gauss(tr_sim* s) {
  double r, a;
  if (s->has_spare) {
    s->has_spare = 0;
    return s->gauss_spare;
  }
  r = sqrt(-2.0 * log(uniform01(s)));
  a = 6.283185307179586 * uniform01(s);
  s->gauss_spare = r * sin(a);
  s->has_spare = 1;
  return r * cos(a);
}

/* ------------------------------------------------------------------ small math */

static double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

static double quantize(double x, double step) { return step > 0.0 ? step * floor(x / step + 0.5) : x; }

/* R(q) = Rz(psi) Ry(theta) Rx(phi), body to inertial, row-major. */
static void rotation(const double* q, double R[9]) {
  const double cf = cos(q[3]), sf = sin(q[3]), ct = cos(q[4]), st = sin(q[4]), cp = cos(q[5]), sp = sin(q[5]);
  R[0] = cp * ct, R[1] = cp * st * sf - sp * cf, R[2] = cp * st * cf + sp * sf;
  R[3] = sp * ct, R[4] = sp * st * sf + cp * cf, R[5] = sp * st * cf - cp * sf;
  R[6] = -st, R[7] = ct * sf, R[8] = ct * cf;
}

/* Euler rates [phi', theta', psi'] = Gamma(q) omega of (1). */
static void euler_rates(const double* q, const double* w, double out[3]) {
  const double sf = sin(q[3]), cf = cos(q[3]), ct = cos(q[4]), tt = tan(q[4]);
  out[0] = w[0] + sf * tt * w[1] + cf * tt * w[2];
  out[1] = cf * w[1] - sf * w[2];
  out[2] = (sf * w[1] + cf * w[2]) / ct;
}

/* omega = Gamma(q)^-1 [phi', theta', psi']. */
static void body_rates(const double* q, const double* ed, double w[3]) {
  const double sf = sin(q[3]), cf = cos(q[3]), st = sin(q[4]), ct = cos(q[4]);
  w[0] = ed[0] - st * ed[2];
  w[1] = cf * ed[1] + sf * ct * ed[2];
  w[2] = -sf * ed[1] + cf * ct * ed[2];
}

static void mat_vec(const double R[9], const double* x, double* y) {
  int i;
  for (i = 0; i < 3; ++i) y[i] = R[3 * i] * x[0] + R[3 * i + 1] * x[1] + R[3 * i + 2] * x[2];
}

static void cross(const double* a, const double* b, double* c) {
  c[0] = a[1] * b[2] - a[2] * b[1], c[1] = a[2] * b[0] - a[0] * b[2], c[2] = a[0] * b[1] - a[1] * b[0];
}

/* Solve the symmetric positive definite 6x6 system A x = b by Cholesky (A column-major, overwritten). */
static int solve_spd6(double* A, double* b) {
  int i, j, k;
  for (j = 0; j < 6; ++j) {
    double d = A[j + 6 * j];
    for (k = 0; k < j; ++k) d -= A[j + 6 * k] * A[j + 6 * k];
    if (!(d > 0.0)) return -1;
    d = sqrt(d);
    A[j + 6 * j] = d;
    for (i = j + 1; i < 6; ++i) {
      double v = A[i + 6 * j];
      for (k = 0; k < j; ++k) v -= A[i + 6 * k] * A[j + 6 * k];
      A[i + 6 * j] = v / d;
    }
  }
  for (i = 0; i < 6; ++i) { /* L z = b */
    for (k = 0; k < i; ++k) b[i] -= A[i + 6 * k] * b[k];
    b[i] /= A[i + 6 * i];
  }
  for (i = 5; i >= 0; --i) { /* L^T x = z */
    for (k = i + 1; k < 6; ++k) b[i] -= A[k + 6 * i] * b[k];
    b[i] /= A[i + 6 * i];
  }
  return 0;
}

/* ------------------------------------------------------------------ the plant */

double tr_sim_rope(const tr_sim* s, const double* y, double n_out[3]) {
  const tr_sim_config* c = &s->cfg;
  double R[9], ra[3], w_x_r[3], v_att[3], p_att[3], d[3], dv[3], dist, rate, tension;
  int i;
  rotation(y + TR_SIM_Y_Q, R);
  mat_vec(R, c->rope_attach, ra);
  cross(y + TR_SIM_Y_U + 3, c->rope_attach, w_x_r);
  mat_vec(R, w_x_r, v_att);
  for (i = 0; i < 3; ++i) p_att[i] = y[TR_SIM_Y_Q + i] + ra[i], v_att[i] += y[TR_SIM_Y_U + i];
  d[0] = y[TR_SIM_Y_CART] - p_att[0], d[1] = y[TR_SIM_Y_CART + 1] - p_att[1], d[2] = c->hitch_height - p_att[2];
  dv[0] = y[TR_SIM_Y_CARTV] - v_att[0], dv[1] = y[TR_SIM_Y_CARTV + 1] - v_att[1], dv[2] = -v_att[2];
  dist = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  for (i = 0; i < 3; ++i) n_out[i] = dist > 0.0 ? d[i] / dist : 0.0;
  if (dist <= c->rope_length) return 0.0; /* slack: a rope cannot push */
  rate = n_out[0] * dv[0] + n_out[1] * dv[1] + n_out[2] * dv[2];
  tension = c->rope_k * (dist - c->rope_length) + c->rope_c * rate;
  return tension > 0.0 ? tension : 0.0; /* unilateral also while the damper would push */
}

/* Servo loop: critically damped second order towards the goal, rate-limited. */
static double servo_accel(const tr_sim_config* c, double alpha, double rate, double goal) {
  const double acc = c->servo_wn * c->servo_wn * (goal - alpha) - 2.0 * c->servo_wn * rate;
  if ((rate >= c->servo_rate_max && acc > 0.0) || (rate <= -c->servo_rate_max && acc < 0.0)) return 0.0;
  return acc;
}

/* dy/dt at y, holding the steady thrusts T_ss and the servo goals. Returns 0, or -1 if the mass
 * matrix is not positive definite (a non-finite state). */
static int derivatives(tr_sim* s, const double* y, double* dy) {
  const tr_sim_config* c = &s->cfg;
  double prop[24], T[4], F_ext[3], n[3], M[36], F[6], w[TR_PLANT_DYNAMICS_SZ_W], tension, normal, speed;
  const double* arg[TR_PLANT_DYNAMICS_SZ_ARG];
  double* res[TR_PLANT_DYNAMICS_SZ_RES];
  int i;
  for (i = 0; i < 4; ++i) {
    const double Ti = y[TR_SIM_Y_T + i] > 0.0 ? y[TR_SIM_Y_T + i] : 0.0;
    const double Tdot = (s->T_ss[i] - y[TR_SIM_Y_T + i]) / c->motor_tau;
    const double rate = clamp(y[TR_SIM_Y_ALPHAD + i], -c->servo_rate_max, c->servo_rate_max);
    double* p = prop + 6 * i; /* column i of prop (6, 4), column-major */
    p[0] = y[TR_SIM_Y_ALPHA + i];
    p[1] = rate;
    p[2] = servo_accel(c, p[0], rate, s->goal[i]);
    p[3] = y[TR_SIM_Y_OMEGA + i];
    p[4] = kSpin[i] * sqrt(Ti / c->k);                  /* (27): T = k Omega_dot^2 */
    /* d/dt of the above (the spin-up torque); below kThrustFloor the motor idles and the
       derivative of sqrt(T) is not followed into its singularity at T = 0 */
    p[5] = Ti > kThrustFloor ? kSpin[i] * Tdot / (2.0 * sqrt(c->k * Ti)) : 0.0;
    T[i] = Ti;
    dy[TR_SIM_Y_T + i] = Tdot;
    dy[TR_SIM_Y_ALPHA + i] = rate;
    dy[TR_SIM_Y_ALPHAD + i] = p[2];
    dy[TR_SIM_Y_OMEGA + i] = p[4];
  }
  tension = tr_sim_rope(s, y, n);
  for (i = 0; i < 3; ++i) F_ext[i] = tension * n[i];

  arg[TR_PLANT_DYNAMICS_IN_q] = y + TR_SIM_Y_Q, arg[TR_PLANT_DYNAMICS_IN_u] = y + TR_SIM_Y_U;
  arg[TR_PLANT_DYNAMICS_IN_m_f] = &c->m_f, arg[TR_PLANT_DYNAMICS_IN_r_f] = c->r_f;
  arg[TR_PLANT_DYNAMICS_IN_I_f] = c->I_f, arg[TR_PLANT_DYNAMICS_IN_m_p] = &c->m_p;
  arg[TR_PLANT_DYNAMICS_IN_J] = c->J, arg[TR_PLANT_DYNAMICS_IN_Lx] = &c->Lx;
  arg[TR_PLANT_DYNAMICS_IN_Ly] = &c->Ly, arg[TR_PLANT_DYNAMICS_IN_Lz] = &c->Lz;
  arg[TR_PLANT_DYNAMICS_IN_kT] = &c->kT, arg[TR_PLANT_DYNAMICS_IN_g] = &c->g;
  arg[TR_PLANT_DYNAMICS_IN_prop] = prop, arg[TR_PLANT_DYNAMICS_IN_T] = T;
  arg[TR_PLANT_DYNAMICS_IN_F_ext] = F_ext, arg[TR_PLANT_DYNAMICS_IN_r_ext] = c->rope_attach;
  res[TR_PLANT_DYNAMICS_OUT_M_k] = M, res[TR_PLANT_DYNAMICS_OUT_F_k] = F;
  tr_plant_dynamics(arg, res, 0, w, 0);
  if (solve_spd6(M, F) != 0) return -1;
  for (i = 0; i < 3; ++i) dy[TR_SIM_Y_Q + i] = y[TR_SIM_Y_U + i];
  euler_rates(y + TR_SIM_Y_Q, y + TR_SIM_Y_U + 3, dy + TR_SIM_Y_Q + 3);
  for (i = 0; i < 6; ++i) dy[TR_SIM_Y_U + i] = F[i];

  /* the cart: the rope pulls it along -n; the ground carries what the rope does not lift */
  normal = c->cart_mass * c->g + tension * n[2];
  if (normal < 0.0) normal = 0.0;
  speed = sqrt(y[TR_SIM_Y_CARTV] * y[TR_SIM_Y_CARTV] + y[TR_SIM_Y_CARTV + 1] * y[TR_SIM_Y_CARTV + 1] +
               kCartVeps * kCartVeps);
  for (i = 0; i < 2; ++i) {
    dy[TR_SIM_Y_CART + i] = y[TR_SIM_Y_CARTV + i];
    dy[TR_SIM_Y_CARTV + i] = (-tension * n[i] - c->c_rr * normal * y[TR_SIM_Y_CARTV + i] / speed) / c->cart_mass;
  }
  return 0;
}

/* One classic RK4 step of length h; the servo rates are clipped to their limit afterwards. */
static int rk4(tr_sim* s, double h) {
  double k1[TR_SIM_NY], k2[TR_SIM_NY], k3[TR_SIM_NY], k4[TR_SIM_NY], tmp[TR_SIM_NY];
  int i;
  if (derivatives(s, s->y, k1)) return -1;
  for (i = 0; i < TR_SIM_NY; ++i) tmp[i] = s->y[i] + 0.5 * h * k1[i];
  if (derivatives(s, tmp, k2)) return -1;
  for (i = 0; i < TR_SIM_NY; ++i) tmp[i] = s->y[i] + 0.5 * h * k2[i];
  if (derivatives(s, tmp, k3)) return -1;
  for (i = 0; i < TR_SIM_NY; ++i) tmp[i] = s->y[i] + h * k3[i];
  if (derivatives(s, tmp, k4)) return -1;
  for (i = 0; i < TR_SIM_NY; ++i) s->y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
  for (i = 0; i < 4; ++i)
    s->y[TR_SIM_Y_ALPHAD + i] = clamp(s->y[TR_SIM_Y_ALPHAD + i], -s->cfg.servo_rate_max, s->cfg.servo_rate_max);
  return 0;
}

/* ------------------------------------------------------------------ sensors */

/* Take every mocap sample due by the plant time. */
static void sample_mocap(tr_sim* s) {
  while (s->next_mocap <= s->t + 1e-12) {
    const int32_t slot = s->ring_n % TR_SIM_MOCAP_RING;
    int i;
    s->ring_t[slot] = s->next_mocap;
    for (i = 0; i < 3; ++i) s->ring_p[slot][i] = s->y[TR_SIM_Y_Q + i] + s->cfg.pos_noise * gauss(s);
    ++s->ring_n;
    s->next_mocap = s->cfg.mocap_period * (double)s->ring_n;
  }
}

/* The newest sample that has arrived by time t (index into the ring), or -1. */
static int32_t arrived(const tr_sim* s, double t) {
  int32_t j;
  for (j = s->ring_n - 1; j >= 0 && j > s->ring_n - TR_SIM_MOCAP_RING; --j)
    if (s->ring_t[j % TR_SIM_MOCAP_RING] + s->cfg.delay <= t + 1e-12) return j;
  return -1;
}

/* The measurement the controller sees at the current time. */
static void measure(tr_sim* s, tr_meas* m) {
  const tr_sim_config* c = &s->cfg;
  const int32_t j = arrived(s, s->t);
  double w[3];
  int i;
  for (i = 0; i < 3; ++i) {
    if (j >= 1) {
      const double* p1 = s->ring_p[j % TR_SIM_MOCAP_RING];
      const double* p0 = s->ring_p[(j - 1) % TR_SIM_MOCAP_RING];
      m->q[i] = p1[i];
      m->qdot[i] = (p1[i] - p0[i]) / (s->ring_t[j % TR_SIM_MOCAP_RING] - s->ring_t[(j - 1) % TR_SIM_MOCAP_RING]);
    } else { /* before two samples have arrived: the start pose at rest */
      m->q[i] = c->q0[i], m->qdot[i] = c->qdot0[i];
    }
    m->q[3 + i] = s->y[TR_SIM_Y_Q + 3 + i] + c->att_noise * gauss(s);
    w[i] = s->y[TR_SIM_Y_U + 3 + i] + c->rate_noise * gauss(s);
  }
  euler_rates(m->q, w, m->qdot + 3);
  for (i = 0; i < 4; ++i) {
    const double fb = quantize(s->y[TR_SIM_Y_ALPHA + i], c->servo_resolution);
    m->alpha[i] = fb;
    m->alpha_dot[i] = s->step ? (fb - s->fb_prev[i]) / s->dt : 0.0;
    s->fb_prev[i] = fb;
    m->Omega[i] = 0.0; /* blade angles are not measured */
    /* the spin rate an ESC's RPM telemetry reports: the motor's realized rate. (Taking it from
       the last thrust command instead closes a loop inside the controller: its Omega_ddot by
       first differences feeds the spin-up torque J_z Omega_ddot of (5) straight back into u,
       decision D-24.) */
    m->Omega_dot[i] = kSpin[i] * sqrt((s->y[TR_SIM_Y_T + i] > 0.0 ? s->y[TR_SIM_Y_T + i] : 0.0) / c->k);
  }
}

/* ------------------------------------------------------------------ actuators */

/* The motor's steady thrust for a command: the autopilot's linear thrust-to-PWM map at hover
 * against the quadratic PWM-to-thrust curve of the motor (Section VI), or ideal. */
static double steady_thrust(const tr_sim_config* c, double T_cmd) {
  if (c->pwm_quadratic) {
    const double s_h = sqrt(c->hover_fraction), T_h = c->hover_fraction * c->T_max;
    const double pwm = clamp(s_h + (T_cmd - T_h) / (2.0 * c->T_max * s_h), 0.0, 1.0);
    return c->T_max * pwm * pwm;
  }
  return clamp(T_cmd, 0.0, c->T_max);
}

static void apply_command(tr_sim* s, const double T_cmd[4], const double alpha_cmd[4]) {
  const tr_sim_config* c = &s->cfg;
  int i;
  for (i = 0; i < 4; ++i) {
    s->T_cmd[i] = T_cmd[i], s->alpha_cmd[i] = alpha_cmd[i];
    s->T_ss[i] = steady_thrust(c, T_cmd[i]);
    s->goal[i] = clamp(quantize(alpha_cmd[i], c->servo_resolution) + c->servo_offset[i], -c->servo_limit,
                       c->servo_limit);
  }
}

/* Integrate one control period; sample the mocap at the plant steps. */
static int advance_period(tr_sim* s) {
  const double h = s->dt / (double)s->cfg.substeps;
  int32_t k;
  for (k = 0; k < s->cfg.substeps; ++k) {
    if (rk4(s, h)) return -1;
    s->t = s->dt * (double)s->step + h * (double)(k + 1);
    sample_mocap(s);
  }
  return 0;
}

/* ------------------------------------------------------------------ logging */

/* Total thrust force (N, inertial) of thrusts T along tilts alpha, through the attitude R. */
static void thrust_force(const double R[9], const double* T, const double* alpha, double F[3]) {
  double body[3] = {0.0, 0.0, 0.0};
  int i;
  for (i = 0; i < 4; ++i) body[0] += T[i] * sin(alpha[i]), body[2] += T[i] * cos(alpha[i]);
  mat_vec(R, body, F);
}

static void log_row(const tr_sim* s, const tr_ref* ref, const tr_cmd* cmd, double* row) {
  double R[9], n[3];
  int i;
  row[TR_SIM_C_T] = s->t;
  for (i = 0; i < 6; ++i) row[TR_SIM_C_Q + i] = s->y[TR_SIM_Y_Q + i];
  for (i = 0; i < 3; ++i) row[TR_SIM_C_QDOT + i] = s->y[TR_SIM_Y_U + i];
  euler_rates(s->y + TR_SIM_Y_Q, s->y + TR_SIM_Y_U + 3, row + TR_SIM_C_QDOT + 3);
  for (i = 0; i < 3; ++i) row[TR_SIM_C_QREF + i] = ref->r[i];
  row[TR_SIM_C_QREF + 3] = cmd->phi_ref, row[TR_SIM_C_QREF + 4] = ref->theta, row[TR_SIM_C_QREF + 5] = ref->psi;
  for (i = 0; i < 12; ++i) row[TR_SIM_C_E + i] = cmd->e[i];
  row[TR_SIM_C_H] = cmd->h, row[TR_SIM_C_V] = cmd->V, row[TR_SIM_C_DTHETA] = cmd->dtheta_norm;
  for (i = 0; i < 5; ++i) row[TR_SIM_C_U + i] = cmd->u[i];
  for (i = 0; i < 4; ++i) {
    row[TR_SIM_C_TCMD + i] = cmd->T[i], row[TR_SIM_C_ACMD + i] = cmd->alpha[i];
    row[TR_SIM_C_TREAL + i] = s->y[TR_SIM_Y_T + i], row[TR_SIM_C_ALPHA + i] = s->y[TR_SIM_Y_ALPHA + i];
  }
  rotation(s->y + TR_SIM_Y_Q, R);
  thrust_force(R, cmd->T, cmd->alpha, row + TR_SIM_C_FCMD);
  thrust_force(R, s->y + TR_SIM_Y_T, s->y + TR_SIM_Y_ALPHA, row + TR_SIM_C_F);
  row[TR_SIM_C_TENSION] = tr_sim_rope(s, s->y, n);
  row[TR_SIM_C_CART] = s->y[TR_SIM_Y_CART], row[TR_SIM_C_CART + 1] = s->y[TR_SIM_Y_CART + 1];
  row[TR_SIM_C_STATUS] = (double)cmd->status;
}

/* A crash or divergence ends the run (the log keeps every row up to it). */
static int32_t check_failure(const tr_sim* s) {
  int i;
  for (i = 0; i < TR_SIM_NY; ++i)
    if (!isfinite(s->y[i])) return TR_SIM_DIVERGED;
  if (s->y[TR_SIM_Y_Q + 2] <= 0.0) return TR_SIM_GROUND;
  if (fabs(s->y[TR_SIM_Y_Q + 3]) > 1.4 || fabs(s->y[TR_SIM_Y_Q + 4]) > 1.4) return TR_SIM_ATTITUDE; /* 80 deg */
  for (i = 0; i < 3; ++i)
    if (fabs(s->y[TR_SIM_Y_Q + i] - s->cfg.q0[i]) > 50.0 || fabs(s->y[TR_SIM_Y_U + i]) > 50.0) return TR_SIM_DIVERGED;
  return TR_SIM_RUNNING;
}

/* ------------------------------------------------------------------ API */

static const char* check_config(const tr_sim_config* c) {
  if (!(c->m_f > 0.0) || !(c->m_p > 0.0)) return "vehicle masses must be > 0";
  if (!(c->k > 0.0) || !(c->T_max > 0.0) || !(c->motor_tau > 0.0)) return "motor constants must be > 0";
  if (c->pwm_quadratic && !(c->hover_fraction > 0.0 && c->hover_fraction < 1.0))
    return "hover_fraction must be in (0, 1)";
  if (!(c->servo_rate_max > 0.0) || !(c->servo_wn > 0.0) || !(c->servo_limit > 0.0)) return "servo constants must be > 0";
  if (!(c->rope_length > 0.0) || !(c->rope_k > 0.0) || !(c->rope_c >= 0.0)) return "rope constants out of range";
  if (!(c->cart_mass > 0.0) || !(c->c_rr >= 0.0)) return "cart constants out of range";
  if (!(c->mocap_period > 0.0) || !(c->delay >= 0.0)) return "sensor timing out of range";
  if (c->delay / c->mocap_period > (double)TR_SIM_MAX_DELAY_PERIODS) return "delay_s too long for the mocap buffer";
  if (c->substeps < 1) return "substeps must be >= 1";
  return 0;
}

int tr_sim_init(tr_sim* s, const tr_sim_config* cfg, const tr_params* par, const double* ref, int32_t n_ref,
                int* ctrl_code, const char** message) {
  int i;
  const char* bad = check_config(cfg);
  memset(s, 0, sizeof *s);
  *ctrl_code = 0;
  *message = bad;
  if (bad) return -1;
  *ctrl_code = tr_controller_init(&s->ctrl, par);
  if (*ctrl_code) return -2;
  s->cfg = *cfg;
  s->ref = ref, s->n_ref = n_ref;
  s->dt = par->dt;
  s->rng = cfg->seed;
  s->controller_on = 1;
  for (i = 0; i < 6; ++i) s->y[TR_SIM_Y_Q + i] = cfg->q0[i];
  for (i = 0; i < 3; ++i) s->y[TR_SIM_Y_U + i] = cfg->qdot0[i];
  body_rates(cfg->q0, cfg->qdot0 + 3, s->y + TR_SIM_Y_U + 3);
  s->y[TR_SIM_Y_CART] = cfg->cart_p0[0], s->y[TR_SIM_Y_CART + 1] = cfg->cart_p0[1];
  /* start in trim: each motor at a quarter of the weight, servos at rest at zero */
  {
    double T0[4], a0[4];
    for (i = 0; i < 4; ++i) T0[i] = (cfg->m_f + 4.0 * cfg->m_p) * cfg->g / 4.0, a0[i] = 0.0;
    apply_command(s, T0, a0);
    for (i = 0; i < 4; ++i) s->y[TR_SIM_Y_T + i] = s->T_ss[i];
  }
  sample_mocap(s);
  return 0;
}

int32_t tr_sim_run(tr_sim* s, int32_t n, double* log) {
  int32_t rows = 0;
  while (rows < n && s->step < s->n_ref && s->failure == TR_SIM_RUNNING) {
    const double* r = s->ref + 15 * s->step;
    tr_ref ref;
    tr_meas meas;
    tr_cmd cmd;
    int i;
    for (i = 0; i < 3; ++i) ref.r[i] = r[i], ref.r_dot[i] = r[3 + i], ref.r_ddot[i] = r[6 + i];
    ref.theta = r[9], ref.theta_dot = r[10], ref.theta_ddot = r[11];
    ref.psi = r[12], ref.psi_dot = r[13], ref.psi_ddot = r[14];
    measure(s, &meas);
    tr_controller_step(&s->ctrl, s->t, &meas, &ref, &cmd);
    log_row(s, &ref, &cmd, log + (size_t)TR_SIM_NCOL * (size_t)rows);
    ++rows;
    apply_command(s, cmd.T, cmd.alpha);
    if (advance_period(s)) {
      s->failure = TR_SIM_DIVERGED;
      break;
    }
    ++s->step;
    s->failure = check_failure(s);
  }
  return rows;
}

void tr_sim_hold(tr_sim* s, const double T_ss[4], const double goal[4], int32_t n) {
  const double h = s->dt / (double)s->cfg.substeps;
  int32_t k;
  int i;
  for (i = 0; i < 4; ++i) s->T_ss[i] = T_ss[i], s->goal[i] = goal[i];
  for (k = 0; k < n; ++k) {
    if (rk4(s, h)) {
      s->failure = TR_SIM_DIVERGED;
      return;
    }
    s->t += h;
  }
}

void tr_sim_set_state(tr_sim* s, const double y[TR_SIM_NY]) { memcpy(s->y, y, sizeof s->y); }
