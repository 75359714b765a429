// cyclo merge: being written (results database issue).
#include "runner/commands.h"

namespace cyclo {

void setup_merge(CLI::App& sub, Action& action) { setup_pending(sub, action); }

}  // namespace cyclo
