#include "tumblegrasp/generator/sweep_state.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <sstream>

#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/core/number_text.hpp"
#include "tumblegrasp/generator/generate.hpp"

namespace tumblegrasp::generator {

namespace {

std::string join(const std::set<std::int64_t>& s) {
  std::string out;
  for (std::int64_t i : s) {
    if (!out.empty()) out += ',';
    out += std::to_string(i);
  }
  return out;
}

[[noreturn]] void malformed(const std::string& field, const std::string& value, const std::string& expected) {
  throw Error("run_state '" + std::string(kSweepStateKey) + "': field '" + field + "' is '" + value + "', expected " +
                  expected + " (delete the row to sweep from sweep 1)",
              ErrorKind::Data);
}

std::set<std::int64_t> split(const std::string& field, const std::string& text) {
  std::set<std::int64_t> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const long long v = std::strtoll(item.c_str(), &end, 10);
    if (item.empty() || *end != '\0' || v < 0) malformed(field, text, "grid indices >= 0 separated by commas");
    out.insert(v);
  }
  return out;
}

}  // namespace

std::string encode_sweep_state(const SweepState& s) {
  return "sweep=" + std::to_string(s.sweep) + ";snapshot=" + s.snapshot_fingerprint +
         ";worst=" + number_text(s.worst_gain, kDigitsExact) + ";frontier=" + join(s.frontier) +
         ";done=" + join(s.done) + ";moved=" + join(s.moved);
}

std::optional<SweepState> decode_sweep_state(const std::string& text) {
  if (text.empty()) return std::nullopt;
  std::map<std::string, std::string> kv;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ';')) {
    const auto eq = item.find('=');
    if (eq == std::string::npos) malformed("(text)", text, "key=value fields separated by ';'");
    kv[item.substr(0, eq)] = item.substr(eq + 1);
  }
  for (const char* k : {"sweep", "snapshot", "worst", "frontier", "done", "moved"})
    if (!kv.count(k)) malformed(k, "(missing)", "sweep, snapshot, worst, frontier, done and moved");
  SweepState s;
  char* end = nullptr;
  const long k = std::strtol(kv["sweep"].c_str(), &end, 10);
  if (kv["sweep"].empty() || *end != '\0' || k < 1 || k > 1000000) malformed("sweep", kv["sweep"], "an integer >= 1");
  s.sweep = static_cast<int>(k);
  s.snapshot_fingerprint = kv["snapshot"];
  s.worst_gain = std::strtod(kv["worst"].c_str(), &end);
  if (kv["worst"].empty() || *end != '\0' || std::isnan(s.worst_gain)) malformed("worst", kv["worst"], "a number");
  s.frontier = split("frontier", kv["frontier"]);
  s.done = split("done", kv["done"]);
  s.moved = split("moved", kv["moved"]);
  return s;
}

bool moves_frontier(double gain, double tolerance) noexcept {
  return gain > tolerance;
}

void count_sweep_node(RunStatus& st, synthesizer::EntryStatus kept_or_new, bool improved, bool worker_failed) {
  ++st.finished;
  if (worker_failed) {
    ++st.failed;
    return;
  }
  if (synthesizer::is_usable(kept_or_new)) ++st.usable;
  if (improved) ++st.improved;
}

}  // namespace tumblegrasp::generator
