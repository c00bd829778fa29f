/* ========================================================================
 * GENERATED FILE - DO NOT EDIT BY HAND.
 * Template:    derive/codegen/templates/tr_dims.h.jinja
 * Inputs:      derivation sha256 55357d3e78bab3bd over derive/allocation.py,
 *              derive/codegen/casadi_c.py, derive/codegen/generate.py,
 *              derive/codegen/render_interface.py, derive/codegen/sympy_to_casadi.py,
 *              derive/codegen/templates/_box.jinja, derive/control.py, derive/dynamics.py,
 *              derive/kinematics.py, derive/mrac.py, derive/operators.py, derive/plant.py,
 *              derive/propellers.py, derive/regressor.py, derive/symbols.py; every manifest entry;
 *              sympy 1.14.0, casadi 3.8.2, jinja2 3.1.6
 * Regenerate:  make derive
 * ======================================================================== */
/* The dimensions of derive/symbols.py, and the sizes and argument slots of every generated
 * kernel (TR_<KERNEL>_IN_<arg>, with the argument names of docs/kernels.md, case kept). A caller
 * owns all memory: arg[TR_<K>_SZ_ARG], res[TR_<K>_SZ_RES], iw[TR_<K>_SZ_IW], w[TR_<K>_SZ_W]
 * (CasADi's sz_* of the function; each kernel's header spells them tr_<k>_SZ_* too, as aliases). */
#ifndef TR_DIMS_H
#define TR_DIMS_H

#define TR_NQ 6
#define TR_NE 12
#define TR_NU 5
#define TR_NPROP 4
#define TR_NPROP_STATE 6
#define TR_NPHI 39
#define TR_NPHI_TRAN 9
#define TR_NTHETA_COLS 6
#define TR_NTHETA 234

/* tr_rotation: R(q), body to inertial */
#define TR_ROTATION_SZ_ARG 1
#define TR_ROTATION_SZ_RES 1
#define TR_ROTATION_SZ_IW 0
#define TR_ROTATION_SZ_W 9
#define TR_ROTATION_IN_q 0
#define TR_ROTATION_IN_q_NUMEL 6
#define TR_ROTATION_OUT_R 0
#define TR_ROTATION_OUT_R_NUMEL 9

/* tr_euler_rates_matrix: Gamma(q) */
#define TR_EULER_RATES_MATRIX_SZ_ARG 1
#define TR_EULER_RATES_MATRIX_SZ_RES 1
#define TR_EULER_RATES_MATRIX_SZ_IW 0
#define TR_EULER_RATES_MATRIX_SZ_W 5
#define TR_EULER_RATES_MATRIX_IN_q 0
#define TR_EULER_RATES_MATRIX_IN_q_NUMEL 6
#define TR_EULER_RATES_MATRIX_OUT_Gamma 0
#define TR_EULER_RATES_MATRIX_OUT_Gamma_NUMEL 9

/* tr_euler_rates_matrix_dot: dGamma/dt */
#define TR_EULER_RATES_MATRIX_DOT_SZ_ARG 2
#define TR_EULER_RATES_MATRIX_DOT_SZ_RES 1
#define TR_EULER_RATES_MATRIX_DOT_SZ_IW 0
#define TR_EULER_RATES_MATRIX_DOT_SZ_W 11
#define TR_EULER_RATES_MATRIX_DOT_IN_q 0
#define TR_EULER_RATES_MATRIX_DOT_IN_q_NUMEL 6
#define TR_EULER_RATES_MATRIX_DOT_IN_qdot 1
#define TR_EULER_RATES_MATRIX_DOT_IN_qdot_NUMEL 6
#define TR_EULER_RATES_MATRIX_DOT_OUT_Gamma_dot 0
#define TR_EULER_RATES_MATRIX_DOT_OUT_Gamma_dot_NUMEL 9

/* tr_body_rates: omega = Gamma^-1 qdot[3:6], rad/s, J */
#define TR_BODY_RATES_SZ_ARG 2
#define TR_BODY_RATES_SZ_RES 1
#define TR_BODY_RATES_SZ_IW 0
#define TR_BODY_RATES_SZ_W 7
#define TR_BODY_RATES_IN_q 0
#define TR_BODY_RATES_IN_q_NUMEL 6
#define TR_BODY_RATES_IN_qdot 1
#define TR_BODY_RATES_IN_qdot_NUMEL 6
#define TR_BODY_RATES_OUT_omega 0
#define TR_BODY_RATES_OUT_omega_NUMEL 3

