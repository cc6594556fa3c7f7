#pragma once
/// \file
/// Loading a free-floating Model from URDF (urdfdom).
///
/// The URDF's root link becomes the floating base B and must carry the base's real inertia (no
/// world link, no floating joint: the free-flyer is added in code). Revolute, continuous and
/// prismatic joints become 1-DOF joints; fixed joints are merged into their movable ancestor and
/// their links stay available as frames. Floating, planar and mimic joints are rejected.

#include <string>

#include "tumblegrasp/dynamics/model.hpp"

namespace tumblegrasp::dynamics {

/// Parses a URDF file. Throws `Error` naming the file and the offending link/joint/field for
/// malformed XML, unsupported joints, missing or non-physical inertias and massless moving bodies.
Model load_urdf_file(const std::string& path);

/// Parses URDF text; `source_name` names it in error messages (e.g. the file it came from).
Model load_urdf_string(const std::string& xml, const std::string& source_name);

}  // namespace tumblegrasp::dynamics
