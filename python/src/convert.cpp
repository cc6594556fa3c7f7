// Conversions between Python objects and the project's types, and the shared handles.
#include <cmath>
#include <string>

#include "bindings.hpp"
#include "tumblegrasp/core/error.hpp"

namespace tumblegrasp::python {

std::vector<double> read_vector(py::handle obj, long n, const char* what) {
  std::vector<double> out;
  if (PyList_Check(obj.ptr()) || PyTuple_Check(obj.ptr())) {  // the fast path of lookup([wx, wy, wz])
    const Py_ssize_t size = PySequence_Fast_GET_SIZE(obj.ptr());
    PyObject** items = PySequence_Fast_ITEMS(obj.ptr());
    out.resize(static_cast<std::size_t>(size));
    for (Py_ssize_t i = 0; i < size; ++i) {
      const double v = PyFloat_AsDouble(items[i]);
      if (v == -1.0 && PyErr_Occurred()) {
        PyErr_Clear();
        throw py::type_error(std::string(what) + ": item " + std::to_string(i) + " is not a number");
      }
      out[static_cast<std::size_t>(i)] = v;
    }
  } else {
    py::array_t<double, py::array::c_style | py::array::forcecast> a;
    try {
      a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
    } catch (const py::error_already_set&) {
    }
    if (!a) throw py::type_error(std::string(what) + ": expected a sequence or array of numbers");
    if (a.ndim() != 1)
      throw py::value_error(std::string(what) + ": expected a 1-D array, got " + std::to_string(a.ndim()) +
                            " dimensions");
    out.assign(a.data(), a.data() + a.size());
  }
  if (n >= 0 && static_cast<long>(out.size()) != n)
    throw py::value_error(std::string(what) + ": expected " + std::to_string(n) + " values, got " +
                          std::to_string(out.size()));
  return out;
}

std::vector<double> read_times(py::handle obj, bool& scalar, const char* what) {
  scalar = PyFloat_Check(obj.ptr()) || PyLong_Check(obj.ptr()) ||
           (py::isinstance<py::array>(obj) && py::reinterpret_borrow<py::array>(obj).ndim() == 0);
  if (scalar) return {py::cast<double>(obj)};
  return read_vector(obj, -1, what);
}

py::array_t<double> new_array(std::size_t rows, std::size_t n, bool scalar) {
  if (scalar) return py::array_t<double>(std::vector<py::ssize_t>{static_cast<py::ssize_t>(n)});
  return py::array_t<double>(std::vector<py::ssize_t>{static_cast<py::ssize_t>(rows), static_cast<py::ssize_t>(n)});
}

py::dict failure_record_dict(const sy::FailureRecord& r) {
  py::dict d;
  d["phase"] = sy::to_string(r.phase);
  d["kind"] = sy::to_string(r.kind);
  d["index"] = r.index;
  d["t"] = r.t;
  d["value"] = r.value;
  d["bound"] = r.bound;
  d["solver_status"] = r.solver_status;
  d["constraint"] = r.constraint;
  d["description"] = sy::describe(r);
  return d;
}

py::dict pose_dict(const dynamics::SE3& H) {
  py::dict d;
  d["position"] = Eigen::Vector3d(H.p);
  d["quaternion_wxyz"] = dynamics::quaternion_wxyz(H.R);
  return d;
}

ScenarioPtr load_scenario(const std::string& path) {
  auto h = std::make_shared<ScenarioHandle>();
  h->scenario = planner::load_scenario_file(path);
  h->models = planner::load_models(h->scenario);
  return h;
}

ScenarioPtr stored_scenario(const database::Metadata& meta, const std::string& path) {
  auto h = std::make_shared<ScenarioHandle>();
  try {
    h->scenario = planner::scenario_from_bundle(meta.scenario.text, path + ":scenario", meta.scenario.files);
    h->models = planner::load_models(h->scenario);
  } catch (const Error& e) {
    throw Error(path + ": the stored scenario cannot be rebuilt: " + e.what(), ErrorKind::Data);
  }
  return h;
}

std::shared_ptr<const planner::ManeuverTrajectory> TrajectorySlot::get(const ScenarioHandle& s, const sy::Entry& e) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (!trajectory_) trajectory_ = std::make_shared<const planner::ManeuverTrajectory>(s.scenario, s.models, e);
  return trajectory_;
}

}  // namespace tumblegrasp::python
