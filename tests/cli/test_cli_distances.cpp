// `db export` with collision distances and `scripts/plot_entry.py`'s distance panel, through the
// binary: a key planned by plan-one on the tiny test grid's scenario with a `collision` section
// (allowed pairs as docs/collision.md explains), exported as JSON and CSV. The exported minima are
// recomputed independently from the exported joints and poses (forward kinematics and
// collision::compute_distances here, the grouping and the near-grasp rule written out again) and
// must agree to 1e-9 m, as must every pair at every sample (--every-pair). Without a collision
// section the export has no distance field; a bad --scenario names the file.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <vector>

#include "../common/cli_run.hpp"
#include "../common/json_fields.hpp"
#include "../common/rows_free_scenario.hpp"
#include "../database/test_support.hpp"
#include "tumblegrasp/database/database.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::database::testing {
namespace {

using nlohmann::json;
using test::CliRun;
using test::load_json;
using test::pose;
using test::run_cli;
using test::vecx;

// The wrist's coarse cylinders of links 5 and 7 overlap at the ready pose; the gripper closes on the
// ring (docs/collision.md).
constexpr const char* kSection =
    "collision: {allowed_pairs: [[iiwa_link_5, iiwa_link_7]], allowed_near_grasp: [[gripper, adapter_ring]]}\n";
constexpr const char* kGroups[3] = {"target", "bus", "self"};

std::string slurp(const std::string& path) {
  return test::slurp(path);
}

// tests/cli/data/tiny_grid.yaml with its model paths made absolute (it is written to a temporary
// directory) and `extra` appended.
std::string tiny_scenario(const TempDir& dir, const std::string& name, const std::string& extra) {
  std::string text = slurp(std::string(TUMBLEGRASP_TEST_DATA_DIR) + "/tiny_grid.yaml");
  const std::string rel = "../../../models/", abs = std::string(TUMBLEGRASP_SOURCE_DIR) + "/models/";
  for (std::size_t at; (at = text.find(rel)) != std::string::npos;) text.replace(at, rel.size(), abs);
  const std::string path = dir.file(name);
  std::ofstream(path) << text << extra;
  return path;
}

// A PNG with the figure's size from its IHDR chunk; {0, 0} if it is not one.
std::pair<std::uint32_t, std::uint32_t> png_size(const std::string& path) {
  const std::vector<char> b = read_bytes(path);
  const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (b.size() < 24 || std::memcmp(b.data(), sig, 8) != 0 || std::string(b.data() + 12, 4) != "IHDR") return {0, 0};
  auto be32 = [&](std::size_t o) {
    std::uint32_t v = 0;
    for (std::size_t i = 0; i < 4; ++i) v = (v << 8) | static_cast<unsigned char>(b[o + i]);
    return v;
  };
  return {be32(16), be32(20)};
}

int run_plot(const std::string& args, const TempDir& dir, std::string& err) {
  const std::string err_file = dir.file("plot.err");
  const std::string cmd = std::string("/usr/bin/python3 ") + TUMBLEGRASP_SOURCE_DIR + "/scripts/plot_entry.py " +
                          "--tumblegrasp " + TUMBLEGRASP_CLI_PATH + " " + args + " >/dev/null 2>" + err_file;
  const int status = std::system(cmd.c_str());
  err = slurp(err_file);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// One key planned with collision checking on (1.5 deg/s about x: the Target moves).
class PlannedDistances : public ::testing::Test {
 protected:
  void SetUp() override {
    scenario_ = tiny_scenario(dir_, "tiny_collision.yaml", kSection);
    db_ = dir_.file("planned.tgdb");
    const CliRun r =
        run_cli("plan-one --first-usable --scenario " + scenario_ + " --key 0.026179938779914945,0,0 --db " + db_, dir_,
                "plan");
    ASSERT_EQ(r.code, 0) << r.err;
  }
  TempDir dir_;
  std::string scenario_, db_;
};

TEST_F(PlannedDistances, ExportKeepsHalfTheMarginsAndAgreesWithARecomputation) {
  const std::string out = dir_.file("export.json");
  const CliRun r = run_cli("db export " + db_ + " -o " + out + " --format json --rate 20", dir_, "export");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = load_json(out);

  // The stored scenario's models, rebuilt as the export does; the test's own collision model.
  const Reader reader(db_);
  const planner::Scenario sc =
      planner::scenario_from_bundle(reader.metadata().scenario.text, "stored", reader.metadata().scenario.files);
  const planner::ScenarioModels models = planner::load_models(sc);
  ASSERT_NE(models.collision, nullptr);
  const collision::CollisionModel& cm = *models.collision;
  const auto& pairs = cm.pairs();

  ASSERT_TRUE(j.contains("collision"));
  const json& head = j["collision"];
  EXPECT_EQ(head["source"], "database");
  EXPECT_EQ(head["nominal_margin_fraction"], 0.5);
  EXPECT_EQ(head["margins"]["target"], 0.05);
  EXPECT_EQ(head["margins"]["bus"], 0.05);
  EXPECT_EQ(head["margins"]["self"], 0.02);
  ASSERT_EQ(head["pairs"].size(), pairs.size());
  EXPECT_EQ(cm.pair_id("iiwa_link_5", "iiwa_link_7"), -1) << "allowed pairs are not checked";
  const int ring = cm.pair_id("gripper", "adapter_ring");
  ASSERT_GE(ring, 0);
  EXPECT_TRUE(head["pairs"][static_cast<std::size_t>(ring)]["near_grasp_allowed"].get<bool>());
  for (std::size_t i = 0; i < pairs.size(); ++i) EXPECT_EQ(head["pairs"][i]["name"], pairs[i].name);

  ASSERT_EQ(j["entries"].size(), 1u);
  const json& e = j["entries"][0];
  ASSERT_TRUE(e["status"] == "Optimal" || e["status"] == "Acceptable") << e["status"];
  const double t_f1 = e["phases"]["t_f1"].get<double>();
  const json& samples = e["samples"];
  ASSERT_GT(samples.size(), 400u);

  // Independent recomputation: per sample every pair, the group minima and per pair its minimum.
  dynamics::Data fk(models.chaser);
  collision::CollisionData cd(cm);
  std::vector<double> pair_min(pairs.size(), INFINITY);
  std::vector<int> pair_samples(pairs.size(), 0);
  std::map<double, std::vector<double>> at_time;  // t -> every pair's recomputed distance
  double worst = 0.0, lowest_over_half[3] = {INFINITY, INFINITY, INFINITY};
  int approach_samples = 0;
  for (const json& s : samples) {
    const std::string phase = s["phase"];
    const double t = s["t"].get<double>();
    EXPECT_EQ(phase == "approach", t < t_f1) << "t = " << t;
    approach_samples += phase == "approach";
    dynamics::forward_kinematics(models.chaser, fk, dynamics::SE3::Identity(), vecx(s["q"]));
    collision::compute_distances(cm, cd, fk, pose(s["base_pose"]), pose(s["target_pose"]), false);
    double group_min[3] = {INFINITY, INFINITY, INFINITY};
    auto& all = at_time[t];
    for (const collision::PairDistance& p : cd.pairs) all.push_back(p.distance);
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      if (phase != "approach" && pairs[i].near_grasp_allowed) continue;  // the re-check's rule
      const double d = cd.pairs[i].distance;
      auto& g = group_min[static_cast<int>(pairs[i].group)];
      g = std::min(g, d);
      ++pair_samples[i];
      pair_min[i] = std::min(pair_min[i], d);
    }
    ASSERT_TRUE(s.contains("distances")) << "t = " << t;
    for (int g = 0; g < 3; ++g) {
      const json& x = s["distances"][kGroups[g]];
      const double d = x["distance"].get<double>();
      worst = std::max(worst, std::abs(d - group_min[g]));
      // The named pair attains the minimum (another pair may tie with it).
      const std::string name = x["pair"];
      const auto it = std::find_if(pairs.begin(), pairs.end(), [&](const auto& p) { return p.name == name; });
      ASSERT_NE(it, pairs.end()) << name;
      EXPECT_EQ(kGroups[static_cast<int>(it->group)], std::string(kGroups[g])) << name;
      EXPECT_NEAR(cd.pairs[static_cast<std::size_t>(it - pairs.begin())].distance, group_min[g], 1e-9) << name;
      EXPECT_EQ(x["margin"].get<double>(), it->margin);
      lowest_over_half[g] = std::min(lowest_over_half[g], d - 0.5 * it->margin);
    }
  }
  std::printf("exported group minima vs recomputation: worst difference %.2e m over %zu samples\n", worst,
              samples.size());
  EXPECT_LE(worst, 1e-9);
  for (int g = 0; g < 3; ++g) {
    std::printf("%s: lowest distance - half margin %.4f m\n", kGroups[g], lowest_over_half[g]);
    EXPECT_GE(lowest_over_half[g], 0.0) << kGroups[g] << ": a usable entry keeps half the margin (the re-check's)";
  }

  // The per-pair summary and the per-group summary.
  const json& pd = e["pair_distances"];
  ASSERT_EQ(pd.size(), pairs.size());
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    SCOPED_TRACE(pairs[i].name);
    EXPECT_EQ(pd[i]["pair"], pairs[i].name);
    EXPECT_EQ(pd[i]["group"], kGroups[static_cast<int>(pairs[i].group)]);
    EXPECT_EQ(pd[i]["samples"].get<int>(), pair_samples[i]);
    EXPECT_NEAR(pd[i]["min_distance"].get<double>(), pair_min[i], 1e-9);
    // The time of the minimum: a sample where the pair is that close (not necessarily the first here: a pair
    // rigid after the grasp ties with itself to rounding, and the poses here are the rounded ones).
    const auto at = at_time.find(pd[i]["t"].get<double>());
    ASSERT_NE(at, at_time.end());
    EXPECT_NEAR(at->second[i], pair_min[i], 1e-9);
    EXPECT_NE(pd[i]["phase"], nullptr);
    EXPECT_GE(pd[i]["min_distance"].get<double>(), 0.5 * pairs[i].margin);
  }
  EXPECT_EQ(pd[static_cast<std::size_t>(ring)]["samples"].get<int>(), approach_samples)
      << "gripper/adapter_ring counts in the approach only";
  EXPECT_EQ(pd[static_cast<std::size_t>(ring)]["phase"], "approach");
  for (int g = 0; g < 3; ++g) {
    const json& x = e["distance_summary"][kGroups[g]];
    double m = INFINITY;
    for (const json& s : samples) m = std::min(m, s["distances"][kGroups[g]]["distance"].get<double>());
    EXPECT_EQ(x["min_distance"].get<double>(), m) << kGroups[g];
    const int id = [&] {
      for (std::size_t i = 0; i < pairs.size(); ++i)
        if (pairs[i].name == x["pair"]) return static_cast<int>(i);
      return -1;
    }();
    ASSERT_GE(id, 0);
    EXPECT_EQ(pd[static_cast<std::size_t>(id)]["min_distance"].get<double>(), m);
    std::printf("closest %s pair: %s, %.4f m at t = %.2f s (%s)\n", kGroups[g], x["pair"].get<std::string>().c_str(), m,
                x["t"].get<double>(), x["phase"].get<std::string>().c_str());
  }

