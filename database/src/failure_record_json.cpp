// The failure_record column: one flat JSON object (schemas/database.sql), written and read with
// nlohmann-json. A thin layer of its own stays where nlohmann cannot reproduce the stored bytes:
//  - numbers: the column holds "%.17g" text, "-0" for negative zero, "1e999" / "-1e999" for the
//    infinities and null for NaN. nlohmann writes the shortest round-trip form ("0.1" instead of
//    "0.10000000000000001", "-0.0") and null for an infinity; its reader takes "-0" for the integer
//    0 and refuses an overflowing number. So numbers are written here, and read from the text's
//    own tokens (number_tokens below); nlohmann checks the grammar around them.
//  - strings: nlohmann writes \b \f \n \r \t in their short form; the column has \u0008 ... \u000d
//    as every other control character (expand_short_escapes below).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iterator>
#include <limits>
#include <nlohmann/json.hpp>

#include "codec.hpp"

namespace tumblegrasp::database::detail {

namespace sy = synthesizer;

namespace {

constexpr const char* kFields[] = {"phase", "kind", "index", "t", "value", "bound", "solver_status", "constraint"};
constexpr int kNumFields = 8;
constexpr const char* kPositiveInfinity = "1e999";  // JSON has no infinity; strtod reads these back
constexpr const char* kNegativeInfinity = "-1e999";

// nlohmann's escaped form of a JSON string (quotes included) with \b \f \n \r \t rewritten as
// \u0008, \u000c, \u000a, \u000d and \u0009, the form the column has always held.
std::string expand_short_escapes(const std::string& dumped) {
  std::string out;
  out.reserve(dumped.size());
  const char* const shorts = "bfnrt";
  const char* const codes[] = {"\\u0008", "\\u000c", "\\u000a", "\\u000d", "\\u0009"};
  for (std::size_t i = 0; i < dumped.size(); ++i) {
    out += dumped[i];  // UTF-8 passes through
    if (dumped[i] != '\\' || i + 1 == dumped.size()) continue;
    const char e = dumped[++i];  // an escape: \" \\ \uXXXX are kept as nlohmann wrote them
    const char* s = e != '\0' ? std::strchr(shorts, e) : nullptr;
    if (s != nullptr)
      out.replace(out.size() - 1, 1, codes[s - shorts]);
    else
      out += e;
  }
  return out;
}

// `v` as a JSON string. Bytes that are not UTF-8 become U+FFFD: JSON text is UTF-8, and a reader
// (nlohmann's too) refuses a record that is not.
void put_json_string(std::string& out, const std::string& v) {
  out += expand_short_escapes(nlohmann::json(v).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

void put_json_number(std::string& out, double v) {
  if (std::isnan(v))
    out += "null";
  else if (std::isinf(v))
    out += v > 0 ? kPositiveInfinity : kNegativeInfinity;
  else
    out += num(v);
}

// The values of the number tokens of `text` (outside strings, in text order), read with strtod as
// they were written (so "-0" stays negative zero); the infinities' tokens are overwritten in `text`
// by a zero of the same length, so that nlohmann reads a number there and every offset stays.
// For a text that is valid JSON the k-th value belongs to the parser's k-th number.
std::vector<double> number_tokens(std::string& text) {
  std::vector<double> values;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '"') {
      for (++i; i < text.size() && text[i] != '"'; ++i)
        if (text[i] == '\\') ++i;
      continue;
    }
    if (text[i] != '-' && !(text[i] >= '0' && text[i] <= '9')) continue;
    const std::size_t b = i;
    while (i < text.size() && text[i] != '\0' && std::strchr("+-0123456789.eE", text[i]) != nullptr) ++i;
    const std::string token = text.substr(b, i - b);
    values.push_back(std::strtod(token.c_str(), nullptr));
    if (token == kPositiveInfinity || token == kNegativeInfinity) {
      text[b] = '0';
      text.replace(b + 1, token.size() - 1, token.size() - 1, ' ');
    }
    --i;
  }
  return values;
}

// An input iterator over the text that records how far nlohmann's parser has read, for the offset
// in a message (the parser reads one character past a number or a literal).
class CountingIterator {
 public:
  using iterator_category = std::input_iterator_tag;
  using value_type = char;
  using difference_type = std::ptrdiff_t;
  using pointer = const char*;
  using reference = const char&;

  CountingIterator(const char* p, const char** read) : p_(p), read_(read) {}
  reference operator*() const { return *p_; }
  CountingIterator& operator++() {
    *read_ = ++p_;
    return *this;
  }
  CountingIterator operator++(int) {
    CountingIterator before = *this;
    ++*this;
    return before;
  }
  bool operator==(const CountingIterator& o) const { return p_ == o.p_; }
  bool operator!=(const CountingIterator& o) const { return p_ != o.p_; }

 private:
  const char* p_;
  const char** read_;
};

// nlohmann SAX handler for exactly the object encode_failure_record writes (keys in any order):
// fills the record field by field and stops at the first problem, kept in error().
class RecordReader {
 public:
  using json = nlohmann::json;

  RecordReader(const char* begin, const char* const* read, std::vector<double> numbers, sy::FailureRecord& r)
      : begin_(begin), read_(read), numbers_(std::move(numbers)), r_(r) {}

  const std::string& error() const { return error_; }

  // After a parse that succeeded: every field given.
  bool complete() {
    for (int k = 0; k < kNumFields; ++k)
      if (!seen_[k]) return fail(std::string("field \"") + kFields[k] + "\" is missing");
    return true;
  }

