#include "run_log.hpp"

#include <cstdio>

#include "tumblegrasp/core/number_text.hpp"

namespace tumblegrasp::simulation::detail {

std::string fmt(double v) {
  return number_text(v, kDigitsRecord);
}

void RunLog::event(double t, const std::string& kind, const std::string& detail) {
  rec_.events.push_back({t, kind, detail});
}

void RunLog::fail(double t, const std::string& why, const std::string& detail) {
  RunOutcome& out = rec_.outcome;
  out.failure = why;
  std::string d = why + ": " + detail;
  if (out.torque_saturated_steps > 0)
    d += " (torques clipped to the effort limits in " + std::to_string(out.torque_saturated_steps) +
         " steps from t = " + fmt(first_saturation_) + " s)";
  out.failure_detail = d;
  event(t, "failure", d);
}

void RunLog::count_saturated_step(double t, const char* controller) {
  RunOutcome& out = rec_.outcome;
  if (out.torque_saturated_steps == 0) {
    first_saturation_ = t;
    event(t, "torque_saturation", std::string(controller) + " torques clipped to the effort limits");
  }
  ++out.torque_saturated_steps;
}

}  // namespace tumblegrasp::simulation::detail
