/*
 * tr_sim.h - the flight simulation of docs/simulation.md: a plant that is not the
 * controller's model, flown by tr_controller_step.
 *
 *   true vehicle: Kane's-method rigid body (generated/tr_plant_dynamics.c, derive/plant.py)
 *   motors: PWM map (quadratic, autopilot linear around hover) + first-order lag, saturation
 *   servos: AX-12A-like (quantized goal, per-servo offset, 2nd-order loop, rate limit)
 *   rope: massless, unilateral spring-damper; cart: planar, rolling resistance
 *   sensors: delayed, noisy motion capture with first-difference velocity; noisy attitude
 *            and rates; quantized tilt feedback with first-difference rates
 *
 * Host-only C99 in double precision (the simulator is not flight code). The plant
 * integrates with classic RK4 at a fixed step (substeps per control period); the
 * controller's command is held over the period. Units SI, angles rad, frames as in
 * docs/conventions.md; matrices row-major.
 */
#ifndef TR_SIM_H
#define TR_SIM_H

#include <stdint.h>

#include "tr_controller.h"

#ifdef TR_REAL_FLOAT
#error "tr_sim is built in double precision only"
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* Plant state vector y (integrated by RK4), offsets. */
enum {
  TR_SIM_Y_Q = 0,       /* q (6): position of A (m, inertial), roll pitch yaw (rad) */
  TR_SIM_Y_U = 6,       /* u (6): v_A (m/s, inertial), omega (rad/s, body) */
  TR_SIM_Y_T = 12,      /* realized thrusts (4), N */
  TR_SIM_Y_ALPHA = 16,  /* tilts (4), rad */
  TR_SIM_Y_ALPHAD = 20, /* tilt rates (4), rad/s */
  TR_SIM_Y_OMEGA = 24,  /* blade angles (4), rad (unwrapped) */
  TR_SIM_Y_CART = 28,   /* cart hitch position X, Y (2), m */
  TR_SIM_Y_CARTV = 30,  /* cart velocity (2), m/s */
  TR_SIM_NY = 32
};

/* Everything the plant, actuators and sensors need (the scenario's keys, in SI). */
typedef struct {
  /* true vehicle: frame (without the propellers) and propellers, Kane's model */
  double m_f, r_f[3], I_f[9];   /* kg, m (body, from A), kg m^2 central, body axes */
  double m_p, J[3];             /* kg, kg m^2: each spinning group, propeller frame */
  double Lx, Ly, Lz, k, kT, g;  /* m, N s^2, m, m/s^2 */
  /* motors */
  double T_max;                 /* N, per propeller */
  double motor_tau;             /* s, first-order lag (> 0) */
  int32_t pwm_quadratic;        /* 1: quadratic PWM, autopilot's map linear at hover; 0: ideal */
  double hover_fraction;        /* share of T_max the autopilot assumes at hover */
  /* servos */
  double servo_rate_max;        /* rad/s */
  double servo_wn;              /* rad/s, natural frequency, critically damped */
  double servo_offset[4];       /* rad, fixed per servo */
  double servo_resolution;      /* rad, goal and feedback quantization (0: none) */
  double servo_limit;           /* rad, |goal| <= limit */
  /* rope and cart */
  double rope_length, rope_k, rope_c; /* m, N/m, N s/m */
  double rope_attach[3];        /* m, body, from A */
  double cart_mass, cart_p0[2], hitch_height, c_rr; /* kg, m, m, - */
  /* sensors */
  double mocap_period;          /* s */
  double pos_noise;             /* m, standard deviation */
  double delay;                 /* s, mocap transmission delay */
  double att_noise, rate_noise; /* rad, rad/s, standard deviations */
  /* timing and start */
  int32_t substeps;             /* plant RK4 steps per control period (>= 1) */
  uint64_t seed;
  double q0[6], qdot0[6];       /* initial pose and [v_A; Euler rates] */
} tr_sim_config;