/* tr_mass_matrix: generalized mass matrix */
#define TR_MASS_MATRIX_SZ_ARG 4
#define TR_MASS_MATRIX_SZ_RES 1
#define TR_MASS_MATRIX_SZ_IW 0
#define TR_MASS_MATRIX_SZ_W 19
#define TR_MASS_MATRIX_IN_q 0
#define TR_MASS_MATRIX_IN_q_NUMEL 6
#define TR_MASS_MATRIX_IN_r_C 1
#define TR_MASS_MATRIX_IN_r_C_NUMEL 3
#define TR_MASS_MATRIX_IN_I 2
#define TR_MASS_MATRIX_IN_I_NUMEL 9
#define TR_MASS_MATRIX_IN_m 3
#define TR_MASS_MATRIX_IN_m_NUMEL 1
#define TR_MASS_MATRIX_OUT_M 0
#define TR_MASS_MATRIX_OUT_M_NUMEL 36

/* tr_vehicle_inertia: mass, centre of mass and inertia about A of frame + propellers */
#define TR_VEHICLE_INERTIA_SZ_ARG 10
#define TR_VEHICLE_INERTIA_SZ_RES 3
#define TR_VEHICLE_INERTIA_SZ_IW 0
#define TR_VEHICLE_INERTIA_SZ_W 75
#define TR_VEHICLE_INERTIA_IN_alpha 0
#define TR_VEHICLE_INERTIA_IN_alpha_NUMEL 4
#define TR_VEHICLE_INERTIA_IN_Omega 1
#define TR_VEHICLE_INERTIA_IN_Omega_NUMEL 4
#define TR_VEHICLE_INERTIA_IN_m_f 2
#define TR_VEHICLE_INERTIA_IN_m_f_NUMEL 1
#define TR_VEHICLE_INERTIA_IN_r_f 3
#define TR_VEHICLE_INERTIA_IN_r_f_NUMEL 3
#define TR_VEHICLE_INERTIA_IN_I_f 4
#define TR_VEHICLE_INERTIA_IN_I_f_NUMEL 9
#define TR_VEHICLE_INERTIA_IN_m_p 5
#define TR_VEHICLE_INERTIA_IN_m_p_NUMEL 1
#define TR_VEHICLE_INERTIA_IN_J 6
#define TR_VEHICLE_INERTIA_IN_J_NUMEL 3
#define TR_VEHICLE_INERTIA_IN_Lx 7
#define TR_VEHICLE_INERTIA_IN_Lx_NUMEL 1
#define TR_VEHICLE_INERTIA_IN_Ly 8
#define TR_VEHICLE_INERTIA_IN_Ly_NUMEL 1
#define TR_VEHICLE_INERTIA_IN_Lz 9
#define TR_VEHICLE_INERTIA_IN_Lz_NUMEL 1
#define TR_VEHICLE_INERTIA_OUT_m 0
#define TR_VEHICLE_INERTIA_OUT_m_NUMEL 1
#define TR_VEHICLE_INERTIA_OUT_r_C 1
#define TR_VEHICLE_INERTIA_OUT_r_C_NUMEL 3
#define TR_VEHICLE_INERTIA_OUT_I 2
#define TR_VEHICLE_INERTIA_OUT_I_NUMEL 9

/* tr_rotor_terms: propeller terms of (5): counter-torque, tilt-rotor gyroscopic, gyroscopic, I_dot omega */
#define TR_ROTOR_TERMS_SZ_ARG 4
#define TR_ROTOR_TERMS_SZ_RES 1
#define TR_ROTOR_TERMS_SZ_IW 0
#define TR_ROTOR_TERMS_SZ_W 119
#define TR_ROTOR_TERMS_IN_q 0
#define TR_ROTOR_TERMS_IN_q_NUMEL 6
#define TR_ROTOR_TERMS_IN_qdot 1
#define TR_ROTOR_TERMS_IN_qdot_NUMEL 6
#define TR_ROTOR_TERMS_IN_prop 2
#define TR_ROTOR_TERMS_IN_prop_NUMEL 24
#define TR_ROTOR_TERMS_IN_J 3
#define TR_ROTOR_TERMS_IN_J_NUMEL 3
#define TR_ROTOR_TERMS_OUT_terms 0
#define TR_ROTOR_TERMS_OUT_terms_NUMEL 12

