// Side-by-side reference benchmark: tumblegrasp vs DART on the same model (models/chaser.urdf),
// the same base pose, joint positions, velocities and accelerations. What each row measures and
// the coordinate mapping: docs/dart-comparison.md. Run: scripts/bench-dart.sh
//
// Every timed iteration switches to the other of two states (k = iteration & 1), in both libraries,
// so neither measures a cache hit: DART recomputes lazily after setPositions/setVelocities (and
// setting the values it already holds is a no-op that keeps its caches), and the tumblegrasp rows
// run forward_kinematics for the new configuration before the algorithm.
//
// Before any timing, main() checks that both libraries compute the same thing (poses, mass matrix,
// inverse dynamics, Coriolis terms, Jacobian) for both states and aborts if they disagree by more
// than 1e-8 relative.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

// Individual headers, not <dart/dart.hpp>: Debian's umbrella header also needs
// libdart-external-ikfast-dev (dart/dynamics/IkFast.hpp), which libdart-dev does not depend on.
#include <dart/config.hpp>
#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/FreeJoint.hpp>
#include <dart/dynamics/Inertia.hpp>
#include <dart/dynamics/Skeleton.hpp>
#include <dart/utils/urdf/DartLoader.hpp>

#include "tumblegrasp/dynamics/dynamics.hpp"

namespace {

namespace tg = tumblegrasp::dynamics;
namespace dd = dart::dynamics;

constexpr double kTolerance = 1e-8;  // relative, max-abs norm

/// One state of the system in both libraries' coordinates.
struct State {
  // tumblegrasp: base pose H_IB, joint positions q, nu = [v_b; w_b; qd] with v_b the velocity of
  // B's origin, all in I.
  tg::SE3 H;
  Eigen::VectorXd q, nu, nudot;
  // DART: FreeJoint [log(R); p] / body-frame [w; v] + joint coordinates, in DART's dof order.
  Eigen::VectorXd pos, vel, acc;
  Eigen::MatrixXd T;  // dq_dart = T nu_tg (configuration-dependent: uses R_IB)
};

struct Setup {
  tg::Model model = tg::load_urdf_file(std::string(TUMBLEGRASP_SOURCE_DIR) + "/models/chaser.urdf");
  tg::Data data{model};
  int ee = model.frame_id("camera");
  dd::SkeletonPtr skel;
  dd::BodyNode* dart_ee = nullptr;
  int base_index = 0;            // DART index of the FreeJoint's first dof
  std::vector<int> joint_index;  // tumblegrasp joint j -> DART dof index
  std::array<State, 2> state;

  Setup() {
    load_dart();
    // Same RNG, seed, base pose and draw order as bench_dynamics.cpp's fixture: state 0 is its
    // state. State 1 differs in everything (base pose too, so DART's root joint is dirtied).
    std::mt19937 rng(42);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    state[0].H = tg::SE3(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(),
                         Eigen::Vector3d(0.1, 0.2, 0.3));
    state[1].H = tg::SE3(Eigen::AngleAxisd(-0.5, Eigen::Vector3d(3, -1, 2).normalized()).toRotationMatrix(),
                         Eigen::Vector3d(-0.2, 0.4, 0.1));
    const int n = model.n_joints;
    for (auto& s : state) {
      s.q = Eigen::VectorXd::NullaryExpr(n, [&] { return u(rng); });
      s.nu = Eigen::VectorXd::NullaryExpr(model.nv(), [&] { return 0.3 * u(rng); });
      s.nudot = Eigen::VectorXd::NullaryExpr(model.nv(), [&] { return u(rng); });
      map_state(s);
    }
  }

