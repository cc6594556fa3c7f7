#pragma once
/// \file
/// Attaching a rigid payload (the grasped Target) to a frame: the "mod" model of Eqs. 12 and 31.

#include <string>
#include <vector>

#include "tumblegrasp/dynamics/model.hpp"

namespace tumblegrasp::dynamics {

/// Returns `model` with a rigid payload fixed to frame `frame_id`.
/// - `payload`: mass, CoM and inertia about the CoM, in the payload's own frame P;
/// - `H_FP`: pose of P in the attachment frame F (for the Target grasped at G with E on G:
///   H_EP = H_EG * H_GT = H_TG^-1 when P = T);
/// - `payload_frames`: frames of the payload, placements relative to P, added with `prefix`
///   prepended to their names (e.g. the Target's grasp frame).
/// The payload merges into the body that carries F, so the result has the same joints.
Model attach_payload(const Model& model, int frame_id, const BodyInertia& payload, const SE3& H_FP,
                     const std::vector<Frame>& payload_frames = {}, const std::string& prefix = "");

}  // namespace tumblegrasp::dynamics