/* tr_dynamics_forces: [f_dyn,tran; f_dyn,rot] */
#define TR_DYNAMICS_FORCES_SZ_ARG 8
#define TR_DYNAMICS_FORCES_SZ_RES 1
#define TR_DYNAMICS_FORCES_SZ_IW 0
#define TR_DYNAMICS_FORCES_SZ_W 126
#define TR_DYNAMICS_FORCES_IN_q 0
#define TR_DYNAMICS_FORCES_IN_q_NUMEL 6
#define TR_DYNAMICS_FORCES_IN_qdot 1
#define TR_DYNAMICS_FORCES_IN_qdot_NUMEL 6
#define TR_DYNAMICS_FORCES_IN_r_C 2
#define TR_DYNAMICS_FORCES_IN_r_C_NUMEL 3
#define TR_DYNAMICS_FORCES_IN_I 3
#define TR_DYNAMICS_FORCES_IN_I_NUMEL 9
#define TR_DYNAMICS_FORCES_IN_m 4
#define TR_DYNAMICS_FORCES_IN_m_NUMEL 1
#define TR_DYNAMICS_FORCES_IN_g 5
#define TR_DYNAMICS_FORCES_IN_g_NUMEL 1
#define TR_DYNAMICS_FORCES_IN_prop 6
#define TR_DYNAMICS_FORCES_IN_prop_NUMEL 24
#define TR_DYNAMICS_FORCES_IN_J 7
#define TR_DYNAMICS_FORCES_IN_J_NUMEL 3
#define TR_DYNAMICS_FORCES_OUT_f 0
#define TR_DYNAMICS_FORCES_OUT_f_NUMEL 6

/* tr_input_matrix: G(q) */
#define TR_INPUT_MATRIX_SZ_ARG 1
#define TR_INPUT_MATRIX_SZ_RES 1
#define TR_INPUT_MATRIX_SZ_IW 0
#define TR_INPUT_MATRIX_SZ_W 9
#define TR_INPUT_MATRIX_IN_q 0
#define TR_INPUT_MATRIX_IN_q_NUMEL 6
#define TR_INPUT_MATRIX_OUT_G 0
#define TR_INPUT_MATRIX_OUT_G_NUMEL 30

/* tr_regressor: regressor Phi */
#define TR_REGRESSOR_SZ_ARG 4
#define TR_REGRESSOR_SZ_RES 1
#define TR_REGRESSOR_SZ_IW 0
#define TR_REGRESSOR_SZ_W 22
#define TR_REGRESSOR_IN_q 0
#define TR_REGRESSOR_IN_q_NUMEL 6
#define TR_REGRESSOR_IN_qdot 1
#define TR_REGRESSOR_IN_qdot_NUMEL 6
#define TR_REGRESSOR_IN_m 2
#define TR_REGRESSOR_IN_m_NUMEL 1
#define TR_REGRESSOR_IN_g 3
#define TR_REGRESSOR_IN_g_NUMEL 1
#define TR_REGRESSOR_OUT_Phi 0
#define TR_REGRESSOR_OUT_Phi_NUMEL 39

/* tr_theta: parameter matrix Theta */
#define TR_THETA_SZ_ARG 2
#define TR_THETA_SZ_RES 1
#define TR_THETA_SZ_IW 0
#define TR_THETA_SZ_W 14
#define TR_THETA_IN_r_C 0
#define TR_THETA_IN_r_C_NUMEL 3
#define TR_THETA_IN_I 1
#define TR_THETA_IN_I_NUMEL 9
#define TR_THETA_OUT_Theta 0
#define TR_THETA_OUT_Theta_NUMEL 234

/* tr_phi_ref: reference roll angle */
#define TR_PHI_REF_SZ_ARG 4
#define TR_PHI_REF_SZ_RES 1
#define TR_PHI_REF_SZ_IW 0
#define TR_PHI_REF_SZ_W 9
#define TR_PHI_REF_IN_v_tran 0
#define TR_PHI_REF_IN_v_tran_NUMEL 3
#define TR_PHI_REF_IN_theta_ref 1
#define TR_PHI_REF_IN_theta_ref_NUMEL 1
#define TR_PHI_REF_IN_psi_ref 2
#define TR_PHI_REF_IN_psi_ref_NUMEL 1
#define TR_PHI_REF_IN_kappa 3
#define TR_PHI_REF_IN_kappa_NUMEL 1
#define TR_PHI_REF_OUT_phi_ref 0
#define TR_PHI_REF_OUT_phi_ref_NUMEL 1

