#pragma once
// splitmix64 (Steele, Lea and Flood 2014): the planner's one pseudo-random stream, the same
// sequence on every platform. Used for the IK restarts, the global search's perturbations and the
// node seeds.
#include <cstdint>

namespace tumblegrasp::planner::detail {

inline constexpr std::uint64_t kGolden = 0x9E3779B97F4A7C15ULL;

/// The splitmix64 output mix of z.
constexpr std::uint64_t splitmix_mix(std::uint64_t z) noexcept {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

/// Advances `state` by one golden-ratio step and returns a uniform value in [0, 1).
inline double splitmix_uniform(std::uint64_t& state) noexcept {
  return static_cast<double>(splitmix_mix(state += kGolden) >> 11) * 0x1.0p-53;
}

}  // namespace tumblegrasp::planner::detail
