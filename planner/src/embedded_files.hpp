#pragma once
// Files compiled into the library (the default models and scenario, the JSON schemas), so the
// bundled default works from any working directory and from the install tree.
#include <string_view>

namespace tumblegrasp::embedded {
struct File {
  std::string_view name;
  std::string_view text;
};
extern const File files[];
extern const int n_files;

/// Text of the embedded file `name`, or an empty view with `found` false.
inline std::string_view find(std::string_view name, bool& found) {
  for (int i = 0; i < n_files; ++i)
    if (files[i].name == name) {
      found = true;
      return files[i].text;
    }
  found = false;
  return {};
}
}  // namespace tumblegrasp::embedded
