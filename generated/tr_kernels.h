/* ========================================================================
 * GENERATED FILE - DO NOT EDIT BY HAND.
 * Template:    derive/codegen/templates/tr_kernels.h.jinja
 * Inputs:      derivation sha256 0050ea49cd50bce6 over derive/codegen/templates/_box.jinja,
 *              derive/codegen/generate.py; every manifest entry; sympy 1.14.0, casadi 3.8.2, jinja2
 *              3.1.6
 * Regenerate:  make derive
 * ======================================================================== */
/* Umbrella header: every generated kernel and its sizes. */
#ifndef TR_KERNELS_H
#define TR_KERNELS_H
#include "tr_dims.h"
#include "tr_rotation.h"
#include "tr_euler_rates_matrix.h"
#include "tr_euler_rates_matrix_dot.h"
#include "tr_body_rates.h"
#include "tr_mass_matrix.h"
#include "tr_vehicle_inertia.h"
#include "tr_rotor_terms.h"
#include "tr_dynamics_forces.h"
#include "tr_input_matrix.h"
#include "tr_regressor.h"
#include "tr_theta.h"
#include "tr_phi_ref.h"
#include "tr_beta.h"
#include "tr_beta_given.h"
#include "tr_control_input.h"
#include "tr_allocation_matrix.h"
#include "tr_allocate_independent.h"
#include "tr_allocate_equal.h"
#include "tr_lyapunov_p.h"
#include "tr_constraint_h.h"
#include "tr_barrier_v.h"
#include "tr_eta.h"
#include "tr_adaptive_w.h"
#include "tr_mrac_rhs.h"
#include "tr_emod_rhs.h"
#include "tr_mrac_rk4.h"
#include "tr_emod_rk4.h"
#include "tr_plant_dynamics.h"
#endif /* TR_KERNELS_H */
