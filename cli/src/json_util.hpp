#pragma once
// Small JSON helpers shared by the model, db and lookup commands.
#include <Eigen/Core>
#include <cmath>
#include <nlohmann/json.hpp>

#include "tumblegrasp/dynamics/spatial.hpp"
#include "tumblegrasp/synthesizer/entry.hpp"

namespace tumblegrasp::cli::js {

/// A number, or null for NaN/inf (JSON has no NaN).
inline nlohmann::json number(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

template <typename V>
nlohmann::json list(const V& v) {
  nlohmann::json out = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(number(v[i]));
  return out;
}

/// Columns of a matrix as rows of the JSON array (one row per sample).
template <typename M>
nlohmann::json columns(const M& m) {
  nlohmann::json out = nlohmann::json::array();
  for (Eigen::Index c = 0; c < m.cols(); ++c) out.push_back(list(m.col(c)));
  return out;
}

/// Rows of a matrix as rows of the JSON array (matrices as printed, e.g. the mass matrix).
template <typename M>
nlohmann::json rows(const M& m) {
  nlohmann::json out = nlohmann::json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) out.push_back(list(m.row(r)));
  return out;
}

inline nlohmann::json pose(const dynamics::SE3& H) {
  return {{"position", list(H.p)}, {"quaternion_wxyz", list(dynamics::quaternion_wxyz(H.R))}};
}

/// A failure record as an object (null for an empty one): phase, kind, index (-1: none), t, value,
/// bound (null: none or not finite), solver_status, constraint, and `text` (describe()).
inline nlohmann::json failure_record(const synthesizer::FailureRecord& r) {
  if (r.empty()) return nullptr;
  return {{"phase", synthesizer::to_string(r.phase)},
          {"kind", synthesizer::to_string(r.kind)},
          {"index", r.index},
          {"t", number(r.t)},
          {"value", number(r.value)},
          {"bound", number(r.bound)},
          {"solver_status", r.solver_status},
          {"constraint", r.constraint},
          {"text", synthesizer::describe(r)}};
}

}  // namespace tumblegrasp::cli::js
