// The `tumblegrasp db ...` and `tumblegrasp lookup` commands, run as a user would: exit codes
// (sysexits.h, always < 128 for bad files), JSON output, and the physics of the exported poses
// checked independently (momentum from finite differences of the exported base motion).
#include <sqlite3.h>
#include <sys/wait.h>

#include <algorithm>
#include <filesystem>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "../common/json_fields.hpp"
#include "../common/rows_free_scenario.hpp"
#include "../database/test_support.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/dynamics/payload.hpp"
#include "tumblegrasp/dynamics/target.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::database::testing {
namespace {

using nlohmann::json;
using test::pose;
using test::vecx;

struct CliRun {
  int code = -1;
  std::string out, err;
};

CliRun run(const std::string& args, const TempDir& dir) {
  const std::string out = dir.file("stdout.txt"), err = dir.file("stderr.txt");
  const std::string cmd = std::string(TUMBLEGRASP_CLI_PATH) + " " + args + " >" + out + " 2>" + err;
  const int status = std::system(cmd.c_str());
  CliRun r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  std::ifstream o(out), e(err);
  r.out.assign(std::istreambuf_iterator<char>(o), {});
  r.err.assign(std::istreambuf_iterator<char>(e), {});
  return r;
}

void sql(const std::string& path, const std::string& statement) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  EXPECT_EQ(sqlite3_exec(db, statement.c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
}

// Angular velocity (in I) from two orientations dt apart (rotation vector of R1 R0^T over dt).
Eigen::Vector3d angular_rate(const Eigen::Matrix3d& R0, const Eigen::Matrix3d& R1, double dt) {
  const Eigen::AngleAxisd aa(R1 * R0.transpose());
  return aa.axis() * aa.angle() / dt;
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    scenario_ = tumblegrasp::test::rows_free_default_scenario();  // synthetic entries: no collision distances
    models_ = planner::load_models(scenario_);
    meta_ = test_metadata(planner::scenario_signature(scenario_));
    meta_.scenario.text = scenario_.text;
    meta_.scenario.files = scenario_.files;
    meta_.scenario.source = scenario_.source;
    db_ = dir_.file("db.tgdb");
    std::mt19937_64 rng(3);
    Writer w(db_, meta_);
    for (std::int64_t i = 0; i < meta_.grid.size(); ++i) {
      sy::Entry e = i == 4 ? make_failed_entry(meta_.grid, i, sy::EntryStatus::Infeasible, rng())
                           : make_entry(meta_.grid, i, rng, 31);
      e.target = {models_.target.mass, models_.target.principal_inertia};
      w.write(e);
      entries_.push_back(e);
    }
  }
  // The scenario the database was made for, as files (the bundle written out next to each other).
  std::string scenario_file() const {
    for (const auto& [path, text] : scenario_.files) {
      std::ofstream(dir_.file(path)) << text;
    }
    std::ofstream(dir_.file("scenario.yaml")) << scenario_.text;
    return dir_.file("scenario.yaml");
  }
  TempDir dir_;
  planner::Scenario scenario_;
  planner::ScenarioModels models_;
  Metadata meta_;
  std::string db_;
  std::vector<sy::Entry> entries_;
};

TEST_F(Cli, InfoValidateAndProgress) {
  const CliRun info = run("db info --json " + db_, dir_);
  ASSERT_EQ(info.code, 0) << info.err;
  const json j = json::parse(info.out);
  EXPECT_EQ(j["entries"], 27);
  EXPECT_EQ(j["done"], 26);
  EXPECT_EQ(j["failed"], 1);
  EXPECT_EQ(j["missing"], 0);
  EXPECT_EQ(j["scenario"]["signature"], meta_.scenario.signature);
  EXPECT_EQ(j["grid"]["size"], 27);
  EXPECT_EQ(run("db info --list failed " + db_, dir_).out, "4\n");
  const CliRun v = run("db validate " + db_ + " --scenario " + scenario_file(), dir_);
  EXPECT_EQ(v.code, 0) << v.out << v.err;
  sql(db_, "UPDATE entry SET checksum = checksum + 1 WHERE grid_index = 7");
  const CliRun bad = run("db validate --json " + db_, dir_);
  EXPECT_EQ(bad.code, 65);
  const json jb = json::parse(bad.out);
  EXPECT_FALSE(jb["ok"].get<bool>());
  EXPECT_NE(jb["problems"][0].get<std::string>().find("entry grid_index 7: checksum"), std::string::npos);
}

TEST_F(Cli, BadFilesGiveSpecificErrorsAndSysexitsCodes) {
  const auto bytes = read_bytes(db_);
  struct Case {
    std::string name, command, needle;
    int code;
  };
  std::vector<Case> cases;
  auto file = [&](const std::string& name, const std::vector<char>& b) {
    const std::string p = dir_.file(name);
    write_bytes(p, b);
    return p;
  };
  const std::string truncated =
      file("truncated.tgdb", std::vector<char>(bytes.begin(), bytes.begin() + bytes.size() / 2));
  std::vector<char> flipped = bytes;
  const double mass = models_.target.mass;
  char pattern[8];
  std::memcpy(pattern, &mass, 8);
  flipped[static_cast<std::size_t>(std::search(flipped.begin(), flipped.end(), pattern, pattern + 8) -
                                   flipped.begin()) +
          2] ^= 4;
  const std::string flip = file("flipped.tgdb", flipped);
  const std::string foreign = file("foreign.tgdb", bytes);
  sql(foreign, "PRAGMA application_id = 1");
  const std::string future = file("future.tgdb", bytes);
  sql(future, "PRAGMA user_version = 7");
  const std::string other = dir_.file("other.tgdb");
  { Writer w(other, test_metadata("fnv1a64:00000000deadbeef")); }
  cases = {{"truncated", "db info " + truncated, "malformed", 65},
           {"bit-flipped", "lookup --db " + flip + " --key 0,0,0 --json", "checksum", 65},
           {"wrong application", "db validate " + foreign, "not a tumblegrasp database (application_id 0x00000001", 65},
           {"future version", "db info " + future, "schema version 7 is newer", 65},
           {"other scenario", "lookup --db " + other + " --key 0,0,0 --scenario " + scenario_file(),
            "made for another scenario", 65},
           {"missing", "db info " + dir_.file("missing.tgdb"), "no such file", 66},
           {"usage", "lookup --db " + db_ + " --key 0,0", "expected 3 comma-separated values", 64},
           {"usage (q0 without qd0)", "lookup --db " + db_ + " --key 0,0,0 --q0 0,0,0,0,0,0,0", "go together", 64},
           {"export overwrite", "db export " + db_ + " -o " + db_, "already exists", 64}};
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const CliRun r = run(c.command, dir_);
    EXPECT_EQ(r.code, c.code) << r.err;
    EXPECT_LT(r.code, 128);
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
  }
}

