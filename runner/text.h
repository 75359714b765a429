// Small text helpers for messages.
#pragma once

#include <string>
#include <string_view>

namespace cyclo {

// The lines that differ between two texts, as "    - old" / "    + new" lines (a minimal
// diff by longest common subsequence, enough for files of a few hundred lines).
std::string line_diff(const std::string& before, const std::string& after);

// True when `s` is not empty and has only ASCII letters, digits and characters of `extra`.
bool is_word(std::string_view s, std::string_view extra);

}  // namespace cyclo
