// tr::Controller: the C control step (tr_controller.h) as a C++ class for the companion computer.
#pragma once

#include <charconv>
#include <cstdio>
#include <stdexcept>
#include <string>

extern "C" {
#include "tr_controller.h"
}

namespace tr {

class Controller {
 public:
  // Validates the parameters; throws std::invalid_argument "controller parameter 'NAME': REASON"
  // (invalid_reason).
  explicit Controller(const tr_params& params) {
    const int bad = tr_controller_init(&state_, &params);
    if (bad)
      throw std::invalid_argument(std::string("controller parameter '") + tr_controller_field_name(bad) + "': " +
                                  invalid_reason(params, bad));
  }

  // Why tr_controller_init refused field code bad: its range and the offending entry when that is
  // what failed, else its rule (tr_param_range.rule).
  static std::string invalid_reason(const tr_params& params, int bad) {
    int entry = -1;
    casadi_real value = 0;
    const tr_param_range r = tr_controller_field_range(bad);
    if (tr_controller_check_ranges(&params, &entry, &value) != bad) return std::string("must ") + r.rule;
    char shortest[32] = {0}, got[64];   // the shortest text that reads back as the value (as Python's repr)
    std::to_chars(shortest, shortest + sizeof shortest - 1, static_cast<double>(value));
    if (entry < 0)
      std::snprintf(got, sizeof got, "got %s", shortest);
    else
      std::snprintf(got, sizeof got, "entry %d (row-major) is %s", entry, shortest);
    char buf[320];
    std::snprintf(buf, sizeof buf, "must be%s in %c%.6g, %.6g%c%s%s (%s), %s",
                  r.scope == TR_RANGE_DIAGONAL ? ", on its diagonal," : "", r.lo_open ? '(' : '[', static_cast<double>(r.lo), static_cast<double>(r.hi),
                  r.hi_open ? ')' : ']', r.unit[0] ? " " : "", r.unit, r.why, got);
    return buf;
  }

  // One step; the command is finite and saturated whatever the status says.
  const tr_cmd& step(double t, const tr_meas& meas, const tr_ref& ref) {
    tr_controller_step(&state_, static_cast<casadi_real>(t), &meas, &ref, &cmd_);
    return cmd_;
  }

  const tr_cmd& last() const { return cmd_; }
  const tr_controller& state() const { return state_; }

 private:
  tr_controller state_{};
  tr_cmd cmd_{};
};

}  // namespace tr
