#pragma once
/// \file
/// Attaching a rigid payload (the grasped Target) to a frame: the "mod" model of Eqs. 12 and 31.

#include <string>
#include <vector>

#include "tumblegrasp/dynamics/model.hpp"
#include "tumblegrasp/dynamics/target.hpp"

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

/// The grasp: the chaser with the Target fixed to its end-effector frame where the Target is (the
/// compound of the rigidization, of the entry replay and of the plant after the grasp). The one
/// place that builds it.
struct TargetGrasp {
  Model compound;       ///< the chaser with T merged into the body of E; frames "target/T" (T's
                        ///< origin) and the Target's own frames with the prefix "target/"
  SE3 H_ET;             ///< pose of T in E (rigid from now on)
  Eigen::Vector3d P;    ///< the Target's linear momentum m v_com (in I)
  Eigen::Vector3d L_O;  ///< the Target's angular momentum about I's origin (in I)
};

/// The grasp of `target` in `state` by frame `ee_frame` of `chaser` at pose H_IE. The chaser's
/// momentum is not included (zero before the grasp when planning; the plant adds its own).
TargetGrasp grasp_target(const Model& chaser, int ee_frame, const SE3& H_IE, const TargetModel& target,
                         const TargetState& state);

}  // namespace tumblegrasp::dynamics
