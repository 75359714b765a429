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


}  // namespace cyclo
