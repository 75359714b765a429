// Running the cyclo command (or any shell command) from a test, as a user would.
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

namespace cyclo::test {

struct Output {
  int code;         // exit code (-1 when killed by a signal)
  std::string out;  // stdout, with stderr unless it was captured apart
  std::string err;  // stderr, when captured apart
};

// A string as one single-quoted shell word.
inline std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

inline std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// What cyclo reads from its environment, unset for every command a test runs, so that the
// caller's environment never changes an outcome (CYCLO_LOG=warn hid the summaries tests
// read): the log level, and the OpenMP variables that would cap -j. ctest runs test_cli
// under such an environment (cli_hostile_environment). tests/test_plot.py does the same.
inline constexpr const char* kUnsetCycloEnvironment =
    "unset CYCLO_LOG OMP_NUM_THREADS OMP_THREAD_LIMIT OMP_DYNAMIC OMP_MAX_ACTIVE_LEVELS; ";

// Runs a shell command line; stderr joins stdout, or is captured apart through `err_file`.
inline Output run_shell(const std::string& command, const std::string& err_file = "") {
  const std::string redirect = err_file.empty() ? " 2>&1" : " 2>" + shell_quote(err_file);
  FILE* p = popen((kUnsetCycloEnvironment + command + redirect).c_str(), "r");
  std::string out;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out,
          err_file.empty() ? "" : read_text(err_file)};
}

// `cyclo ARGS` with the build's own binary.
inline Output run_cyclo(const std::string& args) {
  return run_shell(std::string(CYCLO_EXE) + " " + args);
}

}  // namespace cyclo::test
