#pragma once
// What the binding sources share: the handles the Python classes wrap, and the conversions
// between numpy and the project's types. Units and frames are the C++ API's (SI; poses H_I(body)
// as position (m) + quaternion [w, x, y, z] in I; twists [v; w]).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Core>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "tumblegrasp/database/database.hpp"
#include "tumblegrasp/planner/maneuver.hpp"
#include "tumblegrasp/planner/plan.hpp"
#include "tumblegrasp/planner/scenario.hpp"
#include "tumblegrasp/synthesizer/synthesizer.hpp"

namespace tumblegrasp::python {

namespace py = pybind11;
namespace sy = synthesizer;

/// A scenario with its loaded models (immutable once made; shared by databases and entries).
struct ScenarioHandle {
  planner::Scenario scenario;
  planner::ScenarioModels models;
};
using ScenarioPtr = std::shared_ptr<const ScenarioHandle>;

/// Loads a scenario file (Error naming the file and field otherwise).
ScenarioPtr load_scenario(const std::string& path);
/// The scenario stored in a database, rebuilt; Error(Data) naming `path` if it cannot be.
ScenarioPtr stored_scenario(const database::Metadata& meta, const std::string& path);

/// The replay of one entry, built on first use and shared by every Entry object of that entry.
class TrajectorySlot {
 public:
  /// The trajectory (built from `scenario` and `entry` on the first call; thread-safe).
  std::shared_ptr<const planner::ManeuverTrajectory> get(const ScenarioHandle& scenario, const sy::Entry& entry);

 private:
  std::mutex mutex_;
  std::shared_ptr<const planner::ManeuverTrajectory> trajectory_;
};

/// One entry as Python sees it. `owner` keeps `entry` alive (a database's table, or the plan
/// result itself); `scenario` is what it was planned for.
struct EntryHandle {
  std::shared_ptr<const void> owner;
  const sy::Entry* entry = nullptr;
  ScenarioPtr scenario;
  std::shared_ptr<TrajectorySlot> slot;
  // How it was found: lookup's result name and distance (scaled key metric), coverage; plan_one's
  // per-start records. Empty / NaN when not applicable.
  std::string lookup_result;
  double distance = std::numeric_limits<double>::quiet_NaN();
  std::string coverage;
  std::vector<planner::StartRecord> starts;
};

/// An open database: the checked Reader's metadata, its Table and the stored scenario.
struct DatabaseHandle {
  std::string path;
  database::Metadata metadata;
  database::Progress progress;
  std::string fingerprint;
  sy::Table table;
  ScenarioPtr scenario;
  std::vector<std::shared_ptr<TrajectorySlot>> slots;  // one per table entry
  sy::Selection selection;                             // lookup's scratch (used under the GIL)
};

// ---- conversions -----------------------------------------------------------------------------

/// `n` finite-or-not doubles from a Python sequence or a 1-D array (TypeError/ValueError naming
/// `what` and the expected size otherwise). `n` < 0 accepts any length.
std::vector<double> read_vector(py::handle obj, long n, const char* what);
/// Times from a scalar or a 1-D array; `scalar` tells which it was.
std::vector<double> read_times(py::handle obj, bool& scalar, const char* what);
/// A (rows x n) float64 array, or a 1-D array of n values when `scalar`.
py::array_t<double> new_array(std::size_t rows, std::size_t n, bool scalar);
py::dict failure_record_dict(const sy::FailureRecord& r);
py::dict pose_dict(const dynamics::SE3& H);

// ---- module parts (one per source file) --------------------------------------------------------
void bind_scenario(py::module_& m);
void bind_database(py::module_& m);
void bind_entry(py::module_& m);
void bind_simulate(py::module_& m);

}  // namespace tumblegrasp::python