/* tr_beta: feedback-linearizing law */
#define TR_BETA_SZ_ARG 22
#define TR_BETA_SZ_RES 2
#define TR_BETA_SZ_IW 0
#define TR_BETA_SZ_W 476
#define TR_BETA_IN_q 0
#define TR_BETA_IN_q_NUMEL 6
#define TR_BETA_IN_qdot 1
#define TR_BETA_IN_qdot_NUMEL 6
#define TR_BETA_IN_q_ref 2
#define TR_BETA_IN_q_ref_NUMEL 6
#define TR_BETA_IN_qdot_ref 3
#define TR_BETA_IN_qdot_ref_NUMEL 6
#define TR_BETA_IN_qddot_ref 4
#define TR_BETA_IN_qddot_ref_NUMEL 6
#define TR_BETA_IN_w 5
#define TR_BETA_IN_w_NUMEL 6
#define TR_BETA_IN_theta_bar 6
#define TR_BETA_IN_theta_bar_NUMEL 234
#define TR_BETA_IN_r_C 7
#define TR_BETA_IN_r_C_NUMEL 3
#define TR_BETA_IN_I 8
#define TR_BETA_IN_I_NUMEL 9
#define TR_BETA_IN_m 9
#define TR_BETA_IN_m_NUMEL 1
#define TR_BETA_IN_g 10
#define TR_BETA_IN_g_NUMEL 1
#define TR_BETA_IN_prop 11
#define TR_BETA_IN_prop_NUMEL 24
#define TR_BETA_IN_J 12
#define TR_BETA_IN_J_NUMEL 3
#define TR_BETA_IN_KP 13
#define TR_BETA_IN_KP_NUMEL 36
#define TR_BETA_IN_KD 14
#define TR_BETA_IN_KD_NUMEL 36
#define TR_BETA_IN_kappa 15
#define TR_BETA_IN_kappa_NUMEL 1
#define TR_BETA_OUT_v 0
#define TR_BETA_OUT_v_NUMEL 6

/* tr_beta_given: feedback-linearizing law given a_hat = Theta_bar^T Phi - w */
#define TR_BETA_GIVEN_SZ_ARG 18
#define TR_BETA_GIVEN_SZ_RES 2
#define TR_BETA_GIVEN_SZ_IW 0
#define TR_BETA_GIVEN_SZ_W 107
#define TR_BETA_GIVEN_IN_q 0
#define TR_BETA_GIVEN_IN_q_NUMEL 6
#define TR_BETA_GIVEN_IN_qdot 1
#define TR_BETA_GIVEN_IN_qdot_NUMEL 6
#define TR_BETA_GIVEN_IN_q_ref 2
#define TR_BETA_GIVEN_IN_q_ref_NUMEL 6
#define TR_BETA_GIVEN_IN_qdot_ref 3
#define TR_BETA_GIVEN_IN_qdot_ref_NUMEL 6
#define TR_BETA_GIVEN_IN_qddot_ref 4
#define TR_BETA_GIVEN_IN_qddot_ref_NUMEL 6
#define TR_BETA_GIVEN_IN_a_hat 5
#define TR_BETA_GIVEN_IN_a_hat_NUMEL 6
#define TR_BETA_GIVEN_IN_r_C 6
#define TR_BETA_GIVEN_IN_r_C_NUMEL 3
#define TR_BETA_GIVEN_IN_I 7
#define TR_BETA_GIVEN_IN_I_NUMEL 9
#define TR_BETA_GIVEN_IN_m 8
#define TR_BETA_GIVEN_IN_m_NUMEL 1
#define TR_BETA_GIVEN_IN_g 9
#define TR_BETA_GIVEN_IN_g_NUMEL 1
#define TR_BETA_GIVEN_IN_prop 10
#define TR_BETA_GIVEN_IN_prop_NUMEL 24
#define TR_BETA_GIVEN_IN_J 11
#define TR_BETA_GIVEN_IN_J_NUMEL 3
#define TR_BETA_GIVEN_IN_KP 12
#define TR_BETA_GIVEN_IN_KP_NUMEL 36
#define TR_BETA_GIVEN_IN_KD 13
#define TR_BETA_GIVEN_IN_KD_NUMEL 36
#define TR_BETA_GIVEN_IN_kappa 14
#define TR_BETA_GIVEN_IN_kappa_NUMEL 1
#define TR_BETA_GIVEN_OUT_v 0
#define TR_BETA_GIVEN_OUT_v_NUMEL 6

/* tr_control_input: u from v */
#define TR_CONTROL_INPUT_SZ_ARG 2
#define TR_CONTROL_INPUT_SZ_RES 1
#define TR_CONTROL_INPUT_SZ_IW 0
#define TR_CONTROL_INPUT_SZ_W 11
#define TR_CONTROL_INPUT_IN_v 0
#define TR_CONTROL_INPUT_IN_v_NUMEL 6
#define TR_CONTROL_INPUT_IN_q_ref 1
#define TR_CONTROL_INPUT_IN_q_ref_NUMEL 6
#define TR_CONTROL_INPUT_OUT_u 0
#define TR_CONTROL_INPUT_OUT_u_NUMEL 5