TEST_F(Cli, MergeAndDiff) {
  std::vector<std::string> shards;
  for (int s = 0; s < 2; ++s) {
    shards.push_back(dir_.file("shard" + std::to_string(s) + ".tgdb"));
    Writer w(shards.back(), meta_);
    for (std::size_t i = static_cast<std::size_t>(s); i < entries_.size(); i += 2) w.write(entries_[i]);
  }
  const std::string merged = dir_.file("merged.tgdb");
  const CliRun m = run("db merge --json -o " + merged + " " + shards[0] + " " + shards[1], dir_);
  ASSERT_EQ(m.code, 0) << m.err;
  EXPECT_EQ(json::parse(m.out)["added"], 27);
  EXPECT_EQ(run("db diff " + db_ + " " + merged, dir_).code, 0);  // same entries as the single writer
  // Nightly regeneration: one entry changed, one removed.
  const std::string nightly = dir_.file("nightly.tgdb");
  {
    Writer w(nightly, meta_);
    for (std::size_t i = 0; i + 1 < entries_.size(); ++i) {
      sy::Entry e = entries_[i];
      if (i == 2) e.cost += 1.5;
      w.write(e);
    }
  }
  const CliRun d = run("db diff --json " + db_ + " " + nightly, dir_);
  EXPECT_EQ(d.code, 1) << d.err;
  const json jd = json::parse(d.out);
  ASSERT_EQ(jd["changed"].size(), 1u);
  EXPECT_EQ(jd["changed"][0]["grid_index"], 2);
  EXPECT_NEAR(jd["changed"][0]["cost_delta"].get<double>(), 1.5, 1e-12);
  ASSERT_EQ(jd["removed"].size(), 1u);
  EXPECT_EQ(jd["removed"][0]["grid_index"], 26);
  EXPECT_EQ(jd["unchanged"], 25);
  const CliRun text = run("db diff " + db_ + " " + nightly, dir_);
  EXPECT_NE(text.out.find("changed 2: Optimal -> Optimal, cost"), std::string::npos) << text.out;
}

