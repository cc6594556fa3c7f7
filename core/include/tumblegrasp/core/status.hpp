#pragma once
/// \file
/// The project's one status convention for the codes its real-time calls return
/// (synthesizer::Result, control::Result): 0 is success, positive values are warnings whose outputs
/// are valid, negative values are errors.

#include <type_traits>

namespace tumblegrasp {

/// A status enumeration: a scoped enum over int whose codes follow the convention above.
/// (Not formatted: clang-format 14 breaks a concept's conjunction apart.)
// clang-format off
template <class R>
concept StatusCode = std::is_enum_v<R> && std::is_same_v<std::underlying_type_t<R>, int>;
// clang-format on

/// True for success and the warnings (outputs valid), false for errors.
template <StatusCode R>
constexpr bool is_ok(R r) noexcept {
  return static_cast<int>(r) >= 0;
}

/// True for the errors: !is_ok(r).
template <StatusCode R>
constexpr bool is_error(R r) noexcept {
  return static_cast<int>(r) < 0;
}

}  // namespace tumblegrasp
