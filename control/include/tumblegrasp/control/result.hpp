#pragma once
/// \file
/// Status codes of the controllers' real-time calls, in the project's convention
/// (tumblegrasp/core/status.hpp: zero is success, positive values are warnings whose outputs are
/// valid, negative values are errors; an error's outputs are not written unless the call's comment
/// says so). `is_ok(r)` and `is_error(r)` test them.

#include "tumblegrasp/core/status.hpp"

namespace tumblegrasp::control {

enum class Result : int {
  Ok = 0,
  /// TargetEkf::update: the measurement failed the chi-square gate; counted, not applied.
  RejectedOutlier = 1,
  /// TargetEkf::update: the capture time lies before the last applied measurement; not applied.
  RejectedStale = 2,
  /// TargetEkf::update: the filter had rejected TargetEkfConfig::reinitialize_after measurements
  /// in a row (it had diverged, e.g. started from an outlier) and restarted from this one; the
  /// estimate is valid.
  Reinitialized = 3,
  /// A NaN/inf value, a wrong size, or a time that goes backwards.
  ErrorInvalidInput = -1,
  /// A call that needs initialize()/start() first.
  ErrorNotInitialized = -2,
  /// A matrix that must be positive definite is not (singular configuration, bad covariance).
  ErrorNumerical = -3,
};

constexpr const char* to_string(Result r) noexcept {
  switch (r) {
    case Result::Ok: return "Ok";
    case Result::RejectedOutlier: return "RejectedOutlier";
    case Result::RejectedStale: return "RejectedStale";
    case Result::Reinitialized: return "Reinitialized";
    case Result::ErrorInvalidInput: return "ErrorInvalidInput";
    case Result::ErrorNotInitialized: return "ErrorNotInitialized";
    case Result::ErrorNumerical: return "ErrorNumerical";
  }
  return "Unknown";
}

using tumblegrasp::is_error;
using tumblegrasp::is_ok;

}  // namespace tumblegrasp::control
