// Small text helpers for messages.
#pragma once

#include <string>

namespace cyclo {

// The lines that differ between two texts, as "    - old" / "    + new" lines (a minimal
// diff by longest common subsequence, enough for files of a few hundred lines).
std::string line_diff(const std::string& before, const std::string& after);

}  // namespace cyclo