/* tr_allocation_matrix: Q from geometry */
#define TR_ALLOCATION_MATRIX_SZ_ARG 4
#define TR_ALLOCATION_MATRIX_SZ_RES 1
#define TR_ALLOCATION_MATRIX_SZ_IW 0
#define TR_ALLOCATION_MATRIX_SZ_W 9
#define TR_ALLOCATION_MATRIX_IN_Lx 0
#define TR_ALLOCATION_MATRIX_IN_Lx_NUMEL 1
#define TR_ALLOCATION_MATRIX_IN_Ly 1
#define TR_ALLOCATION_MATRIX_IN_Ly_NUMEL 1
#define TR_ALLOCATION_MATRIX_IN_Lz 2
#define TR_ALLOCATION_MATRIX_IN_Lz_NUMEL 1
#define TR_ALLOCATION_MATRIX_IN_kT 3
#define TR_ALLOCATION_MATRIX_IN_kT_NUMEL 1
#define TR_ALLOCATION_MATRIX_OUT_Q 0
#define TR_ALLOCATION_MATRIX_OUT_Q_NUMEL 40

/* tr_allocate_independent: Theorem 4.2 */
#define TR_ALLOCATE_INDEPENDENT_SZ_ARG 5
#define TR_ALLOCATE_INDEPENDENT_SZ_RES 2
#define TR_ALLOCATE_INDEPENDENT_SZ_IW 0
#define TR_ALLOCATE_INDEPENDENT_SZ_W 21
#define TR_ALLOCATE_INDEPENDENT_IN_u 0
#define TR_ALLOCATE_INDEPENDENT_IN_u_NUMEL 5
#define TR_ALLOCATE_INDEPENDENT_IN_Lx 1
#define TR_ALLOCATE_INDEPENDENT_IN_Lx_NUMEL 1
#define TR_ALLOCATE_INDEPENDENT_IN_Ly 2
#define TR_ALLOCATE_INDEPENDENT_IN_Ly_NUMEL 1
#define TR_ALLOCATE_INDEPENDENT_IN_Lz 3
#define TR_ALLOCATE_INDEPENDENT_IN_Lz_NUMEL 1
#define TR_ALLOCATE_INDEPENDENT_IN_kT 4
#define TR_ALLOCATE_INDEPENDENT_IN_kT_NUMEL 1
#define TR_ALLOCATE_INDEPENDENT_OUT_T 0
#define TR_ALLOCATE_INDEPENDENT_OUT_T_NUMEL 4
#define TR_ALLOCATE_INDEPENDENT_OUT_alpha 1
#define TR_ALLOCATE_INDEPENDENT_OUT_alpha_NUMEL 4

/* tr_allocate_equal: Theorem 4.3 */
#define TR_ALLOCATE_EQUAL_SZ_ARG 5
#define TR_ALLOCATE_EQUAL_SZ_RES 2
#define TR_ALLOCATE_EQUAL_SZ_IW 0
#define TR_ALLOCATE_EQUAL_SZ_W 19
#define TR_ALLOCATE_EQUAL_IN_u 0
#define TR_ALLOCATE_EQUAL_IN_u_NUMEL 5
#define TR_ALLOCATE_EQUAL_IN_Lx 1
#define TR_ALLOCATE_EQUAL_IN_Lx_NUMEL 1
#define TR_ALLOCATE_EQUAL_IN_Ly 2
#define TR_ALLOCATE_EQUAL_IN_Ly_NUMEL 1
#define TR_ALLOCATE_EQUAL_IN_Lz 3
#define TR_ALLOCATE_EQUAL_IN_Lz_NUMEL 1
#define TR_ALLOCATE_EQUAL_IN_kT 4
#define TR_ALLOCATE_EQUAL_IN_kT_NUMEL 1
#define TR_ALLOCATE_EQUAL_OUT_T 0
#define TR_ALLOCATE_EQUAL_OUT_T_NUMEL 4
#define TR_ALLOCATE_EQUAL_OUT_alpha 1
#define TR_ALLOCATE_EQUAL_OUT_alpha_NUMEL 4

/* tr_lyapunov_p: P for diagonal K_P, K_D, Q_1 */
#define TR_LYAPUNOV_P_SZ_ARG 3
#define TR_LYAPUNOV_P_SZ_RES 1
#define TR_LYAPUNOV_P_SZ_IW 0
#define TR_LYAPUNOV_P_SZ_W 23
#define TR_LYAPUNOV_P_IN_kp 0
#define TR_LYAPUNOV_P_IN_kp_NUMEL 6
#define TR_LYAPUNOV_P_IN_kd 1
#define TR_LYAPUNOV_P_IN_kd_NUMEL 6
#define TR_LYAPUNOV_P_IN_q1 2
#define TR_LYAPUNOV_P_IN_q1_NUMEL 12
#define TR_LYAPUNOV_P_OUT_P 0
#define TR_LYAPUNOV_P_OUT_P_NUMEL 144

