#pragma once
/// \file
/// Status codes of every real-time call of the synthesizer (select, start, evaluate, reference), in
/// the project's convention (tumblegrasp/core/status.hpp): zero is success, positive values are
/// warnings whose outputs are valid, negative values are errors; `is_ok(r)` and `is_error(r)` test
/// them. The numeric values are part of the C ABI (tumblegrasp_c.h repeats them) and never change.

#include "tumblegrasp/core/status.hpp"

namespace tumblegrasp::synthesizer {

enum class Result : int {
  Ok = 0,
  /// evaluate(): t lies after the end of the phase; the outputs hold the final rest state.
  Finished = 1,
  /// select(): the query lies outside the covered region; the nearest usable entry is returned.
  OutsideCoverage = 2,
  /// A NaN/inf value, a null pointer or a size that does not match the object.
  ErrorInvalidInput = -1,
  /// evaluate() before a successful start().
  ErrorNotStarted = -2,
  /// The plan needs more B-spline parameters than the capacity fixed at construction.
  ErrorCapacity = -3,
  /// A time before the start of the phase, or a query farther than TableOptions::max_distance.
  ErrorOutOfRange = -4,
  /// select(): the table holds no usable (feasible) entry.
  ErrorNoUsableEntry = -5,
  /// start()/evaluate(): the synthesized trajectory leaves the joint limits; see LimitCheck for the
  /// joint and time. The outputs are still filled (for diagnosis or a deliberate decision by the
  /// caller) and every evaluate() repeats the code, so the violation cannot go unnoticed.
  ErrorLimitViolation = -6,
  /// select(): the key's norm exceeds the tumble-rate limit the database was planned for
  /// (TableOptions::max_key_norm): no entry covers it, nearest or not.
  ErrorBeyondTumbleLimit = -7,
};

/// Short English name of a status code, e.g. "ErrorLimitViolation". Never null.
constexpr const char* to_string(Result r) noexcept {
  switch (r) {
    case Result::Ok: return "Ok";
    case Result::Finished: return "Finished";
    case Result::OutsideCoverage: return "OutsideCoverage";
    case Result::ErrorInvalidInput: return "ErrorInvalidInput";
    case Result::ErrorNotStarted: return "ErrorNotStarted";
    case Result::ErrorCapacity: return "ErrorCapacity";
    case Result::ErrorOutOfRange: return "ErrorOutOfRange";
    case Result::ErrorNoUsableEntry: return "ErrorNoUsableEntry";
    case Result::ErrorLimitViolation: return "ErrorLimitViolation";
    case Result::ErrorBeyondTumbleLimit: return "ErrorBeyondTumbleLimit";
  }
  return "Unknown";
}

using tumblegrasp::is_error;
using tumblegrasp::is_ok;

}  // namespace tumblegrasp::synthesizer
