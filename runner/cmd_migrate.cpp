// cyclo migrate DB: upgrade a results database written by an earlier cyclo (schema 1) to
// this cyclo's schema, in place, after a copy of the old file beside it.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "db/results.h"
#include "db/sqlite.h"
#include "runner/commands.h"
#include "runner/errors.h"
#include "runner/job.h"

namespace cyclo {

namespace {

struct MigrateArgs {
  std::string db;
};

int run_migrate(const MigrateArgs& a) {
  const std::string backup = a.db + ".schema1.bak";
  try {
    if (!migrate_database(a.db, backup, engine_definitions())) {
      fmt::print("{}: schema version {} already, nothing to do\n", a.db, kSchemaVersion);
      return kExitOk;
    }
  } catch (const sql::Error& e) {
    throw InputError(e.what());
  }
  fmt::print("{}: migrated to schema version {} (the old file is kept as {})\n", a.db,
             kSchemaVersion, backup);
  return kExitOk;
}

}  // namespace

void setup_migrate(CLI::App& sub, Action& action) {
  auto a = std::make_shared<MigrateArgs>();
  sub.add_option("db", a->db, "The results database to upgrade")->required();
  sub.footer(
      "Copies the database to DB.schema1.bak, then rewrites it in the current schema in one\n"
      "transaction: every study, job, metric, series, view and provenance row is kept (the\n"
      "counts are checked), job ids stay. Reading an old database (status, export, repro,\n"
      "merge inputs) needs no migration; writing into one does.");
  sub.callback([&action, a] { action = [a] { return run_migrate(*a); }; });
}

}  // namespace cyclo