/* tr_constraint_h: constraint function h */
#define TR_CONSTRAINT_H_SZ_ARG 5
#define TR_CONSTRAINT_H_SZ_RES 1
#define TR_CONSTRAINT_H_SZ_IW 0
#define TR_CONSTRAINT_H_SZ_W 15
#define TR_CONSTRAINT_H_IN_e 0
#define TR_CONSTRAINT_H_IN_e_NUMEL 12
#define TR_CONSTRAINT_H_IN_dtheta 1
#define TR_CONSTRAINT_H_IN_dtheta_NUMEL 234
#define TR_CONSTRAINT_H_IN_M 2
#define TR_CONSTRAINT_H_IN_M_NUMEL 144
#define TR_CONSTRAINT_H_IN_gamma 3
#define TR_CONSTRAINT_H_IN_gamma_NUMEL 39
#define TR_CONSTRAINT_H_IN_h_max 4
#define TR_CONSTRAINT_H_IN_h_max_NUMEL 1
#define TR_CONSTRAINT_H_OUT_h 0
#define TR_CONSTRAINT_H_OUT_h_NUMEL 1

/* tr_barrier_v: barrier Lyapunov function V */
#define TR_BARRIER_V_SZ_ARG 6
#define TR_BARRIER_V_SZ_RES 1
#define TR_BARRIER_V_SZ_IW 0
#define TR_BARRIER_V_SZ_W 250
#define TR_BARRIER_V_IN_e 0
#define TR_BARRIER_V_IN_e_NUMEL 12
#define TR_BARRIER_V_IN_dtheta 1
#define TR_BARRIER_V_IN_dtheta_NUMEL 234
#define TR_BARRIER_V_IN_P 2
#define TR_BARRIER_V_IN_P_NUMEL 144
#define TR_BARRIER_V_IN_M 3
#define TR_BARRIER_V_IN_M_NUMEL 144
#define TR_BARRIER_V_IN_gamma 4
#define TR_BARRIER_V_IN_gamma_NUMEL 39
#define TR_BARRIER_V_IN_h_max 5
#define TR_BARRIER_V_IN_h_max_NUMEL 1
#define TR_BARRIER_V_OUT_V 0
#define TR_BARRIER_V_OUT_V_NUMEL 1

/* tr_eta: eta = e^T [P + V M] B */
#define TR_ETA_SZ_ARG 6
#define TR_ETA_SZ_RES 1
#define TR_ETA_SZ_IW 0
#define TR_ETA_SZ_W 394
#define TR_ETA_IN_e 0
#define TR_ETA_IN_e_NUMEL 12
#define TR_ETA_IN_dtheta 1
#define TR_ETA_IN_dtheta_NUMEL 234
#define TR_ETA_IN_P 2
#define TR_ETA_IN_P_NUMEL 144
#define TR_ETA_IN_M 3
#define TR_ETA_IN_M_NUMEL 144
#define TR_ETA_IN_gamma 4
#define TR_ETA_IN_gamma_NUMEL 39
#define TR_ETA_IN_h_max 5
#define TR_ETA_IN_h_max_NUMEL 1
#define TR_ETA_OUT_eta 0
#define TR_ETA_OUT_eta_NUMEL 6

/* tr_adaptive_w: virtual input w */
#define TR_ADAPTIVE_W_SZ_ARG 3
#define TR_ADAPTIVE_W_SZ_RES 1
#define TR_ADAPTIVE_W_SZ_IW 0
#define TR_ADAPTIVE_W_SZ_W 42
#define TR_ADAPTIVE_W_IN_theta_hat 0
#define TR_ADAPTIVE_W_IN_theta_hat_NUMEL 234
#define TR_ADAPTIVE_W_IN_theta_bar 1
#define TR_ADAPTIVE_W_IN_theta_bar_NUMEL 234
#define TR_ADAPTIVE_W_IN_phi 2
#define TR_ADAPTIVE_W_IN_phi_NUMEL 39
#define TR_ADAPTIVE_W_OUT_w 0
#define TR_ADAPTIVE_W_OUT_w_NUMEL 6

