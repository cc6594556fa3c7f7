#pragma once
/// \file
/// The project's one exception type, used at load and configuration time only. Hot paths return
/// status codes instead (see the synthesizer).

#include <stdexcept>
#include <string>

namespace tumblegrasp {

/// Thrown for bad input at load/config time. The message names the file (or source), the field and
/// the expected versus actual value.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace tumblegrasp
