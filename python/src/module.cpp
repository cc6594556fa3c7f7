// The extension module tumblegrasp._core (re-exported by tumblegrasp/__init__.py).
// Errors: tumblegrasp::Error becomes tumblegrasp.Error (a RuntimeError) with the same message and
// its kind ("config", "data", "no_input", "io", "usage") as `.kind`; other std exceptions become
// pybind11's usual Python exceptions (std::invalid_argument -> ValueError, others RuntimeError),
// again with the same message.
#include "bindings.hpp"

#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/database/metadata.hpp"

namespace tumblegrasp::python {
namespace {

const char* kind_name(ErrorKind k) {
  switch (k) {
    case ErrorKind::Config: return "config";
    case ErrorKind::Data: return "data";
    case ErrorKind::NoInput: return "no_input";
    case ErrorKind::IO: return "io";
    case ErrorKind::Usage: return "usage";
  }
  return "unknown";
}

}  // namespace
}  // namespace tumblegrasp::python

PYBIND11_MODULE(_core, m) {
  namespace tp = tumblegrasp::python;
  namespace py = pybind11;
  m.doc() = "tumblegrasp's C++ core: databases, entries, the Eq. 16 synthesis, planning and the closed loop.";
  // A Python class defined here so that it can carry `kind`; kept alive by the module.
  static py::handle error_type = PyErr_NewExceptionWithDoc(
      "tumblegrasp.Error",
      "An error of tumblegrasp's C++ code (bad input at load or configuration time). str() is the C++ message; "
      "`kind` is one of 'config', 'data', 'no_input', 'io', 'usage' (the CLI's exit codes 78, 65, 66, 74, 64).",
      PyExc_RuntimeError, nullptr);
  m.attr("Error") = error_type;
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const tumblegrasp::Error& e) {
      py::object exc = py::reinterpret_borrow<py::object>(error_type)(e.what());
      exc.attr("kind") = tp::kind_name(e.kind());
      PyErr_SetObject(error_type.ptr(), exc.ptr());
    }
  });
  m.attr("code_version") = tumblegrasp::database::code_version();
  tp::bind_scenario(m);
  tp::bind_database(m);
  tp::bind_entry(m);
  tp::bind_simulate(m);
}
