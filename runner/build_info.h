// What built this cyclo: shown by `cyclo --version` and stored with every job.
#pragma once

#include <string>

namespace cyclo {

struct BuildInfo {
  std::string version;
  std::string commit;  // short hash, "-dirty" appended when the work tree had changes
  std::string compiler;
  std::string flags;
  std::string build_type;
  std::string eigen, sqlite, yaml_cpp, spdlog;
};
const BuildInfo& build_info();
std::string version_text();

}  // namespace cyclo
