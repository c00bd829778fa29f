// tiltmrac.kernels.Flight: the C flight simulation (cpp/sim/tr_sim.c) from Python.
//
// Flight(config, params, ref): config is the dict of tr_sim_config fields that
// tiltmrac.runtime.sim.flight builds from a scenario, params the controller's
// tr_params dict, ref the (n, 15) reference of every control step. run(n) returns
// the log rows of up to n control steps as an (rows, 65) float64 array whose
// columns are Flight.COLUMNS (docs/simulation.md).
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "controller.hpp"
#include "kernel_call.hpp"

extern "C" {
#include "tr_sim.h"
}

namespace tr {
namespace {

struct SimField {
  const char* name;
  size_t offset;
  py::ssize_t n;  // number of doubles
};

#define TR_SF(f, n) SimField{#f, offsetof(tr_sim_config, f), n}
const std::vector<SimField> kSimFields = {
    TR_SF(m_f, 1),           TR_SF(r_f, 3),          TR_SF(I_f, 9),           TR_SF(m_p, 1),
    TR_SF(J, 3),             TR_SF(Lx, 1),           TR_SF(Ly, 1),            TR_SF(Lz, 1),
    TR_SF(k, 1),             TR_SF(kT, 1),           TR_SF(g, 1),             TR_SF(T_max, 1),
    TR_SF(motor_tau, 1),     TR_SF(hover_fraction, 1), TR_SF(servo_rate_max, 1), TR_SF(servo_wn, 1),
    TR_SF(servo_offset, 4),  TR_SF(servo_resolution, 1), TR_SF(servo_limit, 1), TR_SF(rope_length, 1),
    TR_SF(rope_k, 1),        TR_SF(rope_c, 1),       TR_SF(rope_attach, 3),   TR_SF(cart_mass, 1),
    TR_SF(cart_p0, 2),       TR_SF(hitch_height, 1), TR_SF(c_rr, 1),          TR_SF(mocap_period, 1),
    TR_SF(pos_noise, 1),     TR_SF(delay, 1),        TR_SF(att_noise, 1),     TR_SF(rate_noise, 1),
    TR_SF(q0, 6),            TR_SF(qdot0, 6)};
#undef TR_SF
const char* kIntFields[] = {"pwm_quadratic", "substeps", "seed"};

struct StateSlot {
  const char* name;
  int offset, n;
};
const StateSlot kStateSlots[] = {{"q", TR_SIM_Y_Q, 6},         {"u", TR_SIM_Y_U, 6},
                                 {"T", TR_SIM_Y_T, 4},         {"alpha", TR_SIM_Y_ALPHA, 4},
                                 {"alpha_dot", TR_SIM_Y_ALPHAD, 4}, {"Omega", TR_SIM_Y_OMEGA, 4},
                                 {"cart", TR_SIM_Y_CART, 2},   {"cart_v", TR_SIM_Y_CARTV, 2}};

std::vector<std::string> column_names() {
  std::vector<std::string> c = {"t"};
  const char* axes[6] = {"x", "y", "z", "phi", "theta", "psi"};
  for (const char* prefix : {"q_", "qdot_", "q_ref_"})
    for (const char* a : axes) c.push_back(std::string(prefix) + a);
  for (int i = 1; i <= 12; ++i) c.push_back("e_" + std::to_string(i));
  for (const char* n : {"h", "V", "dtheta_norm", "u_Fx", "u_Fz", "u_Mx", "u_My", "u_Mz"}) c.push_back(n);
  for (const char* prefix : {"T_cmd_", "alpha_cmd_", "T_", "alpha_"})
    for (int i = 1; i <= 4; ++i) c.push_back(prefix + std::to_string(i));
  for (const char* n : {"F_cmd_x", "F_cmd_y", "F_cmd_z", "F_x", "F_y", "F_z", "rope_tension", "cart_x", "cart_y",
                        "status"})
    c.push_back(n);
  return c;
}

double number(const py::dict& d, const char* key) {
  if (!d.contains(key)) throw py::value_error(std::string("simulation config: missing '") + key + "'");
  py::handle v = d[key];
  if (py::isinstance<py::bool_>(v) || !(py::isinstance<py::float_>(v) || py::isinstance<py::int_>(v)))
    throw py::value_error(std::string("simulation config: '") + key + "' is not a number");
  return v.cast<double>();
}

tr_sim_config config_from(const py::dict& d) {
  tr_sim_config c{};
  for (auto item : d) {
    const std::string key = py::str(item.first);
    bool known = false;
    for (auto& f : kSimFields) known = known || key == f.name;
    for (const char* f : kIntFields) known = known || key == f;
    if (!known) throw py::value_error("simulation config: unknown key '" + key + "'");
  }
  for (auto& f : kSimFields) {
    if (!d.contains(f.name)) throw py::value_error(std::string("simulation config: missing '") + f.name + "'");
    auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(d[f.name]);
    if (!a || a.size() != f.n)
      throw py::value_error(std::string("simulation config: '") + f.name + "' must hold " + std::to_string(f.n) +
                            " number(s)");
    double* dst = reinterpret_cast<double*>(reinterpret_cast<char*>(&c) + f.offset);
    for (py::ssize_t i = 0; i < f.n; ++i) {
      if (!std::isfinite(a.data()[i]))
        throw py::value_error(std::string("simulation config: '") + f.name + "' contains a non-finite value");
      dst[i] = a.data()[i];
    }
  }
  c.pwm_quadratic = static_cast<int32_t>(number(d, "pwm_quadratic"));
  c.substeps = static_cast<int32_t>(number(d, "substeps"));
  const double seed = number(d, "seed");
  if (seed < 0) throw py::value_error("simulation config: 'seed' must be >= 0");
  c.seed = static_cast<uint64_t>(seed);
  return c;
}

const char* failure_name(int32_t f) {
  switch (f) {
    case TR_SIM_GROUND: return "ground";
    case TR_SIM_DIVERGED: return "diverged";
    case TR_SIM_ATTITUDE: return "attitude";
    default: return nullptr;
  }
}

// The simulation and the reference it reads (kept alive together).
struct Flight {
  std::unique_ptr<tr_sim> sim{new tr_sim()};
  py::array_t<double> ref;
};

py::array slice(const double* y, py::ssize_t n) {
  py::array_t<double> out(n);
  std::copy(y, y + n, out.mutable_data());
  return std::move(out);
}

}  // namespace

tr_params params_from(const py::dict& d);

void bind_sim(py::module_& m) {
  py::class_<Flight>(m, "Flight", py::module_local(),
                     "The flight simulation of docs/simulation.md (cpp/sim/tr_sim.c): plant, actuators, rope, cart,\n"
                     "sensors and the controller, at substeps plant RK4 steps per control period.\n\n"
                     "Flight(config, params, ref): config the tr_sim_config dict, params the controller's tr_params\n"
                     "dict, ref (n, 15) float64: per control step r, r_dot, r_ddot (3 each), theta and its two rates,\n"
                     "psi and its two rates.")
      .def(py::init([](const py::dict& config, const py::dict& params, py::array_t<double, py::array::c_style> ref) {
             if (ref.ndim() != 2 || ref.shape(1) != 15) throw py::value_error("Flight: ref must have shape (n, 15)");
             for (py::ssize_t i = 0; i < ref.size(); ++i)
               if (!std::isfinite(ref.data()[i])) throw py::value_error("Flight: ref contains a non-finite value");
             auto f = std::make_unique<Flight>();
             f->ref = py::array_t<double>(ref.request());  // a private copy
             std::copy(ref.data(), ref.data() + ref.size(), f->ref.mutable_data());
             const tr_sim_config cfg = config_from(config);
             const tr_params par = params_from(params);
             int ctrl_code = 0;
             const char* message = nullptr;
             const int rc = tr_sim_init(f->sim.get(), &cfg, &par, f->ref.data(), static_cast<int32_t>(ref.shape(0)),
                                        &ctrl_code, &message);
             if (rc == -1) throw py::value_error(std::string("simulation config: ") + message);
             if (rc == -2)
               throw py::value_error(std::string("controller parameters: invalid '") +
                                     tr_controller_field_name(ctrl_code) + "'");
             return f;
           }),
           py::arg("config"), py::arg("params"), py::arg("ref"))
      .def("run", [](Flight& f, int32_t n) {
             if (n < 0) throw py::value_error("Flight.run: n must be >= 0");
             std::vector<double> buf(static_cast<size_t>(n) * TR_SIM_NCOL);
             int32_t rows;
             {
               py::gil_scoped_release release;
               rows = tr_sim_run(f.sim.get(), n, buf.data());
             }
             py::array_t<double> out({static_cast<py::ssize_t>(rows), static_cast<py::ssize_t>(TR_SIM_NCOL)});
             std::copy(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(rows) * TR_SIM_NCOL, out.mutable_data());
             return out;
           },
           py::arg("n"), "Run up to n control steps; returns their log rows (rows, 65).")
      .def("hold", [](Flight& f, py::array_t<double, py::array::c_style | py::array::forcecast> T_ss,
                      py::array_t<double, py::array::c_style | py::array::forcecast> goal, int32_t n) {
             if (T_ss.size() != 4 || goal.size() != 4) throw py::value_error("Flight.hold: T_ss and goal must be (4,)");
             f.sim->controller_on = 0;
             tr_sim_hold(f.sim.get(), T_ss.data(), goal.data(), n);
           },
           py::arg("T_ss"), py::arg("goal"), py::arg("n"),
           "Without the controller: hold steady thrusts T_ss (4,) N and servo goals (4,) rad for n plant steps.")
      .def_property_readonly("t", [](const Flight& f) { return f.sim->t; }, "Plant time (s).")
      .def_property_readonly("steps", [](const Flight& f) { return f.sim->step; }, "Control steps done.")
      .def_property_readonly("n_ref", [](const Flight& f) { return f.sim->n_ref; })
      .def_property_readonly("failure", [](const Flight& f) -> py::object {
             const char* n = failure_name(f.sim->failure);
             return n ? py::object(py::str(n)) : py::object(py::none());
           }, "None while flying; 'ground', 'diverged' or 'attitude' once a run stopped.")
      .def_property_readonly("state", [](const Flight& f) {
             py::dict d;
             for (auto& st : kStateSlots) d[st.name] = slice(f.sim->y + st.offset, st.n);
             return d;
           }, "Plant state copies: q (6,), u (6,) [v_A inertial; omega body], T, alpha, alpha_dot, Omega (4,), "
              "cart, cart_v (2,).")
      .def("set_state", [](Flight& f, const py::kwargs& kw) {
             double y[TR_SIM_NY];
             std::copy(f.sim->y, f.sim->y + TR_SIM_NY, y);
             for (auto item : kw) {
               const std::string key = py::str(item.first);
               const StateSlot* slot = nullptr;
               for (auto& st : kStateSlots)
                 if (key == st.name) slot = &st;
               if (!slot) throw py::value_error("Flight.set_state: unknown field '" + key + "'");
               auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(item.second);
               if (!a || a.size() != slot->n)
                 throw py::value_error("Flight.set_state: '" + key + "' must hold " + std::to_string(slot->n) + " numbers");
               for (py::ssize_t i = 0; i < slot->n; ++i) {
                 if (!std::isfinite(a.data()[i])) throw py::value_error("Flight.set_state: '" + key + "' is not finite");
                 y[slot->offset + i] = a.data()[i];
               }
             }
             tr_sim_set_state(f.sim.get(), y);
           }, "Overwrite parts of the plant state by the names of `state` (q, u, T, alpha, ...).")
      .def("rope_tension", [](const Flight& f) {
             double n[3];
             return tr_sim_rope(f.sim.get(), f.sim->y, n);
           }, "Rope tension (N) at the current state.");
  py::list names;
  for (const std::string& n : column_names()) names.append(py::str(n));
  m.attr("Flight").attr("COLUMNS") = py::tuple(names);
  // the simulator's fixed limits, checked by the scenario loader (runtime/sim/scenario.py)
  m.attr("Flight").attr("MAX_STEPS") = py::int_(TR_SIM_MAX_STEPS);
  m.attr("Flight").attr("MAX_DELAY_PERIODS") = py::int_(TR_SIM_MAX_DELAY_PERIODS);
}

}  // namespace tr
