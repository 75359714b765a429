// The subcommands of `cyclo`, one small function each (as ninja's table of tools).
#pragma once

#include <functional>

namespace CLI {
class App;
class Validator;
}

namespace cyclo {

// A command registers its options on `sub` and sets `action`, which runs after parsing
// and returns the exit code.
using Action = std::function<int()>;
using CommandSetup = void (*)(CLI::App& sub, Action& action);

void setup_profile(CLI::App& sub, Action& action);
void setup_simulate(CLI::App& sub, Action& action);
void setup_run(CLI::App& sub, Action& action);
void setup_expand(CLI::App& sub, Action& action);
void setup_status(CLI::App& sub, Action& action);
void setup_repro(CLI::App& sub, Action& action);
void setup_merge(CLI::App& sub, Action& action);
void setup_export(CLI::App& sub, Action& action);
void setup_compare(CLI::App& sub, Action& action);
void setup_slurm(CLI::App& sub, Action& action);
void setup_migrate(CLI::App& sub, Action& action);

// An option check: an integer from lo to hi, said in plain words when it is not.
CLI::Validator integer_in(long long lo, long long hi);
// An option check of a database argument: a file name, so not empty (which once meant the
// default database; sql::Connection refuses what else is no file name).
CLI::Validator database_name();

int run_cli(int argc, char** argv);

}  // namespace cyclo