  // After the grasp the Target is rigid in E: the gripper's distance to the body stays put.
  const int body = cm.pair_id("gripper", "body");
  ASSERT_GE(body, 0);
  std::vector<double> after;
  for (const json& s : samples)
    if (s["phase"] == "rigidization") {
      dynamics::forward_kinematics(models.chaser, fk, dynamics::SE3::Identity(), vecx(s["q"]));
      collision::compute_distances(cm, cd, fk, pose(s["base_pose"]), pose(s["target_pose"]), false);
      after.push_back(cd.pairs[static_cast<std::size_t>(body)].distance);
    }
  ASSERT_FALSE(after.empty());
  for (double d : after) EXPECT_NEAR(d, after.front(), 1e-9);

  // --every-pair: every pair's distance at every sample, null where it does not count.
  const std::string every = dir_.file("every.json");
  ASSERT_EQ(run_cli("db export " + db_ + " -o " + every + " --format json --rate 20 --every-pair", dir_, "every").code,
            0);
  const json je = load_json(every)["entries"][0];
  ASSERT_EQ(je["samples"].size(), samples.size());
  double worst_every = 0.0;
  for (const json& s : je["samples"]) {
    const json& d = s["pair_distances"];
    ASSERT_EQ(d.size(), pairs.size());
    const std::vector<double>& mine = at_time.at(s["t"].get<double>());
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      if (s["phase"] != "approach" && pairs[i].near_grasp_allowed) {
        EXPECT_TRUE(d[i].is_null()) << pairs[i].name << " at t = " << s["t"];
        continue;
      }
      worst_every = std::max(worst_every, std::abs(d[i].get<double>() - mine[i]));
    }
  }
  EXPECT_LE(worst_every, 1e-9);
  EXPECT_EQ(je["pair_distances"], e["pair_distances"]) << "the summary does not depend on --every-pair";

  // CSV: the same minima, pair names and margins in the three column triples at the end.
  const std::string csv = dir_.file("export.csv");
  ASSERT_EQ(run_cli("db export " + db_ + " -o " + csv + " --format csv --rate 20", dir_, "csv").code, 0);
  std::ifstream in(csv);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_NE(line.find(",camera_pixel_vy,dist_target,dist_target_pair,margin_target,dist_bus,dist_bus_pair,margin_bus,"
                      "dist_self,dist_self_pair,margin_self"),
            std::string::npos)
      << line;
  // The triples by their header names (the failure record's columns follow them).
  const auto split = [](const std::string& l) {
    std::vector<std::string> cells;
    std::stringstream ss(l + ",");  // a trailing comma keeps a last empty cell
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    return cells;
  };
  const std::vector<std::string> names = split(line);
  const auto first = std::find(names.begin(), names.end(), "dist_target");
  ASSERT_NE(first, names.end());
  const auto c0 = static_cast<std::size_t>(first - names.begin());
  std::size_t k = 0;
  for (; std::getline(in, line); ++k) {
    ASSERT_LT(k, samples.size());
    const std::vector<std::string> cells = split(line);
    ASSERT_EQ(cells.size(), names.size()) << line;
    for (int g = 0; g < 3; ++g) {
      const json& x = samples[k]["distances"][kGroups[g]];
      const std::size_t c = c0 + 3 * static_cast<std::size_t>(g);
      EXPECT_NEAR(std::stod(cells[c]), x["distance"].get<double>(), 1e-15);
      EXPECT_EQ(cells[c + 1], x["pair"].get<std::string>());
      EXPECT_EQ(std::stod(cells[c + 2]), x["margin"].get<double>());
    }
  }
  EXPECT_EQ(k, samples.size());
}

