// tiltmrac.Controller, Measurement, Reference, Command: the C control step from Python.
//
// Measurement and Reference expose their arrays as writable NumPy views of the C
// structs, and step() returns the controller's own Command (overwritten by the next
// step; .copy() keeps one), so a step costs no allocation beyond the Python call.
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "controller.hpp"
#include "kernel_call.hpp"

namespace tr {
namespace {

// A real-valued field of a C struct: name, offset, shape (rows, cols; cols = 0 for a vector,
// rows = 0 for a scalar). Matrices of tr_params are row-major.
struct Field {
  const char* name;
  size_t offset;
  py::ssize_t rows, cols;
  bool optional;
  py::ssize_t numel() const { return rows == 0 ? 1 : rows * (cols == 0 ? 1 : cols); }
};

// The tables of generated/tr_interface.h (derive/interface.py), one Field per real field.
#define TR_PARAM_FIELD_(f, r, c, opt) Field{#f, offsetof(tr_params, f), r, c, opt != 0},
#define TR_MEAS_FIELD_(f, r, c) Field{#f, offsetof(tr_meas, f), r, c, false},
#define TR_REF_FIELD_(f, r, c) Field{#f, offsetof(tr_ref, f), r, c, false},
#define TR_CMD_FIELD_(f, r, c) Field{#f, offsetof(tr_cmd, f), r, c, false},
const std::vector<Field> kParamFields = {TR_PARAMS_REAL_FIELDS(TR_PARAM_FIELD_)};
const std::vector<Field> kMeasFields = {TR_MEAS_REAL_FIELDS(TR_MEAS_FIELD_)};
const std::vector<Field> kRefFields = {TR_REF_REAL_FIELDS(TR_REF_FIELD_)};
const std::vector<Field> kCmdFields = {TR_CMD_REAL_FIELDS(TR_CMD_FIELD_)};
#undef TR_PARAM_FIELD_
#undef TR_MEAS_FIELD_
#undef TR_REF_FIELD_
#undef TR_CMD_FIELD_

casadi_real* at(void* base, const Field& f) {
  return reinterpret_cast<casadi_real*>(static_cast<char*>(base) + f.offset);
}

// The expected type of a field, for messages: "a real number" or "a real array of shape (3,)".
std::string expected(const Field& f) {
  if (f.rows == 0) return "a real number (float or int)";
  return "a real array (floats or ints) of shape (" + std::to_string(f.rows) +
         (f.cols ? ", " + std::to_string(f.cols) : std::string(",")) + ")";
}

// Any real array-like of the field's exact shape (lists allowed), copied row-major. Only real
// numbers are values: a str ("2"), None, a bool or an array of them is a TypeError naming the
// field and the type expected (NumPy would turn "2" into 2.0 and None into NaN).
void assign(const char* what, const Field& f, py::handle value, void* base) {
  const std::string name = f.name;
  py::array raw;
  try {
    raw = py::array::ensure(value);
  } catch (const py::error_already_set&) {
  }
  const char kind = raw ? raw.dtype().kind() : 'O';
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw py::type_error(std::string(what) + ": '" + name + "' must be " + expected(f) + ", got " +
                         std::string(py::str(py::type::of(value).attr("__name__"))) +
                         (py::isinstance<py::array>(value) ? " of dtype " + std::string(py::str(raw.dtype())) : ""));
  py::array_t<double, py::array::c_style | py::array::forcecast> a;
  try {
    a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(raw);
  } catch (const py::error_already_set&) {
  }
  if (!a) throw py::value_error(std::string(what) + ": '" + name + "' is not a real array");
  std::vector<py::ssize_t> want;
  if (f.rows) want.push_back(f.rows);
  if (f.cols) want.push_back(f.cols);
  bool ok = a.ndim() == static_cast<py::ssize_t>(want.size());
  for (size_t i = 0; ok && i < want.size(); ++i) ok = a.shape(i) == want[i];
  if (!ok) {
    std::string shape = "(";
    for (size_t i = 0; i < want.size(); ++i) shape += std::to_string(want[i]) + (want.size() == 1 ? "," : (i + 1 < want.size() ? ", " : ""));
    throw py::value_error(std::string(what) + ": '" + name + "' must have shape " + shape + ")");
  }
  const double* src = a.data();
  casadi_real* dst = at(base, f);
  for (py::ssize_t i = 0; i < f.numel(); ++i) {
    if (!std::isfinite(src[i])) throw py::value_error(std::string(what) + ": '" + name + "' contains a non-finite value");
    dst[i] = static_cast<casadi_real>(src[i]);
  }
}

int32_t enum_value(const py::dict& d, const char* key, const std::vector<std::string>& names) {
  if (!d.contains(key)) throw py::value_error(std::string("controller parameters: missing '") + key + "'");
  const std::string v = py::str(d[key]);
  for (size_t i = 0; i < names.size(); ++i)
    if (v == names[i]) return static_cast<int32_t>(i);
  std::string all;
  for (auto& n : names) all += " '" + n + "'";
  throw py::value_error(std::string("controller parameters: '") + key + "' must be one of" + all + ", got '" + v + "'");
}

}  // namespace

// The tr_params of a dict (runtime/params.py); also used by the simulation (cpp/sim/bind_sim.cpp).
tr_params params_from(const py::dict& d) {
  tr_params p{};
  for (auto item : d) {
    const std::string key = py::str(item.first);
    bool known = false;
#define TR_KNOWN_(name, ctype) known = known || key == #name;
    TR_PARAMS_ENUM_FIELDS(TR_KNOWN_)
#undef TR_KNOWN_
    for (auto& f : kParamFields) known = known || key == f.name;
    if (!known) throw py::value_error("controller parameters: unknown key '" + key + "'");
  }
  for (auto& f : kParamFields) {
    if (!d.contains(f.name)) {
      if (f.optional) continue;
      throw py::value_error(std::string("controller parameters: missing '") + f.name + "'");
    }
    assign("controller parameters", f, d[f.name], &p);
  }
#define TR_ENUM_(name, ctype) p.name = enum_value(d, #name, {TR_CHOICES_##name});  // in ctype order
  TR_PARAMS_ENUM_FIELDS(TR_ENUM_)
#undef TR_ENUM_
  return p;
}

namespace {

template <typename S>
void fill_from_kwargs(S& s, const std::vector<Field>& fields, const char* what, const py::kwargs& kw) {
  for (auto item : kw) {
    const std::string key = py::str(item.first);
    const Field* hit = nullptr;
    for (auto& f : fields)
      if (key == f.name) hit = &f;
    if (!hit) throw py::value_error(std::string(what) + ": unknown field '" + key + "'");
    assign(what, *hit, item.second, &s);
  }
}

// A writable (or read-only) NumPy view of one array field, kept alive by its owner.
py::array view(py::handle owner, casadi_real* data, py::ssize_t n, bool writable = true) {
  py::array_t<casadi_real> a({n}, {static_cast<py::ssize_t>(sizeof(casadi_real))}, data, owner);
  if (!writable) py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return std::move(a);
}

template <typename S>
void bind_struct(py::class_<S>& cls, const std::vector<Field>& fields, const char* what) {
  cls.def(py::init([what, &fields](const py::kwargs& kw) {
        S s{};
        fill_from_kwargs(s, fields, what, kw);
        return s;
      }),
      "Fields may be given by keyword; arrays are writable views of the C struct.");
  for (const Field& f : fields) {
    if (f.rows == 0) {
      cls.def_property(
          f.name, [f](S& s) { return static_cast<double>(*at(&s, f)); },
          [f, what](S& s, double v) { *at(&s, f) = static_cast<casadi_real>(v); });
    } else {
      cls.def_property(
          f.name, [f](py::object self) { return view(self, at(&self.cast<S&>(), f), f.numel()); },
          [f, what](S& s, py::handle v) { assign(what, f, v, &s); });
    }
  }
}

#define TR_STATUS_NAME_(flag, bit) {bit, #flag},
const std::vector<std::pair<int32_t, const char*>> kStatusNames = {TR_STATUS_BITS(TR_STATUS_NAME_)};
#undef TR_STATUS_NAME_

// {name: {lo, hi, lo_open, hi_open, scope, unit, why}} of every field with a range (the C table).
py::dict param_ranges() {
  py::dict out;
  static const char* scopes[] = {"none", "entries", "diagonal"};
  for (int code = 1; *tr_controller_field_name(code); ++code) {
    const tr_param_range r = tr_controller_field_range(code);
    if (r.scope == TR_RANGE_NONE) continue;
    out[tr_controller_field_name(code)] =
        py::dict(py::arg("lo") = static_cast<double>(r.lo), py::arg("hi") = static_cast<double>(r.hi),
                 py::arg("lo_open") = static_cast<bool>(r.lo_open), py::arg("hi_open") = static_cast<bool>(r.hi_open),
                 py::arg("scope") = scopes[r.scope], py::arg("unit") = r.unit, py::arg("why") = r.why);
  }
  return out;
}

}  // namespace

void bind_controller(py::module_& m) {
  py::class_<tr_meas> meas(m, "Measurement", py::module_local(), "Measurements of one sample (tr_meas; fields: derive/interface.py, the stub).");
  bind_struct(meas, kMeasFields, "Measurement");
  py::class_<tr_ref> ref(m, "Reference", py::module_local(), "Reference of one sample (tr_ref; fields: derive/interface.py, the stub).");
  bind_struct(ref, kRefFields, "Reference");

  py::class_<tr_cmd> cmd(m, "Command", py::module_local(),
                         "One step's command (tr_cmd; fields: derive/interface.py, the stub), read-only; ok, "
                         "flags(), copy().");
  for (const Field& f : kCmdFields) {
    if (f.rows == 0)
      cmd.def_property_readonly(f.name, [f](tr_cmd& c) { return static_cast<double>(*at(&c, f)); });
    else
      cmd.def_property_readonly(f.name, [f](py::object s) { return view(s, at(&s.cast<tr_cmd&>(), f), f.numel(), false); });
  }
  cmd      .def_readonly("status", &tr_cmd::status)
      .def_property_readonly("ok", [](const tr_cmd& c) { return (c.status & TR_ERR_MASK) == 0; })
      .def("flags", [](const tr_cmd& c) {
        py::list out;
        for (auto& [bit, name] : kStatusNames)
          if (c.status & bit) out.append(name);
        return out;
      }, "Names of the status bits set.")
      .def("copy", [](const tr_cmd& c) { return c; }, "A copy that the next step does not overwrite.");
  for (auto& [bit, name] : kStatusNames) m.attr((std::string("STATUS_") + name).c_str()) = bit;
  m.attr("STATUS_ERROR_MASK") = TR_ERR_MASK;
  m.attr("PARAM_RANGES") = param_ranges();
  m.def("check_params", [](const py::dict& d) -> py::object {
        const tr_params p = params_from(d);
        auto scratch = std::make_unique<tr_controller>();
        const int bad = tr_controller_init(scratch.get(), &p);
        if (!bad) return py::none();
        return py::make_tuple(tr_controller_field_name(bad), Controller::invalid_reason(p, bad));
      }, py::arg("params"),
      "None if Controller(params) accepts params, else (field, reason): the rules of tr_controller_init "
      "(ranges in PARAM_RANGES, then the structural ones). Type and shape errors raise as in Controller.");

  py::class_<Controller>(m, "Controller", py::module_local(),
                         "The control step of the paper's Fig. 2 (cpp/tr_controller.c).\n\n"
                         "Controller(params): params is the dict of tiltmrac.runtime.params.load(); the keys are the\n"
                         "fields of tr_params, law in {'none','mrac','emod'}, alloc in {'independent','equal','bounded',\n"
                         "'locked'} ('locked': every tilt 0, the conventional quadcopter), adapt in {'blocks','full'}.")
      .def(py::init([](const py::dict& d) {
             try {
               return Controller(params_from(d));
             } catch (const std::invalid_argument& e) {
               throw py::value_error(e.what());
             }
           }),
           py::arg("params"))
      .def("step", [](Controller& c, double t, const tr_meas& meas, const tr_ref& ref) -> const tr_cmd& {
             return c.step(t, meas, ref);
           },
           py::arg("t"), py::arg("meas"), py::arg("ref"), py::return_value_policy::reference_internal,
           "One step at time t (s): returns the controller's Command (overwritten by the next step).")
      .def_property_readonly("theta_hat", [](const Controller& c) {
        py::array_t<double> out({TR_NPHI, TR_NTHETA_COLS});
        auto v = out.mutable_unchecked<2>();
        for (int i = 0; i < TR_NPHI; ++i)
          for (int j = 0; j < TR_NTHETA_COLS; ++j) v(i, j) = static_cast<double>(c.state().theta_hat[i + TR_NPHI * j]);
        return out;
      }, "Theta_hat (39, 6), a copy.")
      .def_property_readonly("P", [](const Controller& c) {
        py::array_t<double> out({TR_NE, TR_NE});
        auto v = out.mutable_unchecked<2>();
        for (int i = 0; i < TR_NE; ++i)
          for (int j = 0; j < TR_NE; ++j) v(i, j) = static_cast<double>(c.state().par.P[i + TR_NE * j]); // column-major
        return out;
      }, "P of (40) the controller uses (12, 12).")
      .def_property_readonly("steps", [](const Controller& c) { return c.state().steps; });
}

}  // namespace tr