  void load_dart() {
    // Root link -> FreeJoint (FLOATING). Links without <inertial> (the camera frame) must be
    // massless as in tumblegrasp, not DART's default 1 kg / identity inertia.
    dart::utils::DartLoader::Options options(nullptr, dart::utils::DartLoader::RootJointType::FLOATING,
                                             dd::Inertia(0.0, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero()));
    dart::utils::DartLoader loader(options);
    const std::string path = std::string(TUMBLEGRASP_SOURCE_DIR) + "/models/chaser.urdf";
    skel = loader.parseSkeleton(dart::common::Uri::createFromPath(path));
    if (!skel) fail("DART could not load " + path);
    skel->setGravity(Eigen::Vector3d::Zero());
    dd::Joint* root = skel->getRootBodyNode()->getParentJoint();
    if (root->getType() != dd::FreeJoint::getStaticType())
      fail("DART root joint is " + root->getType() + ", expected FreeJoint");
    if (skel->getNumDofs() != static_cast<size_t>(model.nv()))
      fail("DART has " + std::to_string(skel->getNumDofs()) + " dofs, tumblegrasp " + std::to_string(model.nv()));
    base_index = static_cast<int>(root->getIndexInSkeleton(0));
    for (const auto& name : model.joint_names) {
      dd::Joint* j = skel->getJoint(name);
      if (!j || j->getNumDofs() != 1) fail("DART has no 1-dof joint named " + name);
      joint_index.push_back(static_cast<int>(j->getIndexInSkeleton(0)));
    }
    dart_ee = skel->getBodyNode(model.frames[ee].name);
    if (!dart_ee) fail("DART has no body node named " + model.frames[ee].name);
    if (dart_ee->getNumDependentGenCoords() != skel->getNumDofs())
      fail("the end-effector does not depend on every dof (not a chain?)");
  }

  /// DART coordinates of a tumblegrasp state. Base: FreeJoint positions from H_IB; velocity
  /// [w^B; v^B] = [R^T w_b; R^T v_b]; acceleration = d/dt of that = [R^T dw_b; R^T dv_b - w^B x v^B].
  void map_state(State& s) const {
    const int nv = model.nv();
    const tg::SE3& H = s.H;
    const Eigen::Matrix3d Rt = H.R.transpose();
    s.T = Eigen::MatrixXd::Zero(nv, nv);
    s.T.block<3, 3>(base_index, 3) = Rt;      // w^B <- w_b
    s.T.block<3, 3>(base_index + 3, 0) = Rt;  // v^B <- v_b
    for (int j = 0; j < model.n_joints; ++j) s.T(joint_index[j], 6 + j) = 1.0;

    Eigen::Isometry3d tf = Eigen::Isometry3d::Identity();
    tf.linear() = H.R;
    tf.translation() = H.p;
    s.pos = Eigen::VectorXd::Zero(nv);
    s.pos.segment<6>(base_index) = dd::FreeJoint::convertToPositions(tf);
    for (int j = 0; j < model.n_joints; ++j) s.pos[joint_index[j]] = s.q[j];
    s.vel = s.T * s.nu;
    s.acc = s.T * s.nudot + Tdot_nu(s);
  }

  /// (dT/dt) nu in DART coordinates: [0; -w^B x v^B] on the base, zero on the joints.
  Eigen::VectorXd Tdot_nu(const State& s) const {
    Eigen::VectorXd r = Eigen::VectorXd::Zero(model.nv());
    const Eigen::Vector3d vB = s.H.R.transpose() * s.nu.head<3>();
    const Eigen::Vector3d wB = s.H.R.transpose() * s.nu.segment<3>(3);
    r.segment<3>(base_index + 3) = -wB.cross(vB);
    return r;
  }

  [[noreturn]] static void fail(const std::string& what) {
    std::fprintf(stderr, "bench_dynamics_dart: %s\n", what.c_str());
    std::exit(1);
  }

  static double rel_error(const Eigen::MatrixXd& a, const Eigen::MatrixXd& ref) {
    const double scale = std::max(ref.cwiseAbs().maxCoeff(), 1e-300);
    return (a - ref).cwiseAbs().maxCoeff() / scale;
  }

  static void expect(const char* what, int k, const Eigen::MatrixXd& tg_value, const Eigen::MatrixXd& dart_mapped) {
    const double e = rel_error(tg_value, dart_mapped);
    std::fprintf(stderr, "  check state %d %-36s rel. error %.2e\n", k, what, e);
    if (!(e <= kTolerance))
      fail(std::string("tumblegrasp and DART disagree on ") + what + " (state " + std::to_string(k) +
           "): relative error " + std::to_string(e) + " > 1e-8");
  }

