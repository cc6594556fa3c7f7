#pragma once
/// \file
/// The project's one exception type, used at load and configuration time only. Hot paths return
/// status codes instead (see the synthesizer).

#include <stdexcept>
#include <string>

namespace tumblegrasp {

/// What kind of input was bad; the CLI maps it to a sysexits.h exit code.
enum class ErrorKind {
  Config,   ///< bad configuration or model file (EX_CONFIG, 78)
  Data,     ///< bad data, e.g. a corrupt database (EX_DATAERR, 65)
  NoInput,  ///< an input file does not exist or cannot be opened (EX_NOINPUT, 66)
  IO,       ///< a read or write failed (EX_IOERR, 74)
  Usage,    ///< bad arguments (EX_USAGE, 64)
};

/// Thrown for bad input at load/config time. The message names the file (or source), the field and
/// the expected versus actual value.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message, ErrorKind kind = ErrorKind::Config)
      : std::runtime_error(message), kind_(kind) {}
  ErrorKind kind() const noexcept { return kind_; }

 private:
  ErrorKind kind_;
};

/// sysexits.h exit code for an error kind.
inline int exit_code(ErrorKind kind) noexcept {
  switch (kind) {
    case ErrorKind::Config: return 78;
    case ErrorKind::Data: return 65;
    case ErrorKind::NoInput: return 66;
    case ErrorKind::IO: return 74;
    case ErrorKind::Usage: return 64;
  }
  return 70;
}

}  // namespace tumblegrasp
