#include "runner/build_info.h"

#include <Eigen/Core>
#include <fmt/format.h>
#include <spdlog/version.h>
#include <sqlite3.h>

#include "build_info_git.h"
#include "build_info_static.h"

namespace cyclo {

const BuildInfo& build_info() {
  static const BuildInfo info{
      CYCLO_VERSION,
      std::string(CYCLO_GIT_COMMIT) + (CYCLO_GIT_DIRTY ? "-dirty" : ""),
      CYCLO_COMPILER,
      CYCLO_CXX_FLAGS,
      CYCLO_BUILD_TYPE,
      fmt::format("{}.{}.{}", EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION),
      sqlite3_libversion(),
      CYCLO_YAML_CPP_VERSION,
      fmt::format("{}.{}.{}", SPDLOG_VER_MAJOR, SPDLOG_VER_MINOR, SPDLOG_VER_PATCH)};
  return info;
}

std::string version_text() {
  const BuildInfo& b = build_info();
  return fmt::format(
      "cyclo {} (commit {})\ncompiler: {}\nflags: {}\nbuild type: {}\n"
      "libraries: Eigen {}, SQLite {}, yaml-cpp {}, spdlog {}\n",
      b.version, b.commit, b.compiler, b.flags, b.build_type, b.eigen, b.sqlite, b.yaml_cpp,
      b.spdlog);
}

}  // namespace cyclo
