// README.md's C++ example is a part of examples/01_lookup.cpp, which the examples tests build and
// run: the README's ```cpp block, cut at its elision lines ("// ..."), must appear piece by piece,
// in order and each piece as consecutive lines, in the example. A change to either file that breaks
// this fails here, naming the first README line that does not follow in the example.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

std::vector<std::string> read_lines(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << "cannot read " << path;
  std::vector<std::string> out;
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

bool is_elision(const std::string& line) {
  const auto first = line.find_first_not_of(' ');
  return first != std::string::npos && line.compare(first, 6, "// ...") == 0;
}

TEST(ReadmeExample, TheCppBlockIsPartOfExample01Lookup) {
  const std::string root = TUMBLEGRASP_SOURCE_DIR;
  const std::vector<std::string> readme = read_lines(root + "/README.md");
  const std::vector<std::string> example = read_lines(root + "/examples/01_lookup.cpp");
  // The README's one ```cpp block, split into pieces at elision lines.
  std::vector<std::vector<std::string>> pieces(1);
  int blocks = 0;
  bool inside = false;
  for (const std::string& l : readme) {
    if (!inside && l == "```cpp") {
      inside = true;
      ++blocks;
    } else if (inside && l == "```") {
      inside = false;
    } else if (inside && is_elision(l)) {
      pieces.emplace_back();
    } else if (inside) {
      pieces.back().push_back(l);
    }
  }
  ASSERT_EQ(blocks, 1) << "README.md should hold exactly one ```cpp block";
  ASSERT_FALSE(inside) << "README.md's ```cpp block is not closed";
  size_t at = 0, total = 0;
  for (const auto& piece : pieces) {
    if (piece.empty()) continue;
    total += piece.size();
    size_t found = example.size(),
           longest = 0;  // the longest run of the piece's lines that matches
    for (size_t i = at; i < example.size() && found == example.size(); ++i) {
      size_t n = 0;
      while (n < piece.size() && i + n < example.size() && example[i + n] == piece[n]) ++n;
      if (n == piece.size()) found = i;
      longest = std::max(longest, n);
    }
    ASSERT_LT(found, example.size()) << "README.md line not in examples/01_lookup.cpp where the lines "
                                        "before it are (in order): \""
                                     << piece[longest] << "\"";
    at = found + piece.size();
  }
  EXPECT_GE(total, 10u) << "the README's example should show the lookup and Eq. 16";
}

}  // namespace
