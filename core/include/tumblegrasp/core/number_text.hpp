#pragma once
/// \file
/// The project's one formatter of numbers as text: messages, CLI output, records and the text
/// fields a database stores all write doubles through `number_text`.

#include <cmath>
#include <cstdio>
#include <string>

namespace tumblegrasp {

/// Significant digits of the three forms the project writes.
inline constexpr int kDigitsShort = 6;   ///< for people: CLI tables, summaries, keys in messages
inline constexpr int kDigitsRecord = 9;  ///< closed-loop records, events and failure details
inline constexpr int kDigitsExact = 17;  ///< reads back to the same double: stored text, error messages

/// `v` in printf's "%.<digits>g" form, `digits` clamped to [1, 17]. Every NaN is written "nan"
/// (never "-nan"), the infinities "inf" and "-inf". With kDigitsExact the text reads back (strtod)
/// to the same double, the sign of zero included.
inline std::string number_text(double v, int digits = kDigitsExact) {
  if (std::isnan(v)) return "nan";
  if (digits < 1) digits = 1;
  if (digits > 17) digits = 17;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

}  // namespace tumblegrasp
