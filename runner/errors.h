// Bad input (a case or study file, a command-line value, a database that cannot be used):
// thrown where it is found, printed at the command's edge, exit code 2.
#pragma once

#include <stdexcept>
#include <string>

namespace cyclo {

struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Exit codes that mean something (as ninja's do).
enum ExitCode : int { kExitOk = 0, kExitDrift = 1, kExitBadInput = 2, kExitFailedJobs = 3,
                      kExitStorage = 4, kExitInterrupted = 130 };

}  // namespace cyclo
