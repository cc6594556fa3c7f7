#pragma once
// Reading the CLI's JSON output in tests: files, vectors and poses as the CLI writes them
// (`position` in m, `quaternion_wxyz`).
#include <Eigen/Core>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tumblegrasp/dynamics/algorithms.hpp"

namespace tumblegrasp::test {

/// The JSON document of a file (throws nlohmann's parse error if it is not one).
inline nlohmann::json load_json(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

/// A 3-array as a vector.
inline Eigen::Vector3d vec3(const nlohmann::json& j) {
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

/// An array as a vector of its size.
inline Eigen::VectorXd vecx(const nlohmann::json& j) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(j.size()));
  for (std::size_t i = 0; i < j.size(); ++i) v[static_cast<Eigen::Index>(i)] = j[i].get<double>();
  return v;
}

/// {"position": [x, y, z], "quaternion_wxyz": [w, x, y, z]} as a pose.
inline dynamics::SE3 pose(const nlohmann::json& j) {
  const auto& q = j["quaternion_wxyz"];
  return dynamics::se3_from_position_quaternion_wxyz(
      vec3(j["position"]),
      Eigen::Vector4d(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>()));
}

}  // namespace tumblegrasp::test