TEST_F(PlannedDistances, PlotEntryDrawsTheDistancePanel) {
  const std::string png = dir_.file("entry.png");
  std::string err;
  ASSERT_EQ(run_plot("--db " + db_ + " --out " + png, dir_, err), 0) << err;
  EXPECT_EQ(err.find("Warning"), std::string::npos) << err;
  const auto [w, h] = png_size(png);
  EXPECT_EQ(w, 1500u);
  EXPECT_EQ(h, 1600u) << "seven panels: the distance row below the six of a plot without distances";
  EXPECT_GT(std::filesystem::file_size(png), 60'000u);
  if (const char* keep = std::getenv("TUMBLEGRASP_PLOT_KEEP"))  // a directory: keep the PNG to look at
    std::filesystem::copy_file(png, std::string(keep) + "/plot_entry_distances_test.png",
                               std::filesystem::copy_options::overwrite_existing);
}

// A database for the default scenario without its collision section with one synthetic usable entry.
class UncheckedDatabase : public ::testing::Test {
 protected:
  void SetUp() override {
    const planner::Scenario scenario = tumblegrasp::test::rows_free_default_scenario();
    const planner::ScenarioModels models = planner::load_models(scenario);
    ASSERT_EQ(models.collision, nullptr);
    Metadata meta = test_metadata(planner::scenario_signature(scenario));
    meta.scenario.text = scenario.text;
    meta.scenario.files = scenario.files;
    meta.scenario.source = scenario.source;
    db_ = dir_.file("db.tgdb");
    std::mt19937_64 rng(5);
    Writer w(db_, meta);
    sy::Entry e = make_entry(meta.grid, kUsable, rng, 31);
    e.target = {models.target.mass, models.target.principal_inertia};
    w.write(e);
    sy::Entry f = make_failed_entry(meta.grid, kFailed, sy::EntryStatus::Infeasible, rng());
    f.target = e.target;
    w.write(f);
  }
  // The usable entry of an export (the failed one comes first, by grid index).
  static const json& usable(const json& j) {
    EXPECT_EQ(j["entries"].size(), 2u);
    EXPECT_EQ(j["entries"][0]["grid_index"], kFailed);
    return j["entries"][1];
  }
  static constexpr std::int64_t kUsable = 26, kFailed = 4;
  TempDir dir_;
  std::string db_;
};

TEST_F(UncheckedDatabase, WithoutACollisionSectionTheExportIsAsBefore) {
  const std::string out = dir_.file("plain.json");
  ASSERT_EQ(run_cli("db export " + db_ + " -o " + out + " --format json", dir_).code, 0);
  const json j = load_json(out);
  EXPECT_FALSE(j.contains("collision"));
  const json& e = usable(j);
  EXPECT_FALSE(e.contains("pair_distances"));
  EXPECT_FALSE(e.contains("distance_summary"));
  ASSERT_FALSE(e["samples"].empty());
  for (const json& s : e["samples"]) EXPECT_FALSE(s.contains("distances"));

  const std::string csv = dir_.file("plain.csv");
  ASSERT_EQ(run_cli("db export " + db_ + " -o " + csv + " --format csv", dir_).code, 0);
  std::ifstream in(csv);
  std::string header;
  std::getline(in, header);
  EXPECT_NE(header.find(",camera_pixel_vy,failure_phase,"), std::string::npos) << "no distance columns: " << header;

  const std::string png = dir_.file("plain.png");
  std::string err;
  ASSERT_EQ(run_plot("--db " + db_ + " --out " + png, dir_, err), 0) << err;
  EXPECT_EQ(png_size(png), std::make_pair(1500u, 1200u)) << "six panels, as before";
}

TEST_F(UncheckedDatabase, ScenarioOptionReportsItsCollisionSection) {
  const std::string sc =
      tiny_scenario(dir_, "wider.yaml",
                    "collision: {margin_target_m: 0.08, allowed_pairs: [[iiwa_link_5, iiwa_link_7]], "
                    "allowed_near_grasp: [[gripper, adapter_ring]]}\n");
  const std::string out = dir_.file("checked.json");
  const CliRun r = run_cli("db export " + db_ + " -o " + out + " --format json --scenario " + sc, dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << "the same URDFs as the stored scenario: " << r.err;
  const json j = load_json(out);
  EXPECT_EQ(j["collision"]["source"], sc);
  EXPECT_EQ(j["collision"]["margins"]["target"], 0.08);
  EXPECT_NE(r.err.find("with the signed distances of 65 collision pairs"), std::string::npos) << r.err;
  const json& failed = j["entries"][0];
  EXPECT_TRUE(failed["samples"].empty());
  EXPECT_FALSE(failed.contains("pair_distances")) << "an unusable entry has no maneuver to measure";
  EXPECT_FALSE(failed.contains("distance_summary"));
  const json& e = usable(j);
  EXPECT_EQ(e["pair_distances"].size(), j["collision"]["pairs"].size());
  for (const json& s : e["samples"])
    for (const char* g : kGroups) {
      ASSERT_TRUE(s["distances"][g]["distance"].is_number()) << g;
      EXPECT_EQ(s["distances"][g]["margin"], std::string(g) == "target" ? 0.08 : std::string(g) == "bus" ? 0.05 : 0.02);
    }

  // plot_entry.py passes --scenario on: the distance panel appears.
  const std::string png = dir_.file("checked.png");
  std::string err;
  ASSERT_EQ(run_plot("--db " + db_ + " --index 26 --scenario " + sc + " --out " + png, dir_, err), 0) << err;
  EXPECT_EQ(png_size(png), std::make_pair(1500u, 1600u));
  const std::string none = dir_.file("none.png");
  EXPECT_EQ(
      run_plot("--db " + db_ + " --index 26 --scenario " + dir_.file("missing.yaml") + " --out " + none, dir_, err), 2);
  EXPECT_NE(err.find("missing.yaml: cannot open"), std::string::npos) << err;
  EXPECT_EQ(err.find("Traceback"), std::string::npos) << err;
  EXPECT_FALSE(std::filesystem::exists(none));
}

TEST_F(UncheckedDatabase, BadScenarioOptionNamesTheFile) {
  const std::string invalid = dir_.file("invalid.yaml");
  std::ofstream(invalid) << "name: [\n";
  const std::string bad_pair =
      tiny_scenario(dir_, "bad_pair.yaml", "collision: {allowed_pairs: [[iiwa_link_5, nope]]}\n");
  const std::string negative = tiny_scenario(dir_, "negative.yaml", "collision: {margin_bus_m: -0.01}\n");
  const std::string none = tiny_scenario(dir_, "none.yaml", "");
  const std::string off = tiny_scenario(dir_, "off.yaml", "collision: {enabled: false}\n");
  struct Case {
    std::string name, args, needle;
    int code;
  };
  const std::string out = dir_.file("never.json");
  const std::string base = "db export " + db_ + " -o " + out + " --format json --scenario ";
  const std::vector<Case> cases = {
      {"missing file", base + dir_.file("missing.yaml"), "missing.yaml: cannot open", 66},
      {"invalid yaml", base + invalid, "invalid.yaml:", 78},
      {"allowed pair naming no link", base + bad_pair, "bad_pair.yaml: field 'collision.allowed_pairs[0]'", 78},
      {"negative margin", base + negative, "negative.yaml: field 'collision.margin_bus_m'", 78},
      {"no collision section", base + none, "none.yaml: field 'collision'", 78},
      {"checking disabled", base + off, "off.yaml: field 'collision'", 78},
      {"sqlite export", "db export " + db_ + " -o " + out + " --scenario " + none, "only json and csv", 64},
      {"every pair without a section", "db export " + db_ + " -o " + out + " --format json --every-pair",
       "--every-pair: " + db_ + " stores a scenario without a collision section", 64},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const CliRun r = run_cli(c.args, dir_);
    EXPECT_EQ(r.code, c.code) << r.err;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(out));
  }
}

}  // namespace
}  // namespace tumblegrasp::database::testing
