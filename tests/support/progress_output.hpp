// What hipode-launch's progress redrawn in place (--progress tty, deploy/launcher/live_table.hpp)
// wrote, taken apart for checks: every clear ("\x1b[<n>F\x1b[J") with the n lines it went up
// over, and what was written after the last clear.
#pragma once

#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace hipode::testing {

struct InPlaceOutput {
  // Per clear, the last n lines written before it (fewer if fewer were written: a wrong count).
  std::vector<std::vector<std::string>> cleared;
  std::vector<size_t> counts;  // each clear's n
  std::string after_last_clear;
};

inline InPlaceOutput split_in_place(const std::string& text) {
  static const std::regex clear("\x1b\\[([0-9]+)F\x1b\\[J");
  InPlaceOutput out;
  size_t from = 0;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), clear); it != std::sregex_iterator(); ++it) {
    const size_t at = size_t(it->position()), n = std::stoul((*it)[1]);
    std::vector<std::string> lines;
    std::istringstream before(text.substr(from, at - from));
    for (std::string line; std::getline(before, line);) lines.push_back(line);
    out.cleared.emplace_back(lines.end() - std::min(n, lines.size()), lines.end());
    out.counts.push_back(n);
    from = at + size_t(it->length());
  }
  out.after_last_clear = text.substr(from);
  return out;
}

}  // namespace hipode::testing