/* tr_mrac_rhs: constrained robust MRAC right-hand side */
#define TR_MRAC_RHS_SZ_ARG 10
#define TR_MRAC_RHS_SZ_RES 1
#define TR_MRAC_RHS_SZ_IW 0
#define TR_MRAC_RHS_SZ_W 674
#define TR_MRAC_RHS_IN_theta_hat 0
#define TR_MRAC_RHS_IN_theta_hat_NUMEL 234
#define TR_MRAC_RHS_IN_e 1
#define TR_MRAC_RHS_IN_e_NUMEL 12
#define TR_MRAC_RHS_IN_phi 2
#define TR_MRAC_RHS_IN_phi_NUMEL 39
#define TR_MRAC_RHS_IN_theta_bar 3
#define TR_MRAC_RHS_IN_theta_bar_NUMEL 234
#define TR_MRAC_RHS_IN_P 4
#define TR_MRAC_RHS_IN_P_NUMEL 144
#define TR_MRAC_RHS_IN_M 5
#define TR_MRAC_RHS_IN_M_NUMEL 144
#define TR_MRAC_RHS_IN_gamma 6
#define TR_MRAC_RHS_IN_gamma_NUMEL 39
#define TR_MRAC_RHS_IN_h_max 7
#define TR_MRAC_RHS_IN_h_max_NUMEL 1
#define TR_MRAC_RHS_IN_sigma 8
#define TR_MRAC_RHS_IN_sigma_NUMEL 1
#define TR_MRAC_RHS_IN_p 9
#define TR_MRAC_RHS_IN_p_NUMEL 1
#define TR_MRAC_RHS_OUT_theta_hat_dot 0
#define TR_MRAC_RHS_OUT_theta_hat_dot_NUMEL 234

/* tr_emod_rhs: e-modification right-hand side */
#define TR_EMOD_RHS_SZ_ARG 6
#define TR_EMOD_RHS_SZ_RES 1
#define TR_EMOD_RHS_SZ_IW 0
#define TR_EMOD_RHS_SZ_W 87
#define TR_EMOD_RHS_IN_theta_hat 0
#define TR_EMOD_RHS_IN_theta_hat_NUMEL 234
#define TR_EMOD_RHS_IN_e 1
#define TR_EMOD_RHS_IN_e_NUMEL 12
#define TR_EMOD_RHS_IN_phi 2
#define TR_EMOD_RHS_IN_phi_NUMEL 39
#define TR_EMOD_RHS_IN_P 3
#define TR_EMOD_RHS_IN_P_NUMEL 144
#define TR_EMOD_RHS_IN_gamma 4
#define TR_EMOD_RHS_IN_gamma_NUMEL 39
#define TR_EMOD_RHS_IN_sigma 5
#define TR_EMOD_RHS_IN_sigma_NUMEL 1
#define TR_EMOD_RHS_OUT_theta_hat_dot 0
#define TR_EMOD_RHS_OUT_theta_hat_dot_NUMEL 234

/* tr_mrac_rk4: one RK4 step of (46); h_min over the stages */
#define TR_MRAC_RK4_SZ_ARG 11
#define TR_MRAC_RK4_SZ_RES 2
#define TR_MRAC_RK4_SZ_IW 0
#define TR_MRAC_RK4_SZ_W 1951
#define TR_MRAC_RK4_IN_theta_hat 0
#define TR_MRAC_RK4_IN_theta_hat_NUMEL 234
#define TR_MRAC_RK4_IN_e 1
#define TR_MRAC_RK4_IN_e_NUMEL 12
#define TR_MRAC_RK4_IN_phi 2
#define TR_MRAC_RK4_IN_phi_NUMEL 39
#define TR_MRAC_RK4_IN_theta_bar 3
#define TR_MRAC_RK4_IN_theta_bar_NUMEL 234
#define TR_MRAC_RK4_IN_P 4
#define TR_MRAC_RK4_IN_P_NUMEL 144
#define TR_MRAC_RK4_IN_M 5
#define TR_MRAC_RK4_IN_M_NUMEL 144
#define TR_MRAC_RK4_IN_gamma 6
#define TR_MRAC_RK4_IN_gamma_NUMEL 39
#define TR_MRAC_RK4_IN_h_max 7
#define TR_MRAC_RK4_IN_h_max_NUMEL 1
#define TR_MRAC_RK4_IN_sigma 8
#define TR_MRAC_RK4_IN_sigma_NUMEL 1
#define TR_MRAC_RK4_IN_p 9
#define TR_MRAC_RK4_IN_p_NUMEL 1
#define TR_MRAC_RK4_IN_dt 10
#define TR_MRAC_RK4_IN_dt_NUMEL 1
#define TR_MRAC_RK4_OUT_theta_hat_next 0
#define TR_MRAC_RK4_OUT_theta_hat_next_NUMEL 234
#define TR_MRAC_RK4_OUT_h_min 1
#define TR_MRAC_RK4_OUT_h_min_NUMEL 1

