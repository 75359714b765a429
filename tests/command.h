// Running the cyclo command (or any shell command) from a test, as a user would.
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace cyclo::test {

struct Output {
  int code;         // exit code
  std::string out;  // stdout and stderr together
};

inline Output run_shell(const std::string& command) {
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  std::string out;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  const int status = pclose(p);
  return {WEXITSTATUS(status), out};
}

// `cyclo ARGS` with the build's own binary.
inline Output run_cyclo(const std::string& args) {
  return run_shell(std::string(CYCLO_EXE) + " " + args);
}

}  // namespace cyclo::test