// Failures of `db merge` and `db diff` come back as sysexits codes with a message (never >= 128),
// and the run statistics (wall times, host) never make two databases differ.
TEST_F(Cli, MergeAndDiffFailuresGiveSysexitsCodes) {
  const std::string good = dir_.file("good.tgdb"), bad_row = dir_.file("bad_row.tgdb");
  {
    Writer w(good, meta_), b(bad_row, meta_);
    for (std::size_t i = 0; i < 6; ++i) w.write(entries_[i]);
    for (std::size_t i = 6; i < 9; ++i) b.write(entries_[i]);
  }
  sql(bad_row, "UPDATE entry SET seed = seed + 1 WHERE grid_index = 7");  // breaks its checksum
  const std::string other = dir_.file("other.tgdb");
  { Writer w(other, test_metadata("fnv1a64:00000000deadbeef")); }
  const std::string flipped = dir_.file("flipped.tgdb");
  std::filesystem::copy_file(good, flipped);
  sql(flipped, "UPDATE entry SET checksum = checksum + 1 WHERE grid_index = 3");
  const std::string future = dir_.file("future.tgdb");
  std::filesystem::copy_file(good, future);
  sql(future, "PRAGMA user_version = 9");
  struct Case {
    std::string name, command, needle;
    int code;
  };
  const std::string out = dir_.file("merged.tgdb");
  const std::vector<Case> cases = {
      {"merge: a bad row is skipped and reported", "db merge -o " + out + " " + good + " " + bad_row,
       "rejected grid_index 7", 65},
      {"merge: shard of another scenario", "db merge -o " + out + " " + other, "made for another scenario", 65},
      {"merge: missing shard", "db merge -o " + out + " " + dir_.file("missing.tgdb"), "no such file", 66},
      {"merge: output given as a shard", "db merge -o " + out + " " + out, "also given as a shard", 64},
      {"merge: no shards", "db merge -o " + out, "shards", 64},
      {"merge: future version", "db merge -o " + dir_.file("m2.tgdb") + " " + future, "schema version 9 is newer", 65},
      {"diff: missing file", "db diff " + good + " " + dir_.file("missing.tgdb"), "no such file", 66},
      {"diff: corrupt row", "db diff " + good + " " + flipped, "checksum", 65},
      {"diff: future version", "db diff " + future + " " + good, "schema version 9 is newer", 65},
      {"diff: one file", "db diff " + good, "b", 64},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const CliRun r = run(c.command, dir_);
    EXPECT_EQ(r.code, c.code) << r.out << r.err;
    EXPECT_LT(r.code, 128);
    EXPECT_NE((r.out + r.err).find(c.needle), std::string::npos) << r.out << r.err;
    EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
  }
  // The refused merges left the output with the good rows: 6 + 2 of the bad shard.
  EXPECT_EQ(Reader(out).count(), 8);
  // The same solutions planned again elsewhere and slower: identical, timing changes on request.
  const std::string again = dir_.file("again.tgdb");
  {
    Writer w(again, meta_);
    for (std::size_t i = 0; i < 6; ++i) {
      sy::Entry e = entries_[i];
      e.wall_time_s += 7.0;
      e.rigidization_stats.wall_time_s += 1.0;
      e.host = "elsewhere";
      w.write(e);
    }
  }
  const CliRun same = run("db diff " + good + " " + again, dir_);
  EXPECT_EQ(same.code, 0) << same.out << same.err;
  EXPECT_NE(same.out.find("0 added, 0 removed, 0 changed, 6 unchanged"), std::string::npos) << same.out;
  EXPECT_EQ(same.out.find("timing"), std::string::npos) << same.out;
  const CliRun timings = run("db diff --timings " + good + " " + again, dir_);
  EXPECT_EQ(timings.code, 0) << timings.err;
  EXPECT_NE(timings.out.find("timing  3: wall"), std::string::npos) << timings.out;
  EXPECT_NE(timings.out.find("-> 'elsewhere'"), std::string::npos) << timings.out;
  EXPECT_NE(timings.out.find("6 with other run statistics"), std::string::npos) << timings.out;
  const json jt = json::parse(run("db diff --json --timings " + good + " " + again, dir_).out);
  ASSERT_EQ(jt["run_changes"].size(), 6u);
  EXPECT_NEAR(jt["run_changes"][0]["wall_time_s_b"].get<double>() - jt["run_changes"][0]["wall_time_s_a"].get<double>(),
              7.0, 1e-9);
  // Merging the re-run is a no-op: identical content, the stored run statistics stay.
  const CliRun m = run("db merge --json -o " + good + " " + again, dir_);
  EXPECT_EQ(m.code, 0) << m.err;
  EXPECT_EQ(json::parse(m.out)["identical"], 6);
  EXPECT_EQ(Reader(good).read_entry(0)->host, entries_[0].host);
}

