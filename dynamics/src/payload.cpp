#include "tumblegrasp/dynamics/payload.hpp"

namespace tumblegrasp::dynamics {

Model attach_payload(const Model& model, int frame_id, const BodyInertia& payload, const SE3& H_FP,
                     const std::vector<Frame>& payload_frames, const std::string& prefix) {
  if (frame_id < 0 || frame_id >= static_cast<int>(model.frames.size()))
    throw Error("attach_payload: frame index " + std::to_string(frame_id) + " out of range for model '" + model.name +
                "'");
  check_physical(payload, "attach_payload: payload");
  Model out = model;
  const Frame& F = model.frames[frame_id];
  const SE3 H_body_P = F.placement * H_FP;
  out.bodies[F.body] = combine(out.bodies[F.body], transform(H_body_P, payload));
  for (const auto& pf : payload_frames) out.frames.push_back({prefix + pf.name, F.body, H_body_P * pf.placement});
  return out;
}

TargetGrasp grasp_target(const Model& chaser, int ee_frame, const SE3& H_IE, const TargetModel& target,
                         const TargetState& state) {
  std::vector<Frame> frames;
  frames.reserve(target.frames.size() + 1);
  frames.push_back({"T", 0, SE3::Identity()});
  for (const Frame& f : target.frames) frames.push_back(f);
  TargetGrasp g;
  g.H_ET = H_IE.inverse() * state.H_IT;
  g.compound = attach_payload(chaser, ee_frame, target.body(), g.H_ET, frames, "target/");
  g.P = target.mass * state.v_com;
  g.L_O = target_angular_momentum(target, state) + state.H_IT.p.cross(g.P);
  return g;
}

}  // namespace tumblegrasp::dynamics
