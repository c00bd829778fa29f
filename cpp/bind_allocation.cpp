// Allocation bindings that need more than one generated call: Theorem 4.2 / 4.3
// behind one `equal_tilt` switch, the bounded equal-tilt allocation (errata 11)
// solved by cpp/tr_bvls.c over the generated Q, and the locked (untilted) one.
#include "kernel_call.hpp"

#include <algorithm>

extern "C" {
#include "tr_allocation.h"
#include "tr_dims.h"
#include "tr_kernels.h"
#include "tr_mrac_step.h"
}

namespace tr {
namespace {

struct Geometry {
  casadi_real Lx, Ly, Lz, kT;
};

Geometry load_geometry(const char* fn, py::handle Lx, py::handle Ly, py::handle Lz, py::handle kT) {
  Geometry g{};
  load(Lx, fn, "Lx", {}, &g.Lx);
  load(Ly, fn, "Ly", {}, &g.Ly);
  load(Lz, fn, "Lz", {}, &g.Lz);
  load(kT, fn, "kT", {}, &g.kT);
  if (!(g.Lx > 0)) fail(fn, "Lx", "must be > 0 (Q loses rank otherwise)");
  if (!(g.Ly > 0)) fail(fn, "Ly", "must be > 0 (Q loses rank otherwise)");
  if (!(g.kT > 0)) fail(fn, "kT", "must be > 0 (Q loses rank otherwise)");
  return g;
}

// Calls a generated (u, Lx, Ly, Lz, kT) -> (T, alpha) kernel.
template <int (*Kernel)(const casadi_real**, casadi_real**, int*, casadi_real*, int), int SzIw, int SzW>
py::tuple call_allocator(const casadi_real* u, const Geometry& g) {
  casadi_real T[4], alpha[4], iw_dummy_w[SzW + 1];
  int iw[SzIw + 1];
  const casadi_real* arg[6] = {u, &g.Lx, &g.Ly, &g.Lz, &g.kT, nullptr};
  casadi_real* res[3] = {T, alpha, nullptr};
  Kernel(arg, res, iw, iw_dummy_w, 0);
  return py::make_tuple(store(T, {4}), store(alpha, {4}));
}

py::tuple allocate(py::handle u_, py::handle Lx, py::handle Ly, py::handle Lz, py::handle kT,
                   py::handle equal_tilt) {
  const char* fn = "allocate";
  casadi_real u[5];
  load(u_, fn, "u", {5}, u);
  Geometry g = load_geometry(fn, Lx, Ly, Lz, kT);
  if (!py::isinstance<py::bool_>(equal_tilt)) fail(fn, "equal_tilt", "must be a bool");
  if (equal_tilt.cast<bool>())
    return call_allocator<tr_allocate_equal, TR_ALLOCATE_EQUAL_SZ_IW, TR_ALLOCATE_EQUAL_SZ_W>(u, g);
  return call_allocator<tr_allocate_independent, TR_ALLOCATE_INDEPENDENT_SZ_IW,
                        TR_ALLOCATE_INDEPENDENT_SZ_W>(u, g);
}

// Q of (29) for a validated geometry.
void allocation_matrix_of(const Geometry& g, casadi_real* Q) {
  casadi_real w[TR_ALLOCATION_MATRIX_SZ_W + 1];
  int iw[TR_ALLOCATION_MATRIX_SZ_IW + 1];
  const casadi_real* arg[5] = {&g.Lx, &g.Ly, &g.Lz, &g.kT, nullptr};
  casadi_real* res[2] = {Q, nullptr};
  tr_allocation_matrix(arg, res, iw, w, 0);
}

py::tuple allocate_bounded(py::handle u_, py::handle Lx, py::handle Ly, py::handle Lz, py::handle kT,
                           py::handle T_max_) {
  const char* fn = "allocate_bounded";
  casadi_real u[5], T_max;
  load(u_, fn, "u", {5}, u);
  Geometry g = load_geometry(fn, Lx, Ly, Lz, kT);
  load(T_max_, fn, "T_max", {}, &T_max);
  if (!(T_max > 0)) fail(fn, "T_max", "must be > 0");
  casadi_real Q[5 * 8], T[4], al[4];
  allocation_matrix_of(g, Q);
  if (tr_allocate_bounded(Q, u, T_max, T, al) != 0) fail(fn, "u", "gave an allocation problem the solver rejects");
  return py::make_tuple(store(T, {4}), store(al, {4}));
}

py::tuple allocate_locked(py::handle u_, py::handle Lx, py::handle Ly, py::handle Lz, py::handle kT) {
  const char* fn = "allocate_locked";
  casadi_real u[5], Q[5 * 8], lu[16], T[4], al[4];
  int perm[4];
  load(u_, fn, "u", {5}, u);
  Geometry g = load_geometry(fn, Lx, Ly, Lz, kT);
  allocation_matrix_of(g, Q);
  // the controller's init check; for Lx, Ly, kT > 0 the rows of Q A(0) are orthogonal and it passes
  if (tr_locked_factor(Q, lu, perm) != 0) fail(fn, "Lx", "with Ly and kT gives a singular Q A(0)");
  tr_allocate_locked(lu, perm, u, T, al);
  return py::make_tuple(store(T, {4}), store(al, {4}));
}

// The RK4 steps of cpp/tr_mrac_step.c as the controller calls them: the structured loops (every
// stage over the entries), or with span the span path of a uniform Gamma (D-35); blocks adapts only
// the D-19 blocks (the other entries are copied).
py::object mrac_step(bool law46, bool span, bool blocks, py::handle theta_hat_, py::handle e_, py::handle phi_,
                     py::handle theta_bar_, py::handle P_, py::handle M_, py::handle gamma_, py::handle h_max_,
                     py::handle sigma_, py::handle p_, py::handle dt_) {
  const char* fn = span ? (law46 ? "mrac_rk4_span" : "emod_rk4_span")
                        : (law46 ? "mrac_rk4_structured" : "emod_rk4_structured");
  casadi_real th[TR_NTHETA], e[TR_NE], phi[TR_NPHI], tb[TR_NTHETA] = {0}, P[TR_NE * TR_NE], M[TR_NE * TR_NE],
      gamma[TR_NPHI], h_max = 0, sigma, p = 1, dt, next[TR_NTHETA], inv_gamma[TR_NPHI];
  const int block = blocks ? 1 : 0;
  load(theta_hat_, fn, "theta_hat", {TR_NPHI, TR_NTHETA_COLS}, th);
  load(e_, fn, "e", {TR_NE}, e);
  load(phi_, fn, "phi", {TR_NPHI}, phi);
  if (law46) load(theta_bar_, fn, "theta_bar", {TR_NPHI, TR_NTHETA_COLS}, tb);
  load(P_, fn, "P", {TR_NE, TR_NE}, P);
  if (law46) load(M_, fn, "M", {TR_NE, TR_NE}, M);
  else for (int i = 0; i < TR_NE * TR_NE; ++i) M[i] = 0;
  load(gamma_, fn, "gamma", {TR_NPHI}, gamma);
  if (law46) load(h_max_, fn, "h_max", {}, &h_max);
  load(sigma_, fn, "sigma", {}, &sigma);
  if (law46) load(p_, fn, "p", {}, &p);
  load(dt_, fn, "dt", {}, &dt);
  for (int i = 0; i < TR_NPHI; ++i) inv_gamma[i] = 1 / gamma[i];
  if (span && !tr_mrac_gamma_uniform(gamma)) fail(fn, "gamma", "must be uniform (gamma_i all equal) on the span path");
  if (span && blocks)
    for (int j = 0; j < TR_NTHETA_COLS; ++j)
      for (int i = 0; i < TR_NPHI; ++i)
        if (((i < TR_NPHI_TRAN) != (j < 3)) && (law46 ? th[i + TR_NPHI * j] != tb[i + TR_NPHI * j] : th[i + TR_NPHI * j] != 0))
          fail(fn, "theta_hat", "must be zero off the D-19 blocks (less theta_bar for (46)) with blocks=True");
  tr_mrac_invariants iv;
  tr_mrac_work wk;
  tr_mrac_step_invariants(e, P, M, sigma, p, &iv);
  if (!law46) {
    if (span) {
      casadi_real delta[2] = {0, 0}, w;
      tr_mrac_span_rk4_47(gamma[0], iv.c_emod, dt, delta);
      tr_mrac_span_rebuild_47(block, th, tb, phi, iv.a, delta, inv_gamma[0], next, &w);
    } else {
      tr_mrac_rk4_47(block, th, phi, gamma, &iv, dt, next, &wk);
    }
    return store(next, {TR_NPHI, TR_NTHETA_COLS});
  }
  const casadi_real s0 = tr_mrac_gain_weight(block, th, tb, inv_gamma);
  casadi_real h_min, s_end;
  if (span) {
    casadi_real w[TR_NTHETA_COLS], u[TR_NTHETA_COLS], delta[3] = {0, 0, 0};
    tr_mrac_span sp;
    tr_mrac_adaptive_w(th, tb, phi, w);  // -w = Phi^T dTheta, as the controller has it
    for (int j = 0; j < TR_NTHETA_COLS; ++j) u[j] = -w[j];
    tr_mrac_span_gram(block, s0, u, phi, gamma[0], iv.a, iv.b, &sp);
    h_min = tr_mrac_span_rk4_46(&sp, h_max, &iv, dt, delta);
    std::copy(th, th + TR_NTHETA, next);
    tr_mrac_span_rebuild_46(block, next, tb, phi, iv.a, iv.b, delta);
  } else {
    h_min = tr_mrac_rk4_46(block, th, s0, phi, tb, gamma, inv_gamma, h_max, &iv, dt, next, &s_end, &wk);
  }
  return py::make_tuple(store(next, {TR_NPHI, TR_NTHETA_COLS}), store(&h_min, {}));
}

}  // namespace

void bind_allocation(py::module_& m) {
  for (const bool span : {false, true}) {
    const char* how = span ? "through the span path of a uniform Gamma (cpp/tr_mrac_step.c, D-35; what the controller "
                             "runs when every gamma_i is equal)"
                           : "through the structured loops of cpp/tr_mrac_step.c (what the controller runs for a "
                             "general diagonal Gamma)";
    m.def(span ? "mrac_rk4_span" : "mrac_rk4_structured",
          [span](py::handle th, py::handle e, py::handle phi, py::handle tb, py::handle P, py::handle M, py::handle g,
                 py::handle h, py::handle s, py::handle p, py::handle dt, bool blocks) {
            return mrac_step(true, span, blocks, th, e, phi, tb, P, M, g, h, s, p, dt);
          },
          py::arg("theta_hat"), py::arg("e"), py::arg("phi"), py::arg("theta_bar"), py::arg("P"), py::arg("M"),
          py::arg("gamma"), py::arg("h_max"), py::arg("sigma"), py::arg("p"), py::arg("dt"), py::arg("blocks") = false,
          (std::string("mrac_rk4 ") + how + "; blocks: only the D-19 blocks adapt.").c_str());
    m.def(span ? "emod_rk4_span" : "emod_rk4_structured",
          [span](py::handle th, py::handle e, py::handle phi, py::handle P, py::handle g, py::handle s, py::handle dt,
                 bool blocks) {
            return mrac_step(false, span, blocks, th, e, phi, py::none(), P, py::none(), g, py::none(), s, py::none(), dt);
          },
          py::arg("theta_hat"), py::arg("e"), py::arg("phi"), py::arg("P"), py::arg("gamma"), py::arg("sigma"),
          py::arg("dt"), py::arg("blocks") = false,
          (std::string("emod_rk4 ") + how + "; blocks: only the D-19 blocks adapt.").c_str());
  }
  m.def("allocate", &allocate, py::arg("u"), py::arg("Lx"), py::arg("Ly"), py::arg("Lz"), py::arg("kT"),
        py::arg("equal_tilt"),
        "Thrusts T (4,) N and tilts alpha (4,) rad realizing u (5,) = [u5, u1, u2, u3, u4].\n\n"
        "equal_tilt=False: Theorem 4.2, (30)-(32), reproduces any u exactly.\n"
        "equal_tilt=True: Theorem 4.3, (34)-(35); minimizes |A(alpha) T - Q^+ u| (errata 11).");
  m.def("allocate_locked", &allocate_locked, py::arg("u"), py::arg("Lx"), py::arg("Ly"), py::arg("Lz"),
        py::arg("kT"),
        "The locked allocation (alloc 'locked', the conventional quadcopter): alpha = 0 exactly and T solving\n"
        "the rows [F_z, M_x, M_y, M_z] of Q A(0) T = u (the F_x demand u5 cannot be realized and is ignored;\n"
        "T is not saturated; cpp/tr_allocation.c). Returns (T (4,), alpha (4,)).");
  m.def("allocate_bounded", &allocate_bounded, py::arg("u"), py::arg("Lx"), py::arg("Ly"), py::arg("Lz"),
        py::arg("kT"), py::arg("T_max"),
        "Equal tilts alpha = atan2(u5, u1) and T = argmin |Q A(alpha) T - u| with 0 <= T <= T_max\n"
        "(bounded least squares, four unknowns, cpp/tr_allocation.c over cpp/tr_bvls.c; a demand far beyond\n"
        "saturation is scaled down along its direction first). Returns (T (4,), alpha (4,)).");
}

}  // namespace tr