  /// Aborts unless both libraries agree for both states.
  void check() {
    std::fprintf(stderr, "bench_dynamics_dart: checking tumblegrasp against DART %s\n", DART_VERSION);
    const int n = model.n_joints;
    for (int k = 0; k < 2; ++k) {
      const State& s = state[k];
      skel->setPositions(s.pos);
      skel->setVelocities(s.vel);
      skel->setAccelerations(s.acc);
      tg::forward_kinematics(model, data, s.H, s.q);

      // Poses of every URDF link (tumblegrasp frames, DART body nodes).
      double pose_err = 0.0;
      for (const auto& f : model.frames) {
        const dd::BodyNode* bn = skel->getBodyNode(f.name);
        if (!bn) fail("DART has no body node for link " + f.name);
        const Eigen::Isometry3d& X = bn->getWorldTransform();
        const tg::SE3& P = data.frame_pose[&f - model.frames.data()];
        pose_err = std::max({pose_err, rel_error(P.R, X.linear()), rel_error(P.p, X.translation())});
      }
      std::fprintf(stderr, "  check state %d %-36s rel. error %.2e\n", k, "link poses", pose_err);
      if (!(pose_err <= kTolerance)) fail("tumblegrasp and DART disagree on link poses");

      // Mass matrix: joint block directly, full matrix via M_tg = T^T M_dart T.
      tg::crba(model, data);
      const Eigen::MatrixXd& Md = skel->getMassMatrix();
      Eigen::MatrixXd Mm_dart(n, n);
      for (int a = 0; a < n; ++a)
        for (int b = 0; b < n; ++b) Mm_dart(a, b) = Md(joint_index[a], joint_index[b]);
      expect("mass matrix joint block M_m", k, data.M.bottomRightCorner(n, n), Mm_dart);
      expect("mass matrix T^T M_dart T", k, data.M, s.T.transpose() * Md * s.T);

      // Inverse dynamics: power balance tau_tg^T nu = tau_dart^T dq => tau_tg = T^T tau_dart.
      tg::rnea(model, data, s.nu, s.nudot);
      skel->computeInverseDynamics(false, false, false);
      expect("inverse dynamics T^T tau_dart", k, data.tau, s.T.transpose() * skel->getForces());

      // Coriolis: at nudot = 0 DART's acceleration is Tdot nu, so
      // C_tg nu = T^T (C_dart dq + M_dart Tdot nu).
      tg::nonlinear_effects(model, data, s.nu);
      const Eigen::VectorXd Cd = skel->getCoriolisForces();
      expect("Coriolis T^T (C dq + M Tdot nu)", k, data.nle, s.T.transpose() * (Cd + Md * Tdot_nu(s)));

      // Jacobian of the camera frame: tumblegrasp [v; w] in I per nu, DART [w; v] in world per dq.
      tg::frame_jacobian(model, data, ee);
      const dart::math::Jacobian& Jb = dart_ee->getWorldJacobian();  // dependent-dof columns
      Eigen::MatrixXd Jd = Eigen::MatrixXd::Zero(6, model.nv());
      for (int c = 0; c < Jb.cols(); ++c) Jd.col(static_cast<int>(dart_ee->getDependentGenCoordIndex(c))) = Jb.col(c);
      Eigen::MatrixXd Jd_vw(6, model.nv());
      Jd_vw << Jd.bottomRows<3>(), Jd.topRows<3>();
      expect("camera Jacobian P J_dart T", k, data.J, Jd_vw * s.T);
    }
  }
};

Setup& setup() {
  static Setup s;
  return s;
}

template <typename T>
void keep(const T& x) {
  benchmark::DoNotOptimize(x);
}

// ---- Forward kinematics -------------------------------------------------------------------------
// tumblegrasp: forward_kinematics (body and frame poses, joint axes in I, spatial inertias in I).
void tg_fk(benchmark::State& st) {
  auto& s = setup();
  int k = 0;
  for (auto _ : st) {
    tg::forward_kinematics(s.model, s.data, s.state[k].H, s.state[k].q);
    keep(s.data.frame_pose.back().p.data());
    k ^= 1;
  }
}
// DART: setPositions + getWorldTransform of every body node (forces the lazy transform update).
void dart_fk(benchmark::State& st) {
  auto& s = setup();
  const size_t nb = s.skel->getNumBodyNodes();
  int k = 0;
  for (auto _ : st) {
    s.skel->setPositions(s.state[k].pos);
    for (size_t i = 0; i < nb; ++i) keep(s.skel->getBodyNode(i)->getWorldTransform().data());
    k ^= 1;
  }
}

// ---- Mass matrix --------------------------------------------------------------------------------
void tg_mass(benchmark::State& st) {
  auto& s = setup();
  int k = 0;
  for (auto _ : st) {
    tg::forward_kinematics(s.model, s.data, s.state[k].H, s.state[k].q);
    tg::crba(s.model, s.data);
    keep(s.data.M.data());
    k ^= 1;
  }
}
void dart_mass(benchmark::State& st) {
  auto& s = setup();
  int k = 0;
  for (auto _ : st) {
    s.skel->setPositions(s.state[k].pos);
    keep(s.skel->getMassMatrix().data());
    k ^= 1;
  }
}

// ---- Inverse dynamics (RNEA) --------------------------------------------------------------------
void tg_rnea(benchmark::State& st) {
  auto& s = setup();
  int k = 0;
  for (auto _ : st) {
    const State& x = s.state[k];
    tg::forward_kinematics(s.model, s.data, x.H, x.q);
    tg::rnea(s.model, s.data, x.nu, x.nudot);
    keep(s.data.tau.data());
    k ^= 1;
  }
}
void dart_rnea(benchmark::State& st) {
  auto& s = setup();
  int k = 0;
  for (auto _ : st) {
    const State& x = s.state[k];
    s.skel->setPositions(x.pos);
    s.skel->setVelocities(x.vel);
    s.skel->setAccelerations(x.acc);
    s.skel->computeInverseDynamics(false, false, false);  // writes the joint forces eagerly
    keep(s.skel->getForce(0));
    k ^= 1;
  }
}

// ---- Coriolis and centrifugal terms C nu --------------------------------------------------------
void tg_coriolis(benchmark::State& st) {
  auto& s = setup();
  int k = 0;
  for (auto _ : st) {
    const State& x = s.state[k];
    tg::forward_kinematics(s.model, s.data, x.H, x.q);
    tg::nonlinear_effects(s.model, s.data, x.nu);
    keep(s.data.nle.data());
    k ^= 1;
  }
}
void dart_coriolis(benchmark::State& st) {
  auto& s = setup();
  int k = 0;
  for (auto _ : st) {
    const State& x = s.state[k];
    s.skel->setPositions(x.pos);
    s.skel->setVelocities(x.vel);
    keep(s.skel->getCoriolisForces().data());
    k ^= 1;
  }
}

// ---- End-effector (camera) Jacobian, 6 x 13 -----------------------------------------------------
void tg_jacobian(benchmark::State& st) {
  auto& s = setup();
  int k = 0;
  for (auto _ : st) {
    tg::forward_kinematics(s.model, s.data, s.state[k].H, s.state[k].q);
    tg::frame_jacobian(s.model, s.data, s.ee);
    keep(s.data.J.data());
    k ^= 1;
  }
}
void dart_jacobian(benchmark::State& st) {
  auto& s = setup();
  int k = 0;
  for (auto _ : st) {
    s.skel->setPositions(s.state[k].pos);
    keep(s.dart_ee->getWorldJacobian().data());
    k ^= 1;
  }
}

// ---- Mass matrix + Jacobian for one new configuration (a controller's per-cycle kinematics) -----
void tg_mass_jacobian(benchmark::State& st) {
  auto& s = setup();
  int k = 0;
  for (auto _ : st) {
    tg::forward_kinematics(s.model, s.data, s.state[k].H, s.state[k].q);
    tg::crba(s.model, s.data);
    tg::frame_jacobian(s.model, s.data, s.ee);
    keep(s.data.M.data());
    keep(s.data.J.data());
    k ^= 1;
  }
}
void dart_mass_jacobian(benchmark::State& st) {
  auto& s = setup();
  int k = 0;
  for (auto _ : st) {
    s.skel->setPositions(s.state[k].pos);
    keep(s.skel->getMassMatrix().data());
    keep(s.dart_ee->getWorldJacobian().data());
    k ^= 1;
  }
}

}  // namespace

int main(int argc, char** argv) {
  setup().check();  // aborts before any timing if the libraries disagree
  struct Row {
    const char* name;
    void (*tg)(benchmark::State&);
    void (*dart)(benchmark::State&);
  };
  const Row rows[] = {
      {"fk", tg_fk, dart_fk},
      {"mass_matrix", tg_mass, dart_mass},
      {"rnea", tg_rnea, dart_rnea},
      {"coriolis", tg_coriolis, dart_coriolis},
      {"jacobian", tg_jacobian, dart_jacobian},
      {"mass_matrix+jacobian", tg_mass_jacobian, dart_mass_jacobian},
  };
  for (const auto& r : rows) {
    benchmark::RegisterBenchmark((std::string(r.name) + "/tumblegrasp").c_str(), r.tg);
    benchmark::RegisterBenchmark((std::string(r.name) + "/dart").c_str(), r.dart);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
