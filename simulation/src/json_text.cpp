#include "json_text.hpp"

#include <cmath>

#include "run_log.hpp"

namespace tumblegrasp::simulation::detail {

namespace {

std::string scalar_text(const Json& j) {
  if (j.is_number_float()) {
    const double v = j.get<double>();
    return std::isfinite(v) ? fmt(v) : "null";
  }
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

bool is_list_of_objects(const Json& j) {
  if (!j.is_array() || j.empty()) return false;
  for (const Json& e : j)
    if (!e.is_object()) return false;
  return true;
}

}  // namespace

std::string inline_text(const Json& j) {
  if (!j.is_object() && !j.is_array()) return scalar_text(j);
  std::string s = j.is_object() ? "{" : "[";
  bool first = true;
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!first) s += ", ";
    first = false;
    if (j.is_object()) s += scalar_text(Json(it.key())) + ": ";
    s += inline_text(it.value());
  }
  return s + (j.is_object() ? "}" : "]");
}

void write_document(std::ostream& out, const Json& doc) {
  out << "{\n";
  bool first = true;
  for (auto it = doc.begin(); it != doc.end(); ++it) {
    out << (first ? "" : ",\n") << "  " << scalar_text(Json(it.key())) << ": ";
    first = false;
    if (!is_list_of_objects(it.value())) {
      out << inline_text(it.value());
      continue;
    }
    out << "[\n";
    for (std::size_t k = 0; k < it.value().size(); ++k)
      out << "    " << inline_text(it.value()[k]) << (k + 1 < it.value().size() ? "," : "") << "\n";
    out << "  ]";
  }
  out << "\n}\n";
}

}  // namespace tumblegrasp::simulation::detail