TEST_F(Cli, ExportSqliteIsLoadable) {
  const std::string out = dir_.file("robot.tgdb");
  const CliRun r = run("db export " + db_ + " -o " + out, dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(load_table(out, {.expected_signature = meta_.scenario.signature}).size(), entries_.size());
}

TEST_F(Cli, ExportJsonPosesObeyTheDynamics) {
  // A skew tumble at 2 deg/s per axis (node 26 = (+w, +w, +w)).
  const std::string out = dir_.file("export.json");
  const double rate = 200.0;
  const CliRun r = run("db export " + db_ + " -o " + out + " --format json --rate 200 --grid-index 26,4", dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream in(out);
  const json j = json::parse(in);
  ASSERT_EQ(j["entries"].size(), 2u);
  EXPECT_EQ(j["entries"][1]["status"], "Infeasible");
  EXPECT_TRUE(j["entries"][1]["samples"].empty());
  const json& je = j["entries"][0];
  const sy::Entry& e = entries_[26];
  EXPECT_EQ(je["grid_index"], 26);
  EXPECT_EQ(je["phases"]["t_f2"], 18.5);
  EXPECT_EQ(je["target"]["mass"], models_.target.mass);
  const json& s = je["samples"];
  const double t_end = e.phases.t_f2 + e.phases.t_f3;
  ASSERT_EQ(s.size(), static_cast<std::size_t>(std::lround(t_end * rate)) + 1);
  EXPECT_DOUBLE_EQ(s.back()["t"].get<double>(), t_end);

  const dynamics::Model& chaser = models_.chaser;
  dynamics::Data data(chaser);
  const int ee = models_.end_effector_frame;
  const dynamics::SE3 H_TG = models_.target.frames[static_cast<std::size_t>(models_.grasp_frame)].placement;
  EXPECT_LT((pose(s[0]["base_pose"]).p - scenario_.H_IB0.p).norm(), 1e-12);
  EXPECT_LT((pose(s[0]["target_pose"]).p - scenario_.H_IT0.p).norm(), 1e-12);

  // Target before the grasp: torque-free motion from the key.
  const dynamics::TargetState t0{scenario_.H_IT0, e.key, scenario_.target_velocity};
  for (std::size_t k : {std::size_t{1000}, std::size_t{3000}}) {
    const dynamics::TargetState tk = dynamics::propagate_target(models_.target, t0, s[k]["t"].get<double>());
    EXPECT_LT((pose(s[k]["target_pose"]).R - tk.H_IT.R).norm(), 1e-6) << "sample " << k;
  }

  sy::ReferenceSample ref = sy::make_reference_sample(7);
  double worst_momentum = 0.0, scale = 0.0;
  const std::size_t grasp_index = static_cast<std::size_t>(std::lround(e.phases.t_f2 * rate));
  for (std::size_t k = 1; k + 1 < s.size(); ++k) {
    const double t = s[k]["t"].get<double>();
    const dynamics::SE3 B = pose(s[k]["base_pose"]);
    const Eigen::VectorXd q = vecx(s[k]["q"]), qd = vecx(s[k]["qd"]);
    // Exported joints are the stored references; E follows from the base pose and q.
    if (t <= e.phases.t_f2) {
      ASSERT_EQ(e.reference(t, ref), sy::Result::Ok);
      EXPECT_LT((ref.q - q).norm(), 1e-12);
    }
    dynamics::forward_kinematics(chaser, data, B, q);
    EXPECT_LT((data.frame_pose[ee].p - pose(s[k]["ee_pose"]).p).norm(), 1e-9);
    const dynamics::SE3 T = pose(s[k]["target_pose"]);
    EXPECT_LT(((T * H_TG).p - pose(s[k]["grasp_pose"]).p).norm(), 1e-9);
    // Momentum with the base twist from central differences of the exported base poses: zero
    // before the grasp (phases never straddled: skip samples next to a boundary).
    if (std::abs(t - e.phases.t_f1) < 2 / rate || std::abs(t - e.phases.t_f2) < 2 / rate || t >= e.phases.t_f2)
      continue;
    const dynamics::SE3 Bm = pose(s[k - 1]["base_pose"]), Bp = pose(s[k + 1]["base_pose"]);
    Eigen::VectorXd nu(13);
    nu << (Bp.p - Bm.p) * rate / 2, angular_rate(Bm.R, Bp.R, 2 / rate), qd;
    dynamics::momentum(chaser, data, nu);
    Eigen::VectorXd arm_only(13);
    arm_only << Eigen::VectorXd::Zero(6), qd;
    dynamics::momentum(chaser, data, nu);
    worst_momentum = std::max(worst_momentum, data.momentum.norm());
    dynamics::momentum(chaser, data, arm_only);
    scale = std::max(scale, data.momentum.norm());
  }
  EXPECT_GT(scale, 0.1);  // the arm moves: the check is not vacuous
  std::printf("pre-grasp momentum residual %.3g of arm-only momentum %.3g\n", worst_momentum, scale);
  EXPECT_LT(worst_momentum, 1e-4 * scale) << "worst " << worst_momentum << " of " << scale;

  // After the grasp the Target is rigid in E, and the compound keeps the Target's momentum.
  const dynamics::SE3 H_ET = pose(s[grasp_index + 1]["ee_pose"]).inverse() * pose(s[grasp_index + 1]["target_pose"]);
  const dynamics::Model compound = dynamics::attach_payload(chaser, ee, models_.target.body(), H_ET);
  dynamics::Data cdata(compound);
  const dynamics::TargetState tg = dynamics::propagate_target(models_.target, t0, e.phases.t_f2);
  const Eigen::Vector3d L_target = dynamics::target_angular_momentum(models_.target, tg);  // v_com = 0
  double worst_compound = 0.0;
  for (std::size_t k = grasp_index + 3; k + 1 < s.size(); k += 37) {
    const dynamics::SE3 H = pose(s[k]["ee_pose"]).inverse() * pose(s[k]["target_pose"]);
    EXPECT_LT((H.p - H_ET.p).norm(), 1e-9);
    EXPECT_LT((H.R - H_ET.R).norm(), 1e-9);
    const dynamics::SE3 B = pose(s[k]["base_pose"]);
    const Eigen::VectorXd q = vecx(s[k]["q"]), qd = vecx(s[k]["qd"]);
    dynamics::forward_kinematics(compound, cdata, B, q);
    const dynamics::SE3 Bm = pose(s[k - 1]["base_pose"]), Bp = pose(s[k + 1]["base_pose"]);
    Eigen::VectorXd nu(13);
    nu << (Bp.p - Bm.p) * rate / 2, angular_rate(Bm.R, Bp.R, 2 / rate), qd;
    dynamics::momentum(compound, cdata, nu);
    // [p; L about B's origin]: with zero linear momentum L is the same about every point.
    worst_compound =
        std::max(worst_compound, (cdata.momentum.tail<3>() - L_target).norm() + cdata.momentum.head<3>().norm());
  }
  std::printf("post-grasp momentum residual %.3g of Target momentum %.3g\n", worst_compound, L_target.norm());
  EXPECT_GT(L_target.norm(), 0.1);
  EXPECT_LT(worst_compound, 1e-3 * L_target.norm()) << worst_compound << " of " << L_target.norm();

  // Limits of the stored scenario (URDF, and as the planner imposes them).
  const json& lim = j["limits"];
  const planner::PlannerSettings& ps = scenario_.planner;
  for (const char* f : {"q_min", "q_max", "q_min_urdf", "q_max_urdf", "qd_max", "qd_max_urdf"})
    ASSERT_EQ(lim[f].size(), 7u) << f;
  for (int i = 0; i < 7; ++i) {
    EXPECT_EQ(lim["q_min_urdf"][i], chaser.q_min(i));
    EXPECT_NEAR(lim["q_min"][i].get<double>(), chaser.q_min(i) + ps.position_margin, 1e-15);
    EXPECT_NEAR(lim["q_max"][i].get<double>(), chaser.q_max(i) - ps.position_margin, 1e-15);
    EXPECT_NEAR(lim["qd_max"][i].get<double>(), chaser.qd_max(i) * ps.velocity_fraction, 1e-15);
  }
  EXPECT_GT(ps.position_margin, 0.0);
  EXPECT_EQ(lim["pitch_mid"], ps.pitch_mid);
  EXPECT_EQ(lim["pitch_delta"], ps.pitch_delta);
  EXPECT_EQ(lim["pixel_velocity_max_x"], ps.pixel_velocity_max_x);
  EXPECT_EQ(lim["pixel_velocity_max_y"], ps.pixel_velocity_max_y);

  // EE twist and camera view, checked against central differences of the exported poses: the EE
  // twist against dp_E/dt and R_IE, the pixel velocities against d/dt of T's CoM in E's
  // coordinates (which is the apparent velocity v_rel the camera sees), pitch and depth directly.
  auto near_boundary = [&](double t) {
    return std::abs(t - e.phases.t_f1) < 2 / rate || std::abs(t - e.phases.t_f2) < 2 / rate;
  };
  double worst_v = 0.0, worst_w = 0.0, worst_pix = 0.0, v_scale = 0.0, pix_scale = 0.0, after_grasp = 0.0;
  for (std::size_t k = 0; k < s.size(); ++k) {
    const json& c = s[k]["camera"];
    for (const char* f : {"pitch", "depth", "pixel_vx", "pixel_vy"}) ASSERT_TRUE(c[f].is_number()) << f << " at " << k;
    ASSERT_EQ(s[k]["ee_twist"].size(), 6u);
    for (int i = 0; i < 6; ++i) ASSERT_TRUE(s[k]["ee_twist"][i].is_number()) << k;
    const dynamics::SE3 E = pose(s[k]["ee_pose"]), T = pose(s[k]["target_pose"]);
    const Eigen::Matrix3d R_TE = T.R.transpose() * E.R;
    EXPECT_NEAR(c["pitch"].get<double>(), std::asin(-R_TE(2, 0)), 1e-9) << k;
    const Eigen::Vector3d r_E = E.R.transpose() * (T.p - E.p);
    EXPECT_NEAR(c["depth"].get<double>(), r_E.z(), 1e-9) << k;
    const double t = s[k]["t"].get<double>();
    if (t > e.phases.t_f2) {
      after_grasp =
          std::max({after_grasp, std::abs(c["pixel_vx"].get<double>()), std::abs(c["pixel_vy"].get<double>())});
    }
    if (k == 0 || k + 1 == s.size() || near_boundary(t)) continue;
    const dynamics::SE3 Em = pose(s[k - 1]["ee_pose"]), Ep = pose(s[k + 1]["ee_pose"]);
    const Eigen::VectorXd tw = vecx(s[k]["ee_twist"]);
    worst_v = std::max(worst_v, ((Ep.p - Em.p) * rate / 2 - tw.head<3>()).norm());
    worst_w = std::max(worst_w, (angular_rate(Em.R, Ep.R, 2 / rate) - tw.tail<3>()).norm());
    v_scale = std::max(v_scale, tw.norm());
    const dynamics::SE3 Tm = pose(s[k - 1]["target_pose"]), Tp = pose(s[k + 1]["target_pose"]);
    const Eigen::Vector3d v_rel = (Ep.R.transpose() * (Tp.p - Ep.p) - Em.R.transpose() * (Tm.p - Em.p)) * rate / 2;
    const Eigen::Vector2d pix(c["pixel_vx"].get<double>(), c["pixel_vy"].get<double>());
    worst_pix = std::max(worst_pix, (pix - v_rel.head<2>() / r_E.z()).norm());
    pix_scale = std::max(pix_scale, pix.norm());
  }
  std::printf("EE twist vs differences: v %.3g, w %.3g of %.3g; pixel velocity %.3g of %.3g\n", worst_v, worst_w,
              v_scale, worst_pix, pix_scale);
  EXPECT_GT(v_scale, 1e-3);
  EXPECT_LT(worst_v, 1e-4 * v_scale);
  EXPECT_LT(worst_w, 1e-4 * v_scale);
  EXPECT_GT(pix_scale, 1e-3);
  EXPECT_LT(worst_pix, 1e-4 * pix_scale);
  EXPECT_LT(after_grasp, 1e-9) << "the Target is rigid in E after the grasp";
}

TEST_F(Cli, ExportCsvHasOneRowPerSample) {
  const std::string out = dir_.file("export.csv");
  const CliRun r = run("db export " + db_ + " -o " + out + " --format csv --rate 10 --grid-index 0,13", dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream in(out);
  std::string header, line;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("grid_index,status,key_omega_x,key_omega_y,key_omega_z,t,phase,q1,", 0), 0u) << header;
  EXPECT_NE(header.find(",grasp_qz,ee_vx,"), std::string::npos);
  EXPECT_NE(header.find(",camera_pixel_vy"), std::string::npos);
  EXPECT_NE(header.find(",camera_pixel_vy,failure_phase,failure_kind,failure_index,failure_t,failure_value,"
                        "failure_bound,failure_solver_status,failure_constraint"),
            std::string::npos)
      << header;
  const auto columns = [](const std::string& l) { return std::count(l.begin(), l.end(), ',') + 1; };
  int rows = 0;
  while (std::getline(in, line)) {
    ++rows;
    EXPECT_EQ(columns(line), columns(header)) << line;
    EXPECT_EQ(line.substr(line.size() - 8), ",,,,,,,,") << "a usable entry has no failure record: " << line;
  }
  EXPECT_EQ(rows, 2 * (235 + 1));  // 23.5 s at 10 Hz, both ends
}

// An unusable entry has no samples: one row with its key, empty sample columns and its failure
// record (the JSON export's failure_record) at the end.
TEST_F(Cli, ExportCsvGivesAnUnusableEntryItsFailureRecord) {
  const std::string out = dir_.file("failed.csv");
  const CliRun r = run("db export " + db_ + " -o " + out + " --format csv --rate 10 --grid-index 4", dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream in(out);
  std::string header, line;
  std::getline(in, header);
  ASSERT_TRUE(std::getline(in, line));
  std::string more;
  EXPECT_FALSE(std::getline(in, more)) << "one row only";
  EXPECT_EQ(line.rfind("4,Infeasible,", 0), 0u) << line;
  EXPECT_NE(line.find(",approach,solver_status,3,7.5,1.7,1.4783,Maximum_Iterations_Exceeded,via[5].qd[3]"),
            std::string::npos)
      << line;
  EXPECT_EQ(std::count(line.begin(), line.end(), ','), std::count(header.begin(), header.end(), ',')) << line;
}

TEST_F(Cli, LookupGivesReferencesAndTheRigidizationTrajectory) {
  const sy::Entry& e = entries_[13];  // the centre node: w = 0
  const CliRun planned = run("lookup --db " + db_ + " --key 0.001,0,0 --rate 10 --json", dir_);
  ASSERT_EQ(planned.code, 0) << planned.err;
  const json j = json::parse(planned.out);
  EXPECT_EQ(j["result"], "Ok");
  EXPECT_EQ(j["entry"]["grid_index"], 13);
  EXPECT_EQ(j["references"]["t"].size(), 186u);  // 0..18.5 s at 10 Hz
  const json& rig = j["rigidization"];
  EXPECT_EQ(rig["source"], "planned");
  ASSERT_EQ(rig["t"].size(), 51u);
  EXPECT_EQ(rig["t"][0], e.phases.t_f2);
  EXPECT_LT((vecx(rig["q"][0]) - e.rigidization.q_start).norm(), 1e-12);
  EXPECT_LT((vecx(rig["q"][50]) - e.rigidization.parameters.col(5)).norm(), 1e-12);
  EXPECT_LT(vecx(rig["qd"][50]).norm(), 1e-12);
  EXPECT_EQ(rig["q"][0].size(), 7u);

  // A measured state off the plan: the synthesized trajectory starts there (Eq. 16).
  Eigen::VectorXd q0 = e.rigidization.q_start + Eigen::VectorXd::Constant(7, 0.01);
  Eigen::VectorXd qd0 = e.rigidization.qd_start + Eigen::VectorXd::Constant(7, -0.005);
  auto csv = [](const Eigen::VectorXd& v) {
    std::ostringstream o;
    o.precision(17);
    for (Eigen::Index i = 0; i < v.size(); ++i) o << (i ? "," : "") << v[i];
    return o.str();
  };
  const CliRun synth =
      run("lookup --db " + db_ + " --key 0,0,0 --q0 " + csv(q0) + " --qd0 " + csv(qd0) + " --t 18.5 --json", dir_);
  ASSERT_EQ(synth.code, 0) << synth.err;
  const json js = json::parse(synth.out);
  EXPECT_EQ(js["rigidization"]["source"], "synthesized");
  ASSERT_EQ(js["rigidization"]["t"].size(), 1u);
  EXPECT_LT((vecx(js["rigidization"]["q"][0]) - q0).norm(), 1e-12);
  EXPECT_LT((vecx(js["rigidization"]["qd"][0]) - qd0).norm(), 1e-12);
  ASSERT_EQ(js["references"]["t"].size(), 1u);  // 18.5 s is also the end of tracking
  // A measured state beyond joint 0's position limit: the synthesized trajectory starts outside the
  // limits, so lookup still prints the JSON with the violation but exits 65 and says which joint.
  const planner::ScenarioModels limits_models = planner::load_models(planner::default_scenario());
  Eigen::VectorXd q_bad = e.rigidization.q_start;
  q_bad[0] = limits_models.chaser.q_max[0] + 0.05;
  const CliRun violated = run("lookup --db " + db_ + " --key 0,0,0 --q0 " + csv(q_bad) + " --qd0 " +
                                  csv(e.rigidization.qd_start) + " --rate 50 --json",
                              dir_);
  EXPECT_EQ(violated.code, 65) << violated.err;
  EXPECT_NE(violated.err.find("limit of joint 0"), std::string::npos) << violated.err;
  const json jv = json::parse(violated.out);
  EXPECT_GE(jv["rigidization"]["limit_check"]["violations"].get<int>(), 1);
  EXPECT_EQ(jv["rigidization"]["limit_check"]["first"]["joint"].get<int>(), 0);
  EXPECT_TRUE(jv["rigidization"]["clamp_margin"].is_null());
  // A grasp 1 deg below joint 0's upper limit and moving towards it: Eq. 16 as derived leaves the
  // limit; --clamp-margin-deg keeps the trajectory inside it (synthesizer.md, the clamp).
  Eigen::VectorXd q_near = e.rigidization.q_start, qd_near = e.rigidization.qd_start;
  q_near[0] = limits_models.chaser.q_max[0] - M_PI / 180.0;
  qd_near[0] = 0.3;
  const std::string near =
      "lookup --db " + db_ + " --key 0,0,0 --q0 " + csv(q_near) + " --qd0 " + csv(qd_near) + " --rate 200 --json";
  const CliRun unclamped = run(near, dir_);
  EXPECT_EQ(unclamped.code, 65) << unclamped.err;
  const CliRun clamped = run(near + " --clamp-margin-deg 0.5", dir_);
  ASSERT_EQ(clamped.code, 0) << clamped.err;
  const json jc = json::parse(clamped.out);
  EXPECT_EQ(jc["rigidization"]["result"], "Ok");
  EXPECT_GT(jc["rigidization"]["num_clamped"].get<int>(), 0);
  EXPECT_NEAR(jc["rigidization"]["clamp_margin"].get<double>(), 0.5 * M_PI / 180.0, 1e-15);
  for (const auto& q : jc["rigidization"]["q"]) EXPECT_LE(q[0].get<double>(), limits_models.chaser.q_max[0]);
  // A margin wider than half a joint's range is refused, naming the option.
  const CliRun wide = run(near + " --clamp-margin-deg 200", dir_);
  EXPECT_EQ(wide.code, 64) << wide.err;
  EXPECT_NE(wide.err.find("--clamp-margin-deg"), std::string::npos) << wide.err;
  // Far outside the grid: nearest entry with a warning.
  const CliRun outside = run("lookup --db " + db_ + " --key 0.5,0,0", dir_);
  EXPECT_EQ(outside.code, 0);
  EXPECT_NE(outside.err.find("outside the covered region"), std::string::npos);
}

// `plan-one` refuses bad input with a sysexits code and a message naming the problem before any
// planning, and leaves no database behind; an existing database of another grid is not touched.
TEST_F(Cli, PlanOneBadInputGivesSysexitsCodesAndWritesNothing) {
  const std::string out = dir_.file("plan.tgdb");
  CliRun r = run("plan-one --key 1,2 --db " + out, dir_);
  EXPECT_EQ(r.code, 64) << r.err;
  EXPECT_NE(r.err.find("--key"), std::string::npos) << r.err;
  r = run("plan-one --key 0,0,x --db " + out, dir_);
  EXPECT_EQ(r.code, 64) << r.err;
  // Non-finite keys: refused by the parser, for plan-one, lookup and simulate alike.
  for (const std::string& cmd : {"plan-one --key nan,0,0 --db " + out, "plan-one --key 0,inf,0 --db " + out,
                                 "lookup --db " + db_ + " --key 0,0,-inf",
                                 "simulate --db " + db_ + " --key nan,0,0 --out " + dir_.file("sim")}) {
    r = run(cmd, dir_);
    EXPECT_EQ(r.code, 64) << cmd << ": " << r.err;
    EXPECT_NE(r.err.find("is not a finite number"), std::string::npos) << cmd << ": " << r.err;
  }
  r = run("plan-one --scenario " + dir_.file("missing.yaml") + " --key 0,0,0 --db " + out, dir_);
  EXPECT_EQ(r.code, 66) << r.err;
  // generate with a missing scenario file: 66 naming the file, no database made.
  r = run("generate --scenario " + dir_.file("missing.yaml") + " --db " + out, dir_);
  EXPECT_EQ(r.code, 66) << r.err;
  EXPECT_NE(r.err.find("missing.yaml"), std::string::npos) << r.err;
  // A malformed config: a planner field of the wrong type, named in the message.
  std::string text = scenario_.text;
  const std::string field = "via_points: 15";
  ASSERT_NE(text.find(field), std::string::npos);
  text.replace(text.find(field), field.size(), "via_points: fifteen");
  scenario_file();  // writes the model files next to it
  std::ofstream(dir_.file("bad.yaml")) << text;
  r = run("plan-one --scenario " + dir_.file("bad.yaml") + " --key 0,0,0 --db " + out, dir_);
  EXPECT_EQ(r.code, 78) << r.err;
  EXPECT_NE(r.err.find("via_points"), std::string::npos) << r.err;
  EXPECT_FALSE(std::ifstream(out).good()) << "a database was created for bad input";
  // The fixture's database has another grid: refused (65, bad data) before planning, unchanged.
  const auto before = Reader(db_).read_entries().size();
  r = run("plan-one --key 0,0,0 --db " + db_, dir_);
  EXPECT_EQ(r.code, 65) << r.err;
  EXPECT_EQ(Reader(db_).read_entries().size(), before);
}

// The structured failure record through the commands: `db export --format json` and `db coverage`
// print it, a file of schema version 3 (no record column) is read and validated as is, and
// `plan-one` on a scenario that cannot succeed prints the record it stores.
TEST_F(Cli, FailureRecordsArePrintedAndVersion3FilesRead) {
  const std::string out = dir_.file("failed.json");
  const CliRun r = run("db export " + db_ + " -o " + out + " --format json --rate 5 --grid-index 4,0", dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream in(out);
  const json j = json::parse(in);
  ASSERT_EQ(j["entries"].size(), 2u);
  for (const json& e : j["entries"]) {
    if (e["grid_index"] == 0) {
      EXPECT_TRUE(e["failure_record"].is_null());
      EXPECT_EQ(e["failure"], "");
      continue;
    }
    const json& f = e["failure_record"];
    EXPECT_EQ(f["phase"], "approach");
    EXPECT_EQ(f["kind"], "solver_status");
    EXPECT_EQ(f["index"], 3);
    EXPECT_EQ(f["t"], 7.5);
    EXPECT_EQ(f["value"], 1.7);
    EXPECT_EQ(f["bound"], 1.4783);
    EXPECT_EQ(f["solver_status"], "Maximum_Iterations_Exceeded");
    EXPECT_EQ(f["constraint"], "via[5].qd[3]");
    EXPECT_EQ(f["text"], sy::describe(entries_[4].failure_record));
    EXPECT_EQ(e["failure"], entries_[4].failure);
  }
  const CliRun cov = run("db coverage --json " + db_, dir_);
  ASSERT_EQ(cov.code, 0) << cov.err;
  const json jc = json::parse(cov.out);
  EXPECT_EQ(jc["failure_causes"]["approach/solver_status"]["count"], 1);
  EXPECT_EQ(jc["failure_causes"]["approach/solver_status"]["ranges"], "4");
  const CliRun cov_text = run("db coverage " + db_, dir_);
  EXPECT_NE(cov_text.out.find("approach/solver_status 1: 4"), std::string::npos) << cov_text.out;

  // Version 3: the same file without the column (and without the failed row, whose checksum covers
  // its record; version 3 rows had none).
  const std::string v3 = dir_.file("v3.tgdb");
  std::filesystem::copy_file(db_, v3);
  sql(v3,
      "DELETE FROM entry WHERE grid_index = 4; ALTER TABLE entry DROP COLUMN failure_record; "
      "PRAGMA user_version = 3;");
  const CliRun info = run("db info --json " + v3, dir_);
  ASSERT_EQ(info.code, 0) << info.err;
  EXPECT_EQ(json::parse(info.out)["schema_version"], 3);
  const CliRun val = run("db validate " + v3, dir_);
  EXPECT_EQ(val.code, 0) << val.out << val.err;
  EXPECT_EQ(run("db diff " + db_ + " " + v3, dir_).code, 1);  // entry 4 removed, nothing else
  const CliRun m = run("db merge --json -o " + dir_.file("m4.tgdb") + " " + v3, dir_);
  ASSERT_EQ(m.code, 0) << m.err;
  EXPECT_EQ(json::parse(m.out)["added"], 26);
  EXPECT_EQ(json::parse(run("db info --json " + dir_.file("m4.tgdb"), dir_).out)["schema_version"], 4);

  // plan-one on a scenario whose approach cannot converge in 5 iterations: exit 70 (solver failed),
  // the record printed and stored.
  std::string text = scenario_.text;
  for (const auto& [from, to] : {std::pair<std::string, std::string>{"max_iter: 400", "max_iter: 5"},
                                 {"velocity_fraction: 0.9", "velocity_fraction: 0.0001"}}) {
    ASSERT_NE(text.find(from), std::string::npos) << from;
    text.replace(text.find(from), from.size(), to);
  }
  scenario_file();  // the model files next to it
  std::ofstream(dir_.file("failing.yaml")) << text;
  const std::string planned = dir_.file("failing.tgdb");
  const CliRun p =
      run("plan-one --scenario " + dir_.file("failing.yaml") + " --key 0,0,0 --db " + planned + " --json", dir_);
  ASSERT_EQ(p.code, 70) << p.err;
  const json jp = json::parse(p.out);
  const json& f = jp["failure_record"];
  ASSERT_TRUE(f.is_object()) << p.out;
  EXPECT_EQ(f["phase"], "approach");
  EXPECT_EQ(f["kind"], "solver_status");
  EXPECT_EQ(f["solver_status"], "Maximum_Iterations_Exceeded");
  EXPECT_EQ(f["constraint"], jp["approach"]["worst_constraint"]);
  EXPECT_EQ(jp["starts"][0]["failure_record"], f);
  const std::vector<sy::Entry> stored = Reader(planned).read_entries();
  ASSERT_EQ(stored.size(), 1u);
  EXPECT_EQ(sy::describe(stored[0].failure_record), f["text"].get<std::string>());
  EXPECT_EQ(stored[0].failure_record.solver_status, "Maximum_Iterations_Exceeded");
}

}  // namespace
}  // namespace tumblegrasp::database::testing
