/* ========================================================================
 * GENERATED FILE - DO NOT EDIT BY HAND.
 * Template:    derive/codegen/templates/bind_kernels.cpp.jinja
 * Inputs:      derivation sha256 ed4a5cb33f8f53c6 over derive/codegen/templates/_box.jinja,
 *              derive/codegen/generate.py; manifest entries rotation, euler_rates_matrix,
 *              euler_rates_matrix_dot, body_rates, mass_matrix, vehicle_inertia, rotor_terms,
 *              dynamics_forces, input_matrix, regressor, theta, phi_ref, beta, beta_given,
 *              control_input, allocation_matrix, lyapunov_p, constraint_h, barrier_v, eta, adaptive_w,
 *              mrac_rhs, emod_rhs, mrac_rk4, emod_rk4, plant_dynamics; sympy 1.14.0, casadi 3.8.2,
 *              jinja2 3.1.6
 * Regenerate:  make derive
 * ======================================================================== */
// pybind11 glue for the generated kernels: validate, copy to column-major,
// call, copy back. The helpers live in cpp/kernel_call.hpp.
#include "kernel_call.hpp"

extern "C" {
#include "tr_kernels.h"
}

namespace tr {

void bind_generated(py::module_& m) {
  m.def("rotation", [](py::handle q_) {
    casadi_real in_q[6];
    load(q_, "rotation", "q", {6}, in_q);
    casadi_real out_R[9];
    const casadi_real* arg[TR_ROTATION_SZ_ARG + 1] = {in_q};
    casadi_real* res[TR_ROTATION_SZ_RES + 1] = {out_R};
    int iw[TR_ROTATION_SZ_IW + 1];
    casadi_real w[TR_ROTATION_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_rotation(arg, res, iw, w, 0);
    }
    return store(out_R, {3, 3});
  },
  py::arg("q"),
  "R(q), body to inertial, paper eq. §III-A.\n\n"
  "Arguments: q (6,).\n"
  "Returns: R (3, 3).\n"
  "Generated from derive.kinematics.rotation; see docs/kernels.md.");
  m.def("euler_rates_matrix", [](py::handle q_) {
    casadi_real in_q[6];
    load(q_, "euler_rates_matrix", "q", {6}, in_q);
    casadi_real out_Gamma[9];
    const casadi_real* arg[TR_EULER_RATES_MATRIX_SZ_ARG + 1] = {in_q};
    casadi_real* res[TR_EULER_RATES_MATRIX_SZ_RES + 1] = {out_Gamma};
    int iw[TR_EULER_RATES_MATRIX_SZ_IW + 1];
    casadi_real w[TR_EULER_RATES_MATRIX_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_euler_rates_matrix(arg, res, iw, w, 0);
    }
    return store(out_Gamma, {3, 3});
  },
  py::arg("q"),
  "Gamma(q), paper eq. (1).\n\n"
  "Arguments: q (6,).\n"
  "Returns: Gamma (3, 3).\n"
  "Generated from derive.kinematics.euler_rates_matrix; see docs/kernels.md.");
  m.def("euler_rates_matrix_dot", [](py::handle q_, py::handle qdot_) {
    casadi_real in_q[6];
    load(q_, "euler_rates_matrix_dot", "q", {6}, in_q);
    casadi_real in_qdot[6];
    load(qdot_, "euler_rates_matrix_dot", "qdot", {6}, in_qdot);
    casadi_real out_Gamma_dot[9];
    const casadi_real* arg[TR_EULER_RATES_MATRIX_DOT_SZ_ARG + 1] = {in_q, in_qdot};
    casadi_real* res[TR_EULER_RATES_MATRIX_DOT_SZ_RES + 1] = {out_Gamma_dot};
    int iw[TR_EULER_RATES_MATRIX_DOT_SZ_IW + 1];
    casadi_real w[TR_EULER_RATES_MATRIX_DOT_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_euler_rates_matrix_dot(arg, res, iw, w, 0);
    }
    return store(out_Gamma_dot, {3, 3});
  },
  py::arg("q"),
  py::arg("qdot"),
  "dGamma/dt, paper eq. (17).\n\n"
  "Arguments: q (6,), qdot (6,).\n"
  "Returns: Gamma_dot (3, 3).\n"
  "Generated from derive.kinematics.euler_rates_matrix_dot; see docs/kernels.md.");
  m.def("body_rates", [](py::handle q_, py::handle qdot_) {
    casadi_real in_q[6];
    load(q_, "body_rates", "q", {6}, in_q);
    casadi_real in_qdot[6];
    load(qdot_, "body_rates", "qdot", {6}, in_qdot);
    casadi_real out_omega[3];
    const casadi_real* arg[TR_BODY_RATES_SZ_ARG + 1] = {in_q, in_qdot};
    casadi_real* res[TR_BODY_RATES_SZ_RES + 1] = {out_omega};
    int iw[TR_BODY_RATES_SZ_IW + 1];
    casadi_real w[TR_BODY_RATES_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_body_rates(arg, res, iw, w, 0);
    }
    return store(out_omega, {3});
  },
  py::arg("q"),
  py::arg("qdot"),
  "omega = Gamma^-1 qdot[3:6], rad/s, J, paper eq. (1).\n\n"
  "Arguments: q (6,), qdot (6,).\n"
  "Returns: omega (3,).\n"
  "Generated from derive.kinematics.body_rates; see docs/kernels.md.");
  m.def("mass_matrix", [](py::handle q_, py::handle r_C_, py::handle I_, py::handle m_) {
    casadi_real in_q[6];
    load(q_, "mass_matrix", "q", {6}, in_q);
    casadi_real in_r_C[3];
    load(r_C_, "mass_matrix", "r_C", {3}, in_r_C);
    casadi_real in_I[9];
    load(I_, "mass_matrix", "I", {3, 3}, in_I);
    casadi_real in_m[1];
    load(m_, "mass_matrix", "m", {}, in_m);
    casadi_real out_M[36];
    const casadi_real* arg[TR_MASS_MATRIX_SZ_ARG + 1] = {in_q, in_r_C, in_I, in_m};
    casadi_real* res[TR_MASS_MATRIX_SZ_RES + 1] = {out_M};
    int iw[TR_MASS_MATRIX_SZ_IW + 1];
    casadi_real w[TR_MASS_MATRIX_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_mass_matrix(arg, res, iw, w, 0);
    }
    return store(out_M, {6, 6});
  },
  py::arg("q"),
  py::arg("r_C"),
  py::arg("I"),
  py::arg("m"),
  "generalized mass matrix, paper eq. (3).\n\n"
  "Arguments: q (6,), r_C (3,), I (3, 3), m ().\n"
  "Returns: M (6, 6).\n"
  "Generated from derive.dynamics.mass_matrix; see docs/kernels.md.");
  m.def("vehicle_inertia", [](py::handle alpha_, py::handle Omega_, py::handle m_f_, py::handle r_f_, py::handle I_f_, py::handle m_p_, py::handle J_, py::handle Lx_, py::handle Ly_, py::handle Lz_) {
    casadi_real in_alpha[4];
    load(alpha_, "vehicle_inertia", "alpha", {4}, in_alpha);
    casadi_real in_Omega[4];
    load(Omega_, "vehicle_inertia", "Omega", {4}, in_Omega);
    casadi_real in_m_f[1];
    load(m_f_, "vehicle_inertia", "m_f", {}, in_m_f);
    casadi_real in_r_f[3];
    load(r_f_, "vehicle_inertia", "r_f", {3}, in_r_f);
    casadi_real in_I_f[9];
    load(I_f_, "vehicle_inertia", "I_f", {3, 3}, in_I_f);
    casadi_real in_m_p[1];
    load(m_p_, "vehicle_inertia", "m_p", {}, in_m_p);
    casadi_real in_J[3];
    load(J_, "vehicle_inertia", "J", {3}, in_J);
    casadi_real in_Lx[1];
    load(Lx_, "vehicle_inertia", "Lx", {}, in_Lx);
    casadi_real in_Ly[1];
    load(Ly_, "vehicle_inertia", "Ly", {}, in_Ly);
    casadi_real in_Lz[1];
    load(Lz_, "vehicle_inertia", "Lz", {}, in_Lz);
    casadi_real out_m[1];
    casadi_real out_r_C[3];
    casadi_real out_I[9];
    const casadi_real* arg[TR_VEHICLE_INERTIA_SZ_ARG + 1] = {in_alpha, in_Omega, in_m_f, in_r_f, in_I_f, in_m_p, in_J, in_Lx, in_Ly, in_Lz};
    casadi_real* res[TR_VEHICLE_INERTIA_SZ_RES + 1] = {out_m, out_r_C, out_I};
    int iw[TR_VEHICLE_INERTIA_SZ_IW + 1];
    casadi_real w[TR_VEHICLE_INERTIA_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_vehicle_inertia(arg, res, iw, w, 0);
    }
    return py::make_tuple(store(out_m, {}), store(out_r_C, {3}), store(out_I, {3, 3}));
  },
  py::arg("alpha"),
  py::arg("Omega"),
  py::arg("m_f"),
  py::arg("r_f"),
  py::arg("I_f"),
  py::arg("m_p"),
  py::arg("J"),
  py::arg("Lx"),
  py::arg("Ly"),
  py::arg("Lz"),
  "mass, centre of mass and inertia about A of frame + propellers, paper eq. (7)-(11).\n\n"
  "Arguments: alpha (4,), Omega (4,), m_f (), r_f (3,), I_f (3, 3), m_p (), J (3,), Lx (), Ly (), Lz ().\n"
  "Returns: m (), r_C (3,), I (3, 3).\n"
  "Generated from derive.propellers.vehicle_mass_properties; see docs/kernels.md.");
  m.def("rotor_terms", [](py::handle q_, py::handle qdot_, py::handle prop_, py::handle J_) {
    casadi_real in_q[6];
    load(q_, "rotor_terms", "q", {6}, in_q);
    casadi_real in_qdot[6];
    load(qdot_, "rotor_terms", "qdot", {6}, in_qdot);
    casadi_real in_prop[24];
    load(prop_, "rotor_terms", "prop", {6, 4}, in_prop);
    casadi_real in_J[3];
    load(J_, "rotor_terms", "J", {3}, in_J);
    casadi_real out_terms[12];
    const casadi_real* arg[TR_ROTOR_TERMS_SZ_ARG + 1] = {in_q, in_qdot, in_prop, in_J};
    casadi_real* res[TR_ROTOR_TERMS_SZ_RES + 1] = {out_terms};
    int iw[TR_ROTOR_TERMS_SZ_IW + 1];
    casadi_real w[TR_ROTOR_TERMS_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_rotor_terms(arg, res, iw, w, 0);
    }
    return store(out_terms, {4, 3});
  },
  py::arg("q"),
  py::arg("qdot"),
  py::arg("prop"),
  py::arg("J"),
  "propeller terms of (5): counter-torque, tilt-rotor gyroscopic, gyroscopic, I_dot omega, paper eq. (5), (7)-(11).\n\n"
  "Arguments: q (6,), qdot (6,), prop (6, 4), J (3,).\n"
  "Returns: terms (4, 3).\n"
  "Generated from derive.dynamics.rotor_terms; see docs/kernels.md.");
  m.def("dynamics_forces", [](py::handle q_, py::handle qdot_, py::handle r_C_, py::handle I_, py::handle m_, py::handle g_, py::handle prop_, py::handle J_) {
    casadi_real in_q[6];
    load(q_, "dynamics_forces", "q", {6}, in_q);
    casadi_real in_qdot[6];
    load(qdot_, "dynamics_forces", "qdot", {6}, in_qdot);
    casadi_real in_r_C[3];
    load(r_C_, "dynamics_forces", "r_C", {3}, in_r_C);
    casadi_real in_I[9];
    load(I_, "dynamics_forces", "I", {3, 3}, in_I);
    casadi_real in_m[1];
    load(m_, "dynamics_forces", "m", {}, in_m);
    casadi_real in_g[1];
    load(g_, "dynamics_forces", "g", {}, in_g);
    casadi_real in_prop[24];
    load(prop_, "dynamics_forces", "prop", {6, 4}, in_prop);
    casadi_real in_J[3];
    load(J_, "dynamics_forces", "J", {3}, in_J);
    casadi_real out_f[6];
    const casadi_real* arg[TR_DYNAMICS_FORCES_SZ_ARG + 1] = {in_q, in_qdot, in_r_C, in_I, in_m, in_g, in_prop, in_J};
    casadi_real* res[TR_DYNAMICS_FORCES_SZ_RES + 1] = {out_f};
    int iw[TR_DYNAMICS_FORCES_SZ_IW + 1];
    casadi_real w[TR_DYNAMICS_FORCES_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_dynamics_forces(arg, res, iw, w, 0);
    }
    return store(out_f, {6});
  },
  py::arg("q"),
  py::arg("qdot"),
  py::arg("r_C"),
  py::arg("I"),
  py::arg("m"),
  py::arg("g"),
  py::arg("prop"),
  py::arg("J"),
  "[f_dyn,tran; f_dyn,rot], paper eq. (4)-(5).\n\n"
  "Arguments: q (6,), qdot (6,), r_C (3,), I (3, 3), m (), g (), prop (6, 4), J (3,).\n"
  "Returns: f (6,).\n"
  "Generated from derive.dynamics.forcing; see docs/kernels.md.");
  m.def("input_matrix", [](py::handle q_) {
    casadi_real in_q[6];
    load(q_, "input_matrix", "q", {6}, in_q);
    casadi_real out_G[30];
    const casadi_real* arg[TR_INPUT_MATRIX_SZ_ARG + 1] = {in_q};
    casadi_real* res[TR_INPUT_MATRIX_SZ_RES + 1] = {out_G};
    int iw[TR_INPUT_MATRIX_SZ_IW + 1];
    casadi_real w[TR_INPUT_MATRIX_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_input_matrix(arg, res, iw, w, 0);
    }
    return store(out_G, {6, 5});
  },
  py::arg("q"),
  "G(q), paper eq. (6).\n\n"
  "Arguments: q (6,).\n"
  "Returns: G (6, 5).\n"
  "Generated from derive.dynamics.input_matrix; see docs/kernels.md.");
  m.def("regressor", [](py::handle q_, py::handle qdot_, py::handle m_, py::handle g_) {
    casadi_real in_q[6];
    load(q_, "regressor", "q", {6}, in_q);
    casadi_real in_qdot[6];
    load(qdot_, "regressor", "qdot", {6}, in_qdot);
    casadi_real in_m[1];
    load(m_, "regressor", "m", {}, in_m);
    casadi_real in_g[1];
    load(g_, "regressor", "g", {}, in_g);
    casadi_real out_Phi[39];
    const casadi_real* arg[TR_REGRESSOR_SZ_ARG + 1] = {in_q, in_qdot, in_m, in_g};
    casadi_real* res[TR_REGRESSOR_SZ_RES + 1] = {out_Phi};
    int iw[TR_REGRESSOR_SZ_IW + 1];
    casadi_real w[TR_REGRESSOR_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_regressor(arg, res, iw, w, 0);
    }
    return store(out_Phi, {39});
  },
  py::arg("q"),
  py::arg("qdot"),
  py::arg("m"),
  py::arg("g"),
  "regressor Phi, paper eq. (21)-(22).\n\n"
  "Arguments: q (6,), qdot (6,), m (), g ().\n"
  "Returns: Phi (39,).\n"
  "Generated from derive.regressor.regressor; see docs/kernels.md.");
  m.def("theta", [](py::handle r_C_, py::handle I_) {
    casadi_real in_r_C[3];
    load(r_C_, "theta", "r_C", {3}, in_r_C);
    casadi_real in_I[9];
    load(I_, "theta", "I", {3, 3}, in_I);
    casadi_real out_Theta[234];
    const casadi_real* arg[TR_THETA_SZ_ARG + 1] = {in_r_C, in_I};
    casadi_real* res[TR_THETA_SZ_RES + 1] = {out_Theta};
    int iw[TR_THETA_SZ_IW + 1];
    casadi_real w[TR_THETA_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_theta(arg, res, iw, w, 0);
    }
    return store(out_Theta, {39, 6});
  },
  py::arg("r_C"),
  py::arg("I"),
  "parameter matrix Theta, paper eq. (19)-(20).\n\n"
  "Arguments: r_C (3,), I (3, 3).\n"
  "Returns: Theta (39, 6).\n"
  "Generated from derive.regressor.theta; see docs/kernels.md.");
  m.def("phi_ref", [](py::handle v_tran_, py::handle theta_ref_, py::handle psi_ref_, py::handle kappa_) {
    casadi_real in_v_tran[3];
    load(v_tran_, "phi_ref", "v_tran", {3}, in_v_tran);
    casadi_real in_theta_ref[1];
    load(theta_ref_, "phi_ref", "theta_ref", {}, in_theta_ref);
    casadi_real in_psi_ref[1];
    load(psi_ref_, "phi_ref", "psi_ref", {}, in_psi_ref);
    casadi_real in_kappa[1];
    load(kappa_, "phi_ref", "kappa", {}, in_kappa);
    casadi_real out_phi_ref[1];
    const casadi_real* arg[TR_PHI_REF_SZ_ARG + 1] = {in_v_tran, in_theta_ref, in_psi_ref, in_kappa};
    casadi_real* res[TR_PHI_REF_SZ_RES + 1] = {out_phi_ref};
    int iw[TR_PHI_REF_SZ_IW + 1];
    casadi_real w[TR_PHI_REF_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_phi_ref(arg, res, iw, w, 0);
    }
    return store(out_phi_ref, {});
  },
  py::arg("v_tran"),
  py::arg("theta_ref"),
  py::arg("psi_ref"),
  py::arg("kappa"),
  "reference roll angle, paper eq. (12)-(13).\n\n"
  "Arguments: v_tran (3,), theta_ref (), psi_ref (), kappa ().\n"
  "Returns: phi_ref ().\n"
  "Generated from derive.control.phi_ref; see docs/kernels.md.");
  m.def("beta", [](py::handle q_, py::handle qdot_, py::handle q_ref_, py::handle qdot_ref_, py::handle qddot_ref_, py::handle w_, py::handle theta_bar_, py::handle r_C_, py::handle I_, py::handle m_, py::handle g_, py::handle prop_, py::handle J_, py::handle KP_, py::handle KD_, py::handle kappa_) {
    casadi_real in_q[6];
    load(q_, "beta", "q", {6}, in_q);
    casadi_real in_qdot[6];
    load(qdot_, "beta", "qdot", {6}, in_qdot);
    casadi_real in_q_ref[6];
    load(q_ref_, "beta", "q_ref", {6}, in_q_ref);
    casadi_real in_qdot_ref[6];
    load(qdot_ref_, "beta", "qdot_ref", {6}, in_qdot_ref);
    casadi_real in_qddot_ref[6];
    load(qddot_ref_, "beta", "qddot_ref", {6}, in_qddot_ref);
    casadi_real in_w[6];
    load(w_, "beta", "w", {6}, in_w);
    casadi_real in_theta_bar[234];
    load(theta_bar_, "beta", "theta_bar", {39, 6}, in_theta_bar);
    casadi_real in_r_C[3];
    load(r_C_, "beta", "r_C", {3}, in_r_C);
    casadi_real in_I[9];
    load(I_, "beta", "I", {3, 3}, in_I);
    casadi_real in_m[1];
    load(m_, "beta", "m", {}, in_m);
    casadi_real in_g[1];
    load(g_, "beta", "g", {}, in_g);
    casadi_real in_prop[24];
    load(prop_, "beta", "prop", {6, 4}, in_prop);
    casadi_real in_J[3];
    load(J_, "beta", "J", {3}, in_J);
    casadi_real in_KP[36];
    load(KP_, "beta", "KP", {6, 6}, in_KP);
    casadi_real in_KD[36];
    load(KD_, "beta", "KD", {6, 6}, in_KD);
    casadi_real in_kappa[1];
    load(kappa_, "beta", "kappa", {}, in_kappa);
    casadi_real out_v[6];
    const casadi_real* arg[TR_BETA_SZ_ARG + 1] = {in_q, in_qdot, in_q_ref, in_qdot_ref, in_qddot_ref, in_w, in_theta_bar, in_r_C, in_I, in_m, in_g, in_prop, in_J, in_KP, in_KD, in_kappa};
    casadi_real* res[TR_BETA_SZ_RES + 1] = {out_v};
    int iw[TR_BETA_SZ_IW + 1];
    casadi_real w[TR_BETA_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_beta(arg, res, iw, w, 0);
    }
    return store(out_v, {6});
  },
  py::arg("q"),
  py::arg("qdot"),
  py::arg("q_ref"),
  py::arg("qdot_ref"),
  py::arg("qddot_ref"),
  py::arg("w"),
  py::arg("theta_bar"),
  py::arg("r_C"),
  py::arg("I"),
  py::arg("m"),
  py::arg("g"),
  py::arg("prop"),
  py::arg("J"),
  py::arg("KP"),
  py::arg("KD"),
  py::arg("kappa"),
  "feedback-linearizing law, paper eq. (18).\n\n"
  "Arguments: q (6,), qdot (6,), q_ref (6,), qdot_ref (6,), qddot_ref (6,), w (6,), theta_bar (39, 6), r_C (3,), I (3, 3), m (), g (), prop (6, 4), J (3,), KP (6, 6), KD (6, 6), kappa ().\n"
  "Returns: v (6,).\n"
  "Generated from derive.control.beta; see docs/kernels.md.");
  m.def("beta_given", [](py::handle q_, py::handle qdot_, py::handle q_ref_, py::handle qdot_ref_, py::handle qddot_ref_, py::handle a_hat_, py::handle r_C_, py::handle I_, py::handle m_, py::handle g_, py::handle prop_, py::handle J_, py::handle KP_, py::handle KD_, py::handle kappa_) {
    casadi_real in_q[6];
    load(q_, "beta_given", "q", {6}, in_q);
    casadi_real in_qdot[6];
    load(qdot_, "beta_given", "qdot", {6}, in_qdot);
    casadi_real in_q_ref[6];
    load(q_ref_, "beta_given", "q_ref", {6}, in_q_ref);
    casadi_real in_qdot_ref[6];
    load(qdot_ref_, "beta_given", "qdot_ref", {6}, in_qdot_ref);
    casadi_real in_qddot_ref[6];
    load(qddot_ref_, "beta_given", "qddot_ref", {6}, in_qddot_ref);
    casadi_real in_a_hat[6];
    load(a_hat_, "beta_given", "a_hat", {6}, in_a_hat);
    casadi_real in_r_C[3];
    load(r_C_, "beta_given", "r_C", {3}, in_r_C);
    casadi_real in_I[9];
    load(I_, "beta_given", "I", {3, 3}, in_I);
    casadi_real in_m[1];
    load(m_, "beta_given", "m", {}, in_m);
    casadi_real in_g[1];
    load(g_, "beta_given", "g", {}, in_g);
    casadi_real in_prop[24];
    load(prop_, "beta_given", "prop", {6, 4}, in_prop);
    casadi_real in_J[3];
    load(J_, "beta_given", "J", {3}, in_J);
    casadi_real in_KP[36];
    load(KP_, "beta_given", "KP", {6, 6}, in_KP);
    casadi_real in_KD[36];
    load(KD_, "beta_given", "KD", {6, 6}, in_KD);
    casadi_real in_kappa[1];
    load(kappa_, "beta_given", "kappa", {}, in_kappa);
    casadi_real out_v[6];
    const casadi_real* arg[TR_BETA_GIVEN_SZ_ARG + 1] = {in_q, in_qdot, in_q_ref, in_qdot_ref, in_qddot_ref, in_a_hat, in_r_C, in_I, in_m, in_g, in_prop, in_J, in_KP, in_KD, in_kappa};
    casadi_real* res[TR_BETA_GIVEN_SZ_RES + 1] = {out_v};
    int iw[TR_BETA_GIVEN_SZ_IW + 1];
    casadi_real w[TR_BETA_GIVEN_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_beta_given(arg, res, iw, w, 0);
    }
    return store(out_v, {6});
  },
  py::arg("q"),
  py::arg("qdot"),
  py::arg("q_ref"),
  py::arg("qdot_ref"),
  py::arg("qddot_ref"),
  py::arg("a_hat"),
  py::arg("r_C"),
  py::arg("I"),
  py::arg("m"),
  py::arg("g"),
  py::arg("prop"),
  py::arg("J"),
  py::arg("KP"),
  py::arg("KD"),
  py::arg("kappa"),
  "feedback-linearizing law given a_hat = Theta_bar^T Phi - w, paper eq. (18).\n\n"
  "Arguments: q (6,), qdot (6,), q_ref (6,), qdot_ref (6,), qddot_ref (6,), a_hat (6,), r_C (3,), I (3, 3), m (), g (), prop (6, 4), J (3,), KP (6, 6), KD (6, 6), kappa ().\n"
  "Returns: v (6,).\n"
  "Generated from derive.control.beta_given; see docs/kernels.md.");
  m.def("control_input", [](py::handle v_, py::handle q_ref_) {
    casadi_real in_v[6];
    load(v_, "control_input", "v", {6}, in_v);
    casadi_real in_q_ref[6];
    load(q_ref_, "control_input", "q_ref", {6}, in_q_ref);
    casadi_real out_u[5];
    const casadi_real* arg[TR_CONTROL_INPUT_SZ_ARG + 1] = {in_v, in_q_ref};
    casadi_real* res[TR_CONTROL_INPUT_SZ_RES + 1] = {out_u};
    int iw[TR_CONTROL_INPUT_SZ_IW + 1];
    casadi_real w[TR_CONTROL_INPUT_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_control_input(arg, res, iw, w, 0);
    }
    return store(out_u, {5});
  },
  py::arg("v"),
  py::arg("q_ref"),
  "u from v, paper eq. (14), (16).\n\n"
  "Arguments: v (6,), q_ref (6,).\n"
  "Returns: u (5,).\n"
  "Generated from derive.control.control_input; see docs/kernels.md.");
  m.def("allocation_matrix", [](py::handle Lx_, py::handle Ly_, py::handle Lz_, py::handle kT_) {
    casadi_real in_Lx[1];
    load(Lx_, "allocation_matrix", "Lx", {}, in_Lx);
    casadi_real in_Ly[1];
    load(Ly_, "allocation_matrix", "Ly", {}, in_Ly);
    casadi_real in_Lz[1];
    load(Lz_, "allocation_matrix", "Lz", {}, in_Lz);
    casadi_real in_kT[1];
    load(kT_, "allocation_matrix", "kT", {}, in_kT);
    casadi_real out_Q[40];
    const casadi_real* arg[TR_ALLOCATION_MATRIX_SZ_ARG + 1] = {in_Lx, in_Ly, in_Lz, in_kT};
    casadi_real* res[TR_ALLOCATION_MATRIX_SZ_RES + 1] = {out_Q};
    int iw[TR_ALLOCATION_MATRIX_SZ_IW + 1];
    casadi_real w[TR_ALLOCATION_MATRIX_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_allocation_matrix(arg, res, iw, w, 0);
    }
    return store(out_Q, {5, 8});
  },
  py::arg("Lx"),
  py::arg("Ly"),
  py::arg("Lz"),
  py::arg("kT"),
  "Q from geometry, paper eq. (29).\n\n"
  "Arguments: Lx (), Ly (), Lz (), kT ().\n"
  "Returns: Q (5, 8).\n"
  "Generated from derive.allocation.allocation_matrix; see docs/kernels.md.");
  m.def("lyapunov_p", [](py::handle kp_, py::handle kd_, py::handle q1_) {
    casadi_real in_kp[6];
    load(kp_, "lyapunov_p", "kp", {6}, in_kp);
    casadi_real in_kd[6];
    load(kd_, "lyapunov_p", "kd", {6}, in_kd);
    casadi_real in_q1[12];
    load(q1_, "lyapunov_p", "q1", {12}, in_q1);
    casadi_real out_P[144];
    const casadi_real* arg[TR_LYAPUNOV_P_SZ_ARG + 1] = {in_kp, in_kd, in_q1};
    casadi_real* res[TR_LYAPUNOV_P_SZ_RES + 1] = {out_P};
    int iw[TR_LYAPUNOV_P_SZ_IW + 1];
    casadi_real w[TR_LYAPUNOV_P_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_lyapunov_p(arg, res, iw, w, 0);
    }
    return store(out_P, {12, 12});
  },
  py::arg("kp"),
  py::arg("kd"),
  py::arg("q1"),
  "P for diagonal K_P, K_D, Q_1, paper eq. (40).\n\n"
  "Arguments: kp (6,), kd (6,), q1 (12,).\n"
  "Returns: P (12, 12).\n"
  "Generated from derive.mrac.lyapunov_p; see docs/kernels.md.");
  m.def("constraint_h", [](py::handle e_, py::handle dtheta_, py::handle M_, py::handle gamma_, py::handle h_max_) {
    casadi_real in_e[12];
    load(e_, "constraint_h", "e", {12}, in_e);
    casadi_real in_dtheta[234];
    load(dtheta_, "constraint_h", "dtheta", {39, 6}, in_dtheta);
    casadi_real in_M[144];
    load(M_, "constraint_h", "M", {12, 12}, in_M);
    casadi_real in_gamma[39];
    load(gamma_, "constraint_h", "gamma", {39}, in_gamma);
    casadi_real in_h_max[1];
    load(h_max_, "constraint_h", "h_max", {}, in_h_max);
    casadi_real out_h[1];
    const casadi_real* arg[TR_CONSTRAINT_H_SZ_ARG + 1] = {in_e, in_dtheta, in_M, in_gamma, in_h_max};
    casadi_real* res[TR_CONSTRAINT_H_SZ_RES + 1] = {out_h};
    int iw[TR_CONSTRAINT_H_SZ_IW + 1];
    casadi_real w[TR_CONSTRAINT_H_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_constraint_h(arg, res, iw, w, 0);
    }
    return store(out_h, {});
  },
  py::arg("e"),
  py::arg("dtheta"),
  py::arg("M"),
  py::arg("gamma"),
  py::arg("h_max"),
  "constraint function h, paper eq. (38).\n\n"
  "Arguments: e (12,), dtheta (39, 6), M (12, 12), gamma (39,), h_max ().\n"
  "Returns: h ().\n"
  "Generated from derive.mrac.constraint_h; see docs/kernels.md.");
  m.def("barrier_v", [](py::handle e_, py::handle dtheta_, py::handle P_, py::handle M_, py::handle gamma_, py::handle h_max_) {
    casadi_real in_e[12];
    load(e_, "barrier_v", "e", {12}, in_e);
    casadi_real in_dtheta[234];
    load(dtheta_, "barrier_v", "dtheta", {39, 6}, in_dtheta);
    casadi_real in_P[144];
    load(P_, "barrier_v", "P", {12, 12}, in_P);
    casadi_real in_M[144];
    load(M_, "barrier_v", "M", {12, 12}, in_M);
    casadi_real in_gamma[39];
    load(gamma_, "barrier_v", "gamma", {39}, in_gamma);
    casadi_real in_h_max[1];
    load(h_max_, "barrier_v", "h_max", {}, in_h_max);
    casadi_real out_V[1];
    const casadi_real* arg[TR_BARRIER_V_SZ_ARG + 1] = {in_e, in_dtheta, in_P, in_M, in_gamma, in_h_max};
    casadi_real* res[TR_BARRIER_V_SZ_RES + 1] = {out_V};
    int iw[TR_BARRIER_V_SZ_IW + 1];
    casadi_real w[TR_BARRIER_V_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_barrier_v(arg, res, iw, w, 0);
    }
    return store(out_V, {});
  },
  py::arg("e"),
  py::arg("dtheta"),
  py::arg("P"),
  py::arg("M"),
  py::arg("gamma"),
  py::arg("h_max"),
  "barrier Lyapunov function V, paper eq. (39).\n\n"
  "Arguments: e (12,), dtheta (39, 6), P (12, 12), M (12, 12), gamma (39,), h_max ().\n"
  "Returns: V ().\n"
  "Generated from derive.mrac.barrier_v; see docs/kernels.md.");
  m.def("eta", [](py::handle e_, py::handle dtheta_, py::handle P_, py::handle M_, py::handle gamma_, py::handle h_max_) {
    casadi_real in_e[12];
    load(e_, "eta", "e", {12}, in_e);
    casadi_real in_dtheta[234];
    load(dtheta_, "eta", "dtheta", {39, 6}, in_dtheta);
    casadi_real in_P[144];
    load(P_, "eta", "P", {12, 12}, in_P);
    casadi_real in_M[144];
    load(M_, "eta", "M", {12, 12}, in_M);
    casadi_real in_gamma[39];
    load(gamma_, "eta", "gamma", {39}, in_gamma);
    casadi_real in_h_max[1];
    load(h_max_, "eta", "h_max", {}, in_h_max);
    casadi_real out_eta[6];
    const casadi_real* arg[TR_ETA_SZ_ARG + 1] = {in_e, in_dtheta, in_P, in_M, in_gamma, in_h_max};
    casadi_real* res[TR_ETA_SZ_RES + 1] = {out_eta};
    int iw[TR_ETA_SZ_IW + 1];
    casadi_real w[TR_ETA_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_eta(arg, res, iw, w, 0);
    }
    return store(out_eta, {6});
  },
  py::arg("e"),
  py::arg("dtheta"),
  py::arg("P"),
  py::arg("M"),
  py::arg("gamma"),
  py::arg("h_max"),
  "eta = e^T [P + V M] B, paper eq. (44).\n\n"
  "Arguments: e (12,), dtheta (39, 6), P (12, 12), M (12, 12), gamma (39,), h_max ().\n"
  "Returns: eta (6,).\n"
  "Generated from derive.mrac.eta; see docs/kernels.md.");
  m.def("adaptive_w", [](py::handle theta_hat_, py::handle theta_bar_, py::handle phi_) {
    casadi_real in_theta_hat[234];
    load(theta_hat_, "adaptive_w", "theta_hat", {39, 6}, in_theta_hat);
    casadi_real in_theta_bar[234];
    load(theta_bar_, "adaptive_w", "theta_bar", {39, 6}, in_theta_bar);
    casadi_real in_phi[39];
    load(phi_, "adaptive_w", "phi", {39}, in_phi);
    casadi_real out_w[6];
    const casadi_real* arg[TR_ADAPTIVE_W_SZ_ARG + 1] = {in_theta_hat, in_theta_bar, in_phi};
    casadi_real* res[TR_ADAPTIVE_W_SZ_RES + 1] = {out_w};
    int iw[TR_ADAPTIVE_W_SZ_IW + 1];
    casadi_real w[TR_ADAPTIVE_W_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_adaptive_w(arg, res, iw, w, 0);
    }
    return store(out_w, {6});
  },
  py::arg("theta_hat"),
  py::arg("theta_bar"),
  py::arg("phi"),
  "virtual input w, paper eq. (36).\n\n"
  "Arguments: theta_hat (39, 6), theta_bar (39, 6), phi (39,).\n"
  "Returns: w (6,).\n"
  "Generated from derive.mrac.adaptive_w; see docs/kernels.md.");
  m.def("mrac_rhs", [](py::handle theta_hat_, py::handle e_, py::handle phi_, py::handle theta_bar_, py::handle P_, py::handle M_, py::handle gamma_, py::handle h_max_, py::handle sigma_, py::handle p_) {
    casadi_real in_theta_hat[234];
    load(theta_hat_, "mrac_rhs", "theta_hat", {39, 6}, in_theta_hat);
    casadi_real in_e[12];
    load(e_, "mrac_rhs", "e", {12}, in_e);
    casadi_real in_phi[39];
    load(phi_, "mrac_rhs", "phi", {39}, in_phi);
    casadi_real in_theta_bar[234];
    load(theta_bar_, "mrac_rhs", "theta_bar", {39, 6}, in_theta_bar);
    casadi_real in_P[144];
    load(P_, "mrac_rhs", "P", {12, 12}, in_P);
    casadi_real in_M[144];
    load(M_, "mrac_rhs", "M", {12, 12}, in_M);
    casadi_real in_gamma[39];
    load(gamma_, "mrac_rhs", "gamma", {39}, in_gamma);
    casadi_real in_h_max[1];
    load(h_max_, "mrac_rhs", "h_max", {}, in_h_max);
    casadi_real in_sigma[1];
    load(sigma_, "mrac_rhs", "sigma", {}, in_sigma);
    casadi_real in_p[1];
    load(p_, "mrac_rhs", "p", {}, in_p);
    casadi_real out_theta_hat_dot[234];
    const casadi_real* arg[TR_MRAC_RHS_SZ_ARG + 1] = {in_theta_hat, in_e, in_phi, in_theta_bar, in_P, in_M, in_gamma, in_h_max, in_sigma, in_p};
    casadi_real* res[TR_MRAC_RHS_SZ_RES + 1] = {out_theta_hat_dot};
    int iw[TR_MRAC_RHS_SZ_IW + 1];
    casadi_real w[TR_MRAC_RHS_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_mrac_rhs(arg, res, iw, w, 0);
    }
    return store(out_theta_hat_dot, {39, 6});
  },
  py::arg("theta_hat"),
  py::arg("e"),
  py::arg("phi"),
  py::arg("theta_bar"),
  py::arg("P"),
  py::arg("M"),
  py::arg("gamma"),
  py::arg("h_max"),
  py::arg("sigma"),
  py::arg("p"),
  "constrained robust MRAC right-hand side, paper eq. (46).\n\n"
  "Arguments: theta_hat (39, 6), e (12,), phi (39,), theta_bar (39, 6), P (12, 12), M (12, 12), gamma (39,), h_max (), sigma (), p ().\n"
  "Returns: theta_hat_dot (39, 6).\n"
  "Generated from derive.mrac.constrained_rhs; see docs/kernels.md.");
  m.def("emod_rhs", [](py::handle theta_hat_, py::handle e_, py::handle phi_, py::handle P_, py::handle gamma_, py::handle sigma_) {
    casadi_real in_theta_hat[234];
    load(theta_hat_, "emod_rhs", "theta_hat", {39, 6}, in_theta_hat);
    casadi_real in_e[12];
    load(e_, "emod_rhs", "e", {12}, in_e);
    casadi_real in_phi[39];
    load(phi_, "emod_rhs", "phi", {39}, in_phi);
    casadi_real in_P[144];
    load(P_, "emod_rhs", "P", {12, 12}, in_P);
    casadi_real in_gamma[39];
    load(gamma_, "emod_rhs", "gamma", {39}, in_gamma);
    casadi_real in_sigma[1];
    load(sigma_, "emod_rhs", "sigma", {}, in_sigma);
    casadi_real out_theta_hat_dot[234];
    const casadi_real* arg[TR_EMOD_RHS_SZ_ARG + 1] = {in_theta_hat, in_e, in_phi, in_P, in_gamma, in_sigma};
    casadi_real* res[TR_EMOD_RHS_SZ_RES + 1] = {out_theta_hat_dot};
    int iw[TR_EMOD_RHS_SZ_IW + 1];
    casadi_real w[TR_EMOD_RHS_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_emod_rhs(arg, res, iw, w, 0);
    }
    return store(out_theta_hat_dot, {39, 6});
  },
  py::arg("theta_hat"),
  py::arg("e"),
  py::arg("phi"),
  py::arg("P"),
  py::arg("gamma"),
  py::arg("sigma"),
  "e-modification right-hand side, paper eq. (47).\n\n"
  "Arguments: theta_hat (39, 6), e (12,), phi (39,), P (12, 12), gamma (39,), sigma ().\n"
  "Returns: theta_hat_dot (39, 6).\n"
  "Generated from derive.mrac.emod_rhs; see docs/kernels.md.");
  m.def("mrac_rk4", [](py::handle theta_hat_, py::handle e_, py::handle phi_, py::handle theta_bar_, py::handle P_, py::handle M_, py::handle gamma_, py::handle h_max_, py::handle sigma_, py::handle p_, py::handle dt_) {
    casadi_real in_theta_hat[234];
    load(theta_hat_, "mrac_rk4", "theta_hat", {39, 6}, in_theta_hat);
    casadi_real in_e[12];
    load(e_, "mrac_rk4", "e", {12}, in_e);
    casadi_real in_phi[39];
    load(phi_, "mrac_rk4", "phi", {39}, in_phi);
    casadi_real in_theta_bar[234];
    load(theta_bar_, "mrac_rk4", "theta_bar", {39, 6}, in_theta_bar);
    casadi_real in_P[144];
    load(P_, "mrac_rk4", "P", {12, 12}, in_P);
    casadi_real in_M[144];
    load(M_, "mrac_rk4", "M", {12, 12}, in_M);
    casadi_real in_gamma[39];
    load(gamma_, "mrac_rk4", "gamma", {39}, in_gamma);
    casadi_real in_h_max[1];
    load(h_max_, "mrac_rk4", "h_max", {}, in_h_max);
    casadi_real in_sigma[1];
    load(sigma_, "mrac_rk4", "sigma", {}, in_sigma);
    casadi_real in_p[1];
    load(p_, "mrac_rk4", "p", {}, in_p);
    casadi_real in_dt[1];
    load(dt_, "mrac_rk4", "dt", {}, in_dt);
    casadi_real out_theta_hat_next[234];
    casadi_real out_h_min[1];
    const casadi_real* arg[TR_MRAC_RK4_SZ_ARG + 1] = {in_theta_hat, in_e, in_phi, in_theta_bar, in_P, in_M, in_gamma, in_h_max, in_sigma, in_p, in_dt};
    casadi_real* res[TR_MRAC_RK4_SZ_RES + 1] = {out_theta_hat_next, out_h_min};
    int iw[TR_MRAC_RK4_SZ_IW + 1];
    casadi_real w[TR_MRAC_RK4_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_mrac_rk4(arg, res, iw, w, 0);
    }
    return py::make_tuple(store(out_theta_hat_next, {39, 6}), store(out_h_min, {}));
  },
  py::arg("theta_hat"),
  py::arg("e"),
  py::arg("phi"),
  py::arg("theta_bar"),
  py::arg("P"),
  py::arg("M"),
  py::arg("gamma"),
  py::arg("h_max"),
  py::arg("sigma"),
  py::arg("p"),
  py::arg("dt"),
  "one RK4 step of (46); h_min over the stages, paper eq. (46).\n\n"
  "Arguments: theta_hat (39, 6), e (12,), phi (39,), theta_bar (39, 6), P (12, 12), M (12, 12), gamma (39,), h_max (), sigma (), p (), dt ().\n"
  "Returns: theta_hat_next (39, 6), h_min ().\n"
  "Generated from derive.mrac.rk4_step; see docs/kernels.md.");
  m.def("emod_rk4", [](py::handle theta_hat_, py::handle e_, py::handle phi_, py::handle P_, py::handle gamma_, py::handle sigma_, py::handle dt_) {
    casadi_real in_theta_hat[234];
    load(theta_hat_, "emod_rk4", "theta_hat", {39, 6}, in_theta_hat);
    casadi_real in_e[12];
    load(e_, "emod_rk4", "e", {12}, in_e);
    casadi_real in_phi[39];
    load(phi_, "emod_rk4", "phi", {39}, in_phi);
    casadi_real in_P[144];
    load(P_, "emod_rk4", "P", {12, 12}, in_P);
    casadi_real in_gamma[39];
    load(gamma_, "emod_rk4", "gamma", {39}, in_gamma);
    casadi_real in_sigma[1];
    load(sigma_, "emod_rk4", "sigma", {}, in_sigma);
    casadi_real in_dt[1];
    load(dt_, "emod_rk4", "dt", {}, in_dt);
    casadi_real out_theta_hat_next[234];
    const casadi_real* arg[TR_EMOD_RK4_SZ_ARG + 1] = {in_theta_hat, in_e, in_phi, in_P, in_gamma, in_sigma, in_dt};
    casadi_real* res[TR_EMOD_RK4_SZ_RES + 1] = {out_theta_hat_next};
    int iw[TR_EMOD_RK4_SZ_IW + 1];
    casadi_real w[TR_EMOD_RK4_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_emod_rk4(arg, res, iw, w, 0);
    }
    return store(out_theta_hat_next, {39, 6});
  },
  py::arg("theta_hat"),
  py::arg("e"),
  py::arg("phi"),
  py::arg("P"),
  py::arg("gamma"),
  py::arg("sigma"),
  py::arg("dt"),
  "one RK4 step of (47), paper eq. (47).\n\n"
  "Arguments: theta_hat (39, 6), e (12,), phi (39,), P (12, 12), gamma (39,), sigma (), dt ().\n"
  "Returns: theta_hat_next (39, 6).\n"
  "Generated from derive.mrac.rk4_step; see docs/kernels.md.");
  m.def("plant_dynamics", [](py::handle q_, py::handle u_, py::handle m_f_, py::handle r_f_, py::handle I_f_, py::handle m_p_, py::handle J_, py::handle Lx_, py::handle Ly_, py::handle Lz_, py::handle kT_, py::handle g_, py::handle prop_, py::handle T_, py::handle F_ext_, py::handle r_ext_) {
    casadi_real in_q[6];
    load(q_, "plant_dynamics", "q", {6}, in_q);
    casadi_real in_u[6];
    load(u_, "plant_dynamics", "u", {6}, in_u);
    casadi_real in_m_f[1];
    load(m_f_, "plant_dynamics", "m_f", {}, in_m_f);
    casadi_real in_r_f[3];
    load(r_f_, "plant_dynamics", "r_f", {3}, in_r_f);
    casadi_real in_I_f[9];
    load(I_f_, "plant_dynamics", "I_f", {3, 3}, in_I_f);
    casadi_real in_m_p[1];
    load(m_p_, "plant_dynamics", "m_p", {}, in_m_p);
    casadi_real in_J[3];
    load(J_, "plant_dynamics", "J", {3}, in_J);
    casadi_real in_Lx[1];
    load(Lx_, "plant_dynamics", "Lx", {}, in_Lx);
    casadi_real in_Ly[1];
    load(Ly_, "plant_dynamics", "Ly", {}, in_Ly);
    casadi_real in_Lz[1];
    load(Lz_, "plant_dynamics", "Lz", {}, in_Lz);
    casadi_real in_kT[1];
    load(kT_, "plant_dynamics", "kT", {}, in_kT);
    casadi_real in_g[1];
    load(g_, "plant_dynamics", "g", {}, in_g);
    casadi_real in_prop[24];
    load(prop_, "plant_dynamics", "prop", {6, 4}, in_prop);
    casadi_real in_T[4];
    load(T_, "plant_dynamics", "T", {4}, in_T);
    casadi_real in_F_ext[3];
    load(F_ext_, "plant_dynamics", "F_ext", {3}, in_F_ext);
    casadi_real in_r_ext[3];
    load(r_ext_, "plant_dynamics", "r_ext", {3}, in_r_ext);
    casadi_real out_M_k[36];
    casadi_real out_F_k[6];
    const casadi_real* arg[TR_PLANT_DYNAMICS_SZ_ARG + 1] = {in_q, in_u, in_m_f, in_r_f, in_I_f, in_m_p, in_J, in_Lx, in_Ly, in_Lz, in_kT, in_g, in_prop, in_T, in_F_ext, in_r_ext};
    casadi_real* res[TR_PLANT_DYNAMICS_SZ_RES + 1] = {out_M_k, out_F_k};
    int iw[TR_PLANT_DYNAMICS_SZ_IW + 1];
    casadi_real w[TR_PLANT_DYNAMICS_SZ_W + 1];
    {
      py::gil_scoped_release nogil;
      tr_plant_dynamics(arg, res, iw, w, 0);
    }
    return py::make_tuple(store(out_M_k, {6, 6}), store(out_F_k, {6}));
  },
  py::arg("q"),
  py::arg("u"),
  py::arg("m_f"),
  py::arg("r_f"),
  py::arg("I_f"),
  py::arg("m_p"),
  py::arg("J"),
  py::arg("Lx"),
  py::arg("Ly"),
  py::arg("Lz"),
  py::arg("kT"),
  py::arg("g"),
  py::arg("prop"),
  py::arg("T"),
  py::arg("F_ext"),
  py::arg("r_ext"),
  "plant: M_k u' = F_k of frame + 4 propellers + an external force (the rope), paper eq. (2)-(11) by Kane's method.\n\n"
  "Arguments: q (6,), u (6,), m_f (), r_f (3,), I_f (3, 3), m_p (), J (3,), Lx (), Ly (), Lz (), kT (), g (), prop (6, 4), T (4,), F_ext (3,), r_ext (3,).\n"
  "Returns: M_k (6, 6), F_k (6,).\n"
  "Generated from derive.plant.plant_equations; see docs/kernels.md.");
}

}  // namespace tr
