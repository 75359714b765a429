// cyclo merge OUT.db IN.db... [--prefer existing|incoming]: shards of a study run on several
// machines, or different studies, into one database.
#include <fmt/format.h>

#include <CLI/CLI.hpp>

#include "db/merge.h"
#include "db/sqlite.h"
#include "runner/commands.h"
#include "runner/errors.h"
#include "runner/job.h"

namespace cyclo {

namespace {

struct MergeArgs {
  std::string out;
  std::vector<std::string> inputs;
  std::string prefer;
};

std::string refusal_text(const std::string& out, const std::vector<std::string>& refusals) {
  constexpr size_t kShown = 10;
  std::string text = fmt::format("merge refused, nothing written to {}:", out);
  for (size_t i = 0; i < std::min(refusals.size(), kShown); ++i) text += "\n  " + refusals[i];
  if (refusals.size() > kShown)
    text += fmt::format("\n  ... and {} more", refusals.size() - kShown);
  return text;
}

int run_merge(const MergeArgs& a) {
  const Prefer prefer = a.prefer == "existing"   ? Prefer::existing
                        : a.prefer == "incoming" ? Prefer::incoming
                                                 : Prefer::none;
  MergeSummary s;
  try {
    s = merge_databases(a.out, a.inputs, prefer, engine_definitions());
  } catch (const sql::Error& e) {
    throw InputError(e.what());
  }
  if (!s.refusals.empty()) throw InputError(refusal_text(a.out, s.refusals));
  fmt::print(
      "merged {} database{} into {}: {} studies added; jobs {} added, {} replaced, {} kept\n",
      a.inputs.size(), a.inputs.size() == 1 ? "" : "s", a.out, s.studies_added, s.jobs_added,
      s.jobs_replaced, s.jobs_kept);
  return kExitOk;
}

}  // namespace

void setup_merge(CLI::App& sub, Action& action) {
  auto a = std::make_shared<MergeArgs>();
  sub.add_option("out", a->out, "The database to merge into (created when missing)")
      ->required()
      ->check(database_name());
  sub.add_option("inputs", a->inputs, "Databases to merge from, in order")
      ->required()
      ->check(database_name());
  sub.add_option("--prefer", a->prefer,
                 "When one job id has two different results: keep the existing or the "
                 "incoming one (default: refuse)")
      ->check(CLI::IsMember({"existing", "incoming"}));
  sub.footer(
      "Jobs merge by id (the hash of their case): merging the same database twice changes\n"
      "nothing. A result (done, diverged) beats a failure, which beats pending; study links\n"
      "are the union of the inputs'. Refused, with nothing written (exit 2): a study defined\n"
      "differently in two databases, a study index linked to two jobs, and two different\n"
      "results for one job id unless --prefer says which to keep.");
  sub.callback([&action, a] { action = [a] { return run_merge(*a); }; });
}

}  // namespace cyclo
