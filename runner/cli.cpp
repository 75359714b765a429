#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <charconv>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fmt/format.h>
#include <iostream>
#include <sstream>
#include <system_error>
#include <vector>

#include "runner/build_info.h"
#include "runner/commands.h"
#include "runner/errors.h"
#include "runner/output_file.h"

namespace cyclo {

namespace {

struct Command {
  const char* name;
  const char* help;
  CommandSetup setup;
};

constexpr Command kCommands[] = {
    {"profile", "Build the discretized wheel profile of a case and write it as CSV",
     setup_profile},
    {"simulate", "Run one simulation of a case: time series CSV and metrics JSON",
     setup_simulate},
    {"run", "Run a parameter study (a YAML sweep) on threads into a SQLite database",
     setup_run},
    {"expand", "List the jobs a study expands to, without running anything", setup_expand},
    {"status", "Show how far the studies in a database have got", setup_status},
    {"repro", "Re-run stored jobs and report any metric that changed", setup_repro},
    {"merge", "Merge result databases (shards of a study, or several studies)", setup_merge},
    {"export", "Write a study's results (or a stored time series) as CSV or JSON",
     setup_export},
    {"compare", "Say which metric differences between design points are significant",
     setup_compare},
    {"slurm", "Write (and optionally submit) a Slurm job-array script for a study",
     setup_slurm},
    {"migrate", "Upgrade a results database written by an earlier cyclo", setup_migrate},
};

void setup_logging(const std::string& level_name) {
  auto logger = spdlog::stderr_color_mt("cyclo");
  logger->set_pattern("%^%l%$: %v");
  spdlog::set_default_logger(logger);
  std::string name = level_name;
  if (name.empty()) {
    const char* env = std::getenv("CYCLO_LOG");
    name = env ? env : "info";
  }
  auto level = spdlog::level::from_str(name);
  if (level == spdlog::level::off && name != "off")
    throw InputError("unknown log level '" + name +
                     "' (expected trace, debug, info, warn, error or off)");
  spdlog::set_level(level);
}

}  // namespace

CLI::Validator integer_in(long long lo, long long hi) {
  return CLI::Validator(
      [lo, hi](std::string& text) -> std::string {
        long long v = 0;
        const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
        if (ec == std::errc() && end == text.data() + text.size() && v >= lo && v <= hi) return "";
        return fmt::format("expected an integer from {} to {}, got '{}'", lo, hi, text);
      },
      fmt::format("INT in [{} - {}]", lo, hi));
}

CLI::Validator database_name() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        return text.empty() ? "expected the name of a database file, got an empty one" : "";
      },
      "FILE");
}

namespace {

// Standard output that cannot take what a command writes. A closed pipe (`cyclo expand
// STUDY | head`) ends the command quietly with exit 0: the reader has all it wanted. Any
// other error (a full disk) is exit 2.
int stdout_failed(int error) {
  if (error == EPIPE) return kExitOk;
  std::cerr << "cyclo: error: standard output: cannot write: " << std::strerror(error) << "\n";
  return kExitBadInput;
}

// CLI11's help or version text, written as every result is (a full disk is an error).
int exit_with_text(const CLI::App& app, const CLI::Error& e) {
  std::ostringstream out, err;
  const int code = app.exit(e, out, err);
  std::cerr << err.str();
  write_stdout(out.str());
  return code;
}

int run_cli_unguarded(int argc, char** argv) {
  // A closed pipe makes writes fail with EPIPE, seen where they fail, rather than kill the
  // process (exit 141); children get the default back (cmd_slurm's popen).
  std::signal(SIGPIPE, SIG_IGN);
  CLI::App app{
      "cyclo: dynamics of cycloidal gearboxes.\n"
      "Simulates the multibody model of a cycloidal gearbox (Hertz-type contact on a\n"
      "discretized wheel profile) and runs parameter studies of it into SQLite.\n"
      "Start with: cyclo run studies/demo.yaml",
      "cyclo"};
  app.require_subcommand(1);
  app.set_version_flag("--version", version_text(), "Print the version, commit, compiler and flags");
  std::string log_level;
  app.add_option("--log-level", log_level,
                 "Diagnostics on stderr: trace, debug, info, warn, error, off (env CYCLO_LOG)");
  app.footer("Run 'cyclo COMMAND --help' for the options of a command.");

  Action action;
  for (const auto& c : kCommands) {
    CLI::App* sub = app.add_subcommand(c.name, c.help);
    sub->fallthrough();  // --log-level may follow the command name
    c.setup(*sub, action);
  }

  // `cyclo help [COMMAND]` is `cyclo [COMMAND] --help`.
  std::vector<char*> help_args;
  static char help_flag[] = "--help";
  if (argc > 1 && std::string_view(argv[1]) == "help") {
    help_args.push_back(argv[0]);
    help_args.insert(help_args.end(), argv + 2, argv + argc);
    help_args.push_back(help_flag);
    argc = static_cast<int>(help_args.size());
    argv = help_args.data();
  }
  // A misspelt command would otherwise read as "A subcommand is required".
  if (argc > 1 && argv[1][0] != '-' &&
      std::none_of(std::begin(kCommands), std::end(kCommands),
                   [&](const Command& c) { return std::string_view(argv[1]) == c.name; })) {
    std::string names;
    for (const auto& c : kCommands) names += names.empty() ? c.name : fmt::format(", {}", c.name);
    std::cerr << fmt::format("cyclo: unknown command '{}' (commands: {}; cyclo --help)\n", argv[1], names);
    return kExitBadInput;
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return exit_with_text(app, e);
  } catch (const CLI::CallForAllHelp& e) {
    return exit_with_text(app, e);
  } catch (const CLI::CallForVersion& e) {
    return exit_with_text(app, e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "cyclo: " << e.what() << "\n\n";
    // The usage of the command that was being parsed, or of cyclo itself.
    const CLI::App* failing = &app;
    for (const auto* sub : app.get_subcommands()) failing = sub;
    std::cerr << failing->help("", CLI::AppFormatMode::Normal);
    return kExitBadInput;
  }

  setup_logging(log_level);
  const int code = action ? action() : kExitBadInput;
  // What fmt::print wrote (summaries, reports) must have reached its destination.
  if (std::fflush(stdout) != 0) return stdout_failed(errno);
  return code;
}

}  // namespace

// Nothing escapes as an abort: bad input and file system errors exit 2, anything else 1.
int run_cli(int argc, char** argv) {
  try {
    return run_cli_unguarded(argc, argv);
  } catch (const StdoutError& e) {
    return stdout_failed(e.error);
  } catch (const InputError& e) {
    std::cerr << "cyclo: error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::filesystem::filesystem_error& e) {
    std::cerr << "cyclo: error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    // fmt::print throws std::system_error when standard output fails.
    if (const auto* s = dynamic_cast<const std::system_error*>(&e); s && std::ferror(stdout))
      return stdout_failed(s->code().value());
    std::cerr << "cyclo: internal error: " << e.what() << " (please report)\n";
    return 1;
  }
}

}  // namespace cyclo
