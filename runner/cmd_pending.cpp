// Commands whose issues have not landed yet: they say so instead of pretending.
#include <CLI/CLI.hpp>

#include "runner/commands.h"
#include "runner/errors.h"

namespace cyclo {

void setup_pending(CLI::App& sub, Action& action) {
  sub.allow_extras();
  std::string name = sub.get_name();
  sub.callback([&action, name] {
    action = [name]() -> int {
      throw InputError("'cyclo " + name + "' is not available in this version yet");
    };
  });
}

void setup_repro(CLI::App& sub, Action& action) { setup_pending(sub, action); }
void setup_slurm(CLI::App& sub, Action& action) { setup_pending(sub, action); }

}  // namespace cyclo
