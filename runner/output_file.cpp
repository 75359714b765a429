#include "runner/output_file.h"

#include <cstdio>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>

#include "runner/errors.h"

namespace cyclo {

void write_output(const std::string& path, std::string_view text) {
  if (path.empty() || path == "-") {
    std::fwrite(text.data(), 1, text.size(), stdout);
    std::fflush(stdout);
    return;
  }
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    if (!out) throw InputError(fmt::format("{}: cannot write the file", path));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw InputError(fmt::format("{}: cannot write the file: {}", path, ec.message()));
}

}  // namespace cyclo
