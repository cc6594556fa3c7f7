// Ipopt options by name (ipopt_options.hpp): checked against Ipopt's registered options and set
// with their registered type.

#include "ipopt_options.hpp"

#include <IpIpoptApplication.hpp>
#include <IpRegOptions.hpp>

#include <sstream>
#include <string>

namespace tumblegrasp::planner {

namespace detail {

namespace {

// Ipopt's registered options (the same for every application; built once).
Ipopt::RegisteredOptions& registered_options() {
  static const Ipopt::SmartPtr<Ipopt::IpoptApplication> app = [] {
    Ipopt::SmartPtr<Ipopt::IpoptApplication> a = new Ipopt::IpoptApplication(false, false);
    return a;
  }();
  return *app->RegOptions();
}

bool parse_number(const std::string& text, double& out) {
  std::istringstream in(text);
  in >> out;
  return in && (in >> std::ws).eof();
}

bool parse_integer(const std::string& text, Ipopt::Index& out) {
  std::istringstream in(text);
  long long v = 0;
  in >> v;
  if (!in || !(in >> std::ws).eof()) return false;
  out = static_cast<Ipopt::Index>(v);
  return static_cast<long long>(out) == v;
}

}  // namespace

std::string check_ipopt_option(const std::string& name, const std::string& value) {
  const Ipopt::SmartPtr<const Ipopt::RegisteredOption> opt = registered_options().GetOption(name);
  if (!Ipopt::IsValid(opt)) return "the name of an Ipopt option (Ipopt has no option '" + name + "')";
  switch (opt->Type()) {
    case Ipopt::OT_Number: {
      double v = 0.0;
      if (!parse_number(value, v)) return "a number for Ipopt's option '" + name + "', got '" + value + "'";
      if (!opt->IsValidNumberSetting(v))
        return "a value in the range of Ipopt's option '" + name + "', got '" + value + "'";
      return {};
    }
    case Ipopt::OT_Integer: {
      Ipopt::Index v = 0;
      if (!parse_integer(value, v)) return "an integer for Ipopt's option '" + name + "', got '" + value + "'";
      if (!opt->IsValidIntegerSetting(v))
        return "a value in the range of Ipopt's option '" + name + "', got '" + value + "'";
      return {};
    }
    case Ipopt::OT_String: {
      if (opt->IsValidStringSetting(value)) return {};
      std::string valid;
      for (const auto& e : opt->GetValidStrings()) valid += (valid.empty() ? "" : ", ") + e.value_;
      return "one of {" + valid + "} for Ipopt's option '" + name + "', got '" + value + "'";
    }
    default: return "an Ipopt option of a known type ('" + name + "' has none)";
  }
}

bool set_ipopt_option(Ipopt::OptionsList& options, const std::string& name, const std::string& value) {
  if (!check_ipopt_option(name, value).empty()) return false;
  const Ipopt::SmartPtr<const Ipopt::RegisteredOption> opt = registered_options().GetOption(name);
  switch (opt->Type()) {
    case Ipopt::OT_Number: {
      double v = 0.0;
      parse_number(value, v);
      return options.SetNumericValue(name, v);
    }
    case Ipopt::OT_Integer: {
      Ipopt::Index v = 0;
      parse_integer(value, v);
      return options.SetIntegerValue(name, v);
    }
    default: return options.SetStringValue(name, value);
  }
}

}  // namespace detail

}  // namespace tumblegrasp::planner
