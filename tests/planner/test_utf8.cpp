// The scenario loader's UTF-8 check (planner/src/utf8.hpp): RFC 3629's well-formed sequences pass,
// and the offset of the first malformed one is reported.
#include <gtest/gtest.h>

#include <string>

#include "utf8.hpp"

namespace tumblegrasp::planner::detail {
namespace {

TEST(Utf8, WellFormedTextPasses) {
  EXPECT_FALSE(first_invalid_utf8(""));
  EXPECT_FALSE(first_invalid_utf8("name: plain ascii\n"));
  EXPECT_FALSE(first_invalid_utf8("\xC2\xB0 \xE2\x82\xAC \xF0\x9F\x9B\xB0"));      // U+00B0, U+20AC, U+1F6F0
  EXPECT_FALSE(first_invalid_utf8("\xED\x9F\xBF \xEE\x80\x80 \xF4\x8F\xBF\xBF"));  // U+D7FF, U+E000, U+10FFFF
}

TEST(Utf8, MalformedSequencesAreFoundAtTheirFirstByte) {
  EXPECT_EQ(first_invalid_utf8("ab\x80"), 2u);                // a lone continuation byte
  EXPECT_EQ(first_invalid_utf8("a\xC0\xAF"), 1u);             // an overlong '/'
  EXPECT_EQ(first_invalid_utf8("a\xC1\xBF"), 1u);             // an overlong two-byte form
  EXPECT_EQ(first_invalid_utf8("\xE0\x80\xAF"), 0u);          // an overlong three-byte form
  EXPECT_EQ(first_invalid_utf8("\xF0\x80\x80\xAF"), 0u);      // an overlong four-byte form
  EXPECT_EQ(first_invalid_utf8("x\xED\xA0\x80"), 1u);         // a surrogate (U+D800)
  EXPECT_EQ(first_invalid_utf8("\xF4\x90\x80\x80"), 0u);      // above U+10FFFF
  EXPECT_EQ(first_invalid_utf8("\xF8\x88\x80\x80\x80"), 0u);  // a five-byte form
  EXPECT_EQ(first_invalid_utf8("ok \xE2\x82"), 3u);           // truncated at the end
  EXPECT_EQ(first_invalid_utf8("\xE2\x82x"), 0u);             // truncated by an ASCII byte
  EXPECT_EQ(first_invalid_utf8(std::string("a\0\xFF", 3)), 2u);
}

}  // namespace
}  // namespace tumblegrasp::planner::detail