/* Why a run stopped (tr_sim.failure). */
enum { TR_SIM_RUNNING = 0, TR_SIM_GROUND = 1, TR_SIM_DIVERGED = 2, TR_SIM_ATTITUDE = 3 };

/* Columns of one log row (docs/simulation.md), in order. */
enum {
  TR_SIM_C_T = 0, TR_SIM_C_Q = 1, TR_SIM_C_QDOT = 7, TR_SIM_C_QREF = 13, TR_SIM_C_E = 19,
  TR_SIM_C_H = 31, TR_SIM_C_V = 32, TR_SIM_C_DTHETA = 33, TR_SIM_C_U = 34, TR_SIM_C_TCMD = 39,
  TR_SIM_C_ACMD = 43, TR_SIM_C_TREAL = 47, TR_SIM_C_ALPHA = 51, TR_SIM_C_FCMD = 55, TR_SIM_C_F = 58,
  TR_SIM_C_TENSION = 61, TR_SIM_C_CART = 62, TR_SIM_C_STATUS = 64, TR_SIM_NCOL = 65
};

#define TR_SIM_MOCAP_RING 64    /* mocap samples kept for the delay */
/* The longest mocap delay, in mocap periods, the ring holds: the delayed sample, the one
   after it for the interpolation and the newest need 3 slots beyond delay / period. */
#define TR_SIM_MAX_DELAY_PERIODS (TR_SIM_MOCAP_RING - 3)
/* Control steps one run may hold: the step counter and the reference length are int32. */
#define TR_SIM_MAX_STEPS INT32_MAX

typedef struct {
  tr_sim_config cfg;
  tr_controller ctrl;
  const double* ref;            /* (n_ref, 15) row-major: r, r_dot, r_ddot, theta.., psi.. per step */
  int32_t n_ref;
  int32_t step;                 /* control steps done */
  double t;                     /* s, plant time */
  double dt;                    /* s, control period */
  double y[TR_SIM_NY];
  double T_ss[4];               /* N, motor steady-state thrust of the held command */
  double goal[4];               /* rad, servo goals of the held command */
  double T_cmd[4], alpha_cmd[4];
  double fb_prev[4];            /* previous tilt feedback (rad) for the first difference */
  double ring_t[TR_SIM_MOCAP_RING], ring_p[TR_SIM_MOCAP_RING][3];
  int32_t ring_n;               /* samples taken so far */
  double next_mocap;            /* s, time of the next mocap sample */
  uint64_t rng;
  double gauss_spare;
  int32_t has_spare;
  int32_t failure;              /* TR_SIM_* */
  int32_t controller_on;        /* 0: tr_sim_hold drives the actuators (tests) */
} tr_sim;

/* 0 ok; else a negative code: -1 config invalid (the message names the field), -2 controller
 * parameters invalid (then *ctrl_code is tr_controller_init's code). ref must outlive sim. */
int tr_sim_init(tr_sim* s, const tr_sim_config* cfg, const tr_params* par, const double* ref, int32_t n_ref,
                int* ctrl_code, const char** message);

/* Run up to n control steps, one log row (TR_SIM_NCOL doubles) each into log; returns the rows
 * written (fewer when the reference ends or the vehicle crashes: see s->failure). */
int32_t tr_sim_run(tr_sim* s, int32_t n, double* log);

/* Hold a fixed actuator command (steady thrusts N, servo goals rad) for n plant steps without the
 * controller: the plant alone, for tests of its physics. */
void tr_sim_hold(tr_sim* s, const double T_ss[4], const double goal[4], int32_t n);

/* Overwrite the plant state (layout TR_SIM_Y_*), e.g. for tests of the physics. */
void tr_sim_set_state(tr_sim* s, const double y[TR_SIM_NY]);

/* Rope tension (N) and its unit direction from the attachment towards the hitch at state y. */
double tr_sim_rope(const tr_sim* s, const double* y, double n_out[3]);

#ifdef __cplusplus
}
#endif

#endif /* TR_SIM_H */
