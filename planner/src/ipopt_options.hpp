// Ipopt options given by name in a scenario (planner.solver.ipopt_options), checked against
// Ipopt's registered options when the scenario loads and set with their registered type.
#pragma once

#include <IpOptionsList.hpp>

#include <string>

namespace tumblegrasp::planner::detail {

/// Empty if Ipopt has an option `name` that accepts `value` (as text); otherwise what was expected
/// (the option's type, range or valid settings).
std::string check_ipopt_option(const std::string& name, const std::string& value);

/// Sets an option that check_ipopt_option accepted, with its registered type; false if Ipopt refuses.
bool set_ipopt_option(Ipopt::OptionsList& options, const std::string& name, const std::string& value);

}  // namespace tumblegrasp::planner::detail