  bool null() { return number(std::numeric_limits<double>::quiet_NaN()); }
  bool boolean(bool) { return wrong_value(); }
  bool number_integer(json::number_integer_t v) { return number(next_number(static_cast<double>(v))); }
  bool number_unsigned(json::number_unsigned_t v) { return number(next_number(static_cast<double>(v))); }
  bool number_float(json::number_float_t v, const std::string&) { return number(next_number(v)); }
  bool string(std::string& v);
  bool binary(json::binary_t&) { return wrong_value(); }  // never from JSON text
  bool start_object(std::size_t) {
    if (depth_ != 0) return wrong_value();
    depth_ = 1;
    return true;
  }
  bool key(std::string& k);
  bool end_object();
  bool start_array(std::size_t) { return wrong_value(); }
  bool end_array() { return wrong_value(); }
  bool parse_error(std::size_t position, const std::string&, const nlohmann::detail::exception& ex);

 private:
  bool fail(const std::string& what, std::size_t offset) {
    error_ = "not a valid record at offset " + std::to_string(offset) + ": " + what;
    return false;
  }
  bool fail(const std::string& what) { return fail(what, static_cast<std::size_t>(*read_ - begin_)); }
  double next_number(double parsed) { return next_ < numbers_.size() ? numbers_[next_++] : parsed; }
  bool is_string_field() const { return field_ == 0 || field_ == 1 || field_ >= 6; }
  bool wrong_value() {
    if (depth_ == 0) return fail("expected '{'");
    return fail("field \"" + std::string(kFields[field_]) +
                "\": " + (is_string_field() ? "expected a string" : "expected a number or null"));
  }
  bool number(double v);

  const char* begin_;
  const char* const* read_;
  std::vector<double> numbers_;
  std::size_t next_ = 0;
  sy::FailureRecord& r_;
  int depth_ = 0;   // 0 before the object, 1 in it, 2 after it
  int field_ = -1;  // the field whose value comes next
  bool seen_[kNumFields] = {};
  std::string error_;
};

bool RecordReader::key(std::string& k) {
  field_ = -1;
  for (int f = 0; f < kNumFields; ++f)
    if (k == kFields[f]) field_ = f;
  if (field_ < 0) return fail("unknown field \"" + k + "\"");
  if (seen_[field_]) return fail("field \"" + k + "\" given twice");
  seen_[field_] = true;
  return true;
}

bool RecordReader::string(std::string& v) {
  if (depth_ != 1 || !is_string_field()) return wrong_value();
  if (field_ == 0 && !sy::from_string(v, r_.phase)) return fail("field \"phase\": '" + v + "' is not a failure phase");
  if (field_ == 1 && !sy::from_string(v, r_.kind)) return fail("field \"kind\": '" + v + "' is not a failure kind");
  if (field_ == 6) r_.solver_status = v;
  if (field_ == 7) r_.constraint = v;
  return true;
}

bool RecordReader::number(double v) {
  if (depth_ != 1 || is_string_field()) return wrong_value();
  if (field_ == 2) {
    if (!(v == std::floor(v) && v >= std::numeric_limits<std::int32_t>::min() &&
          v <= std::numeric_limits<std::int32_t>::max()))
      return fail("field \"index\": " + num(v) + " is not a 32-bit integer");
    r_.index = static_cast<std::int32_t>(v);
  } else {
    (field_ == 3 ? r_.t : field_ == 4 ? r_.value : r_.bound) = v;
  }
  return true;
}

bool RecordReader::end_object() {
  ++depth_;
  for (const bool s : seen_)
    if (s) return true;
  return fail("empty object, expected the fields phase, kind, index, t, value, bound, solver_status, constraint");
}

// nlohmann's message without its "[json.exception.parse_error.101] parse error at line 1, column
// N: " head; `position` counts the characters read, the offending one included.
bool RecordReader::parse_error(std::size_t position, const std::string&, const nlohmann::detail::exception& ex) {
  const std::string what = ex.what();
  const auto colon = what.find(": ");
  return fail(colon == std::string::npos ? what : what.substr(colon + 2), position > 0 ? position - 1 : 0);
}

}  // namespace

std::string encode_failure_record(const sy::FailureRecord& r) {
  if (r == sy::FailureRecord{}) return "";
  std::string out = "{\"phase\":";
  put_json_string(out, sy::to_string(r.phase));
  out += ",\"kind\":";
  put_json_string(out, sy::to_string(r.kind));
  out += ",\"index\":" + std::to_string(r.index) + ",\"t\":";
  put_json_number(out, r.t);
  out += ",\"value\":";
  put_json_number(out, r.value);
  out += ",\"bound\":";
  put_json_number(out, r.bound);
  out += ",\"solver_status\":";
  put_json_string(out, r.solver_status);
  out += ",\"constraint\":";
  put_json_string(out, r.constraint);
  return out + "}";
}

sy::FailureRecord parse_failure_record(const std::string& text, std::vector<std::string>& problems) {
  sy::FailureRecord r;
  if (text.empty()) return r;
  std::string readable = text;
  std::vector<double> numbers = number_tokens(readable);
  const char* const begin = readable.data();
  const char* read = begin;
  RecordReader reader(begin, &read, std::move(numbers), r);
  const bool parsed = nlohmann::json::sax_parse(CountingIterator(begin, &read),
                                                CountingIterator(begin + readable.size(), &read), &reader);
  if (!parsed || !reader.complete()) {
    const std::string shown = text.size() > 80 ? text.substr(0, 77) + "..." : text;
    problems.push_back("failure_record: " + reader.error() + " (text '" + shown + "')");
    return {};
  }
  return r;
}

}  // namespace tumblegrasp::database::detail
