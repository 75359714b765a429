// Results go to a named file or to standard output (never mixed with diagnostics).
#pragma once

#include <string>
#include <string_view>

namespace cyclo {

// Writes `text` to `path` ("" or "-" = standard output), via a temporary file and a
// rename so that an interrupted write never leaves half a file; InputError on failure.
void write_output(const std::string& path, std::string_view text);

}  // namespace cyclo