/* tr_emod_rk4: one RK4 step of (47) */
#define TR_EMOD_RK4_SZ_ARG 7
#define TR_EMOD_RK4_SZ_RES 1
#define TR_EMOD_RK4_SZ_IW 0
#define TR_EMOD_RK4_SZ_W 93
#define TR_EMOD_RK4_IN_theta_hat 0
#define TR_EMOD_RK4_IN_theta_hat_NUMEL 234
#define TR_EMOD_RK4_IN_e 1
#define TR_EMOD_RK4_IN_e_NUMEL 12
#define TR_EMOD_RK4_IN_phi 2
#define TR_EMOD_RK4_IN_phi_NUMEL 39
#define TR_EMOD_RK4_IN_P 3
#define TR_EMOD_RK4_IN_P_NUMEL 144
#define TR_EMOD_RK4_IN_gamma 4
#define TR_EMOD_RK4_IN_gamma_NUMEL 39
#define TR_EMOD_RK4_IN_sigma 5
#define TR_EMOD_RK4_IN_sigma_NUMEL 1
#define TR_EMOD_RK4_IN_dt 6
#define TR_EMOD_RK4_IN_dt_NUMEL 1
#define TR_EMOD_RK4_OUT_theta_hat_next 0
#define TR_EMOD_RK4_OUT_theta_hat_next_NUMEL 234

/* tr_plant_dynamics: plant: M_k u' = F_k of frame + 4 propellers + an external force (the rope) */
#define TR_PLANT_DYNAMICS_SZ_ARG 16
#define TR_PLANT_DYNAMICS_SZ_RES 2
#define TR_PLANT_DYNAMICS_SZ_IW 0
#define TR_PLANT_DYNAMICS_SZ_W 122
#define TR_PLANT_DYNAMICS_IN_q 0
#define TR_PLANT_DYNAMICS_IN_q_NUMEL 6
#define TR_PLANT_DYNAMICS_IN_u 1
#define TR_PLANT_DYNAMICS_IN_u_NUMEL 6
#define TR_PLANT_DYNAMICS_IN_m_f 2
#define TR_PLANT_DYNAMICS_IN_m_f_NUMEL 1
#define TR_PLANT_DYNAMICS_IN_r_f 3
#define TR_PLANT_DYNAMICS_IN_r_f_NUMEL 3
#define TR_PLANT_DYNAMICS_IN_I_f 4
#define TR_PLANT_DYNAMICS_IN_I_f_NUMEL 9
#define TR_PLANT_DYNAMICS_IN_m_p 5
#define TR_PLANT_DYNAMICS_IN_m_p_NUMEL 1
#define TR_PLANT_DYNAMICS_IN_J 6
#define TR_PLANT_DYNAMICS_IN_J_NUMEL 3
#define TR_PLANT_DYNAMICS_IN_Lx 7
#define TR_PLANT_DYNAMICS_IN_Lx_NUMEL 1
#define TR_PLANT_DYNAMICS_IN_Ly 8
#define TR_PLANT_DYNAMICS_IN_Ly_NUMEL 1
#define TR_PLANT_DYNAMICS_IN_Lz 9
#define TR_PLANT_DYNAMICS_IN_Lz_NUMEL 1
#define TR_PLANT_DYNAMICS_IN_kT 10
#define TR_PLANT_DYNAMICS_IN_kT_NUMEL 1
#define TR_PLANT_DYNAMICS_IN_g 11
#define TR_PLANT_DYNAMICS_IN_g_NUMEL 1
#define TR_PLANT_DYNAMICS_IN_prop 12
#define TR_PLANT_DYNAMICS_IN_prop_NUMEL 24
#define TR_PLANT_DYNAMICS_IN_T 13
#define TR_PLANT_DYNAMICS_IN_T_NUMEL 4
#define TR_PLANT_DYNAMICS_IN_F_ext 14
#define TR_PLANT_DYNAMICS_IN_F_ext_NUMEL 3
#define TR_PLANT_DYNAMICS_IN_r_ext 15
#define TR_PLANT_DYNAMICS_IN_r_ext_NUMEL 3
#define TR_PLANT_DYNAMICS_OUT_M_k 0
#define TR_PLANT_DYNAMICS_OUT_M_k_NUMEL 36
#define TR_PLANT_DYNAMICS_OUT_F_k 1
#define TR_PLANT_DYNAMICS_OUT_F_k_NUMEL 6

#endif /* TR_DIMS_H */
