// 01_lookup: the whole real-time use of the synthesizer. A real table comes from a database file;
// this one is made by hand (E resting on G, constant plans). After "init", the 1 kHz loop's calls.
#include <cstdio>
#include <tumblegrasp/synthesizer/synthesizer.hpp>
#include <tuple>
using namespace tumblegrasp::synthesizer;
int main() {
  const int nj = 7, nb = 6;
  std::vector<Entry> entries;
  for (double wz : {0.0, 0.0175, 0.035}) {  // Target spin about its z axis: 0, 1, 2 deg/s (key in rad/s)
    Entry e;
    e.key = Eigen::Vector3d(0.0, 0.0, wz);
    e.status = EntryStatus::Optimal;
    for (auto [r, t0, t1] :
         {std::tuple{&e.approach, 0.0, e.phases.t_f1}, {&e.tracking, e.phases.t_f1, e.phases.t_f2}}) {
      r->t = Eigen::Vector2d(t0, t1);
      r->position_ge = Eigen::Matrix3Xd::Zero(3, 2);
      r->quaternion_ge_wxyz = Eigen::Vector4d(1.0, 0.0, 0.0, 0.0).replicate(1, 2);  // [w x y z]
      r->twist_ge = Matrix6Xd::Zero(6, 2);
      r->q = r->qd = Eigen::MatrixXd::Zero(nj, 2);
    }
    e.rigidization = {e.phases.t_f3, Eigen::VectorXd::Zero(nj), Eigen::VectorXd::Constant(nj, 2 * wz),
                      Eigen::MatrixXd::Constant(nj, nb, 0.1)};  // t_f3, q_start, qd_start, N_B parameters
    entries.push_back(std::move(e));
  }
  const Eigen::VectorXd lim = Eigen::VectorXd::Constant(nj, 2.9);  // init (may throw tumblegrasp::Error):
  const Table table(KeySpec{}, std::move(entries));
  RigidizationSynthesizer synth({nj, nb, {-lim, lim, Eigen::VectorXd::Constant(nj, 1.5), {}}});
  Selection sel = table.make_selection();
  ReferenceSample ref = make_reference_sample(nj);
  RigidizationInput in = synth.make_input();
  JointState out = synth.make_output();
  const double w_est[3] = {0.0, 0.0, 0.02};  // control loop from here: no allocation, no exception
  Result r = table.select(w_est, sel);
  std::printf("select: %s, entry %zu at %.4f rad/s\n", to_string(r), sel.index, sel.distance);
  if (!is_ok(r) || !is_ok(sel.entry->reference(10.0, ref))) return 1;  // approach reference at t = 10 s
  in.q0m.setConstant(0.05), in.qd0m.setConstant(0.02), in.t_ri = sel.entry->phases.t_f2;  // measured at grasp
  if (r = synth.start(sel.plan(), in); !is_ok(r)) return std::printf("start: %s\n", to_string(r)), 1;
  for (double t = in.t_ri; synth.evaluate(t, out) == Result::Ok; t += 1.0)
    std::printf("t = %4.1f s  q_r[0] = %.4f rad  qd_r[0] = %+.4f rad/s\n", t, out.q(0), out.qd(0));
}
