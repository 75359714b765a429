// The schema of the results database (version 2) and what a connection knows of it: the
// metric definitions and their columns, the metric set and series fingerprint of this
// writer, the per-study views, and the migration from schema 1. Used by db/results.cpp
// and db/merge.cpp only.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "db/results.h"

namespace cyclo {

namespace sql {
class Connection;
}

enum class FileKind { empty, schema1, current };

// The swept values of a study's job are columns p0.. of its link (study_jobs): as many as
// the study of the most swept keys needs (made when a study needs more).

// What the file is, reading only; throws sql::Error (leaving it unchanged) for another
// program's database, a newer schema, or a damaged file.
FileKind inspect_file(sql::Connection& db);
// PRAGMA quick_check; throws sql::Error naming the damage.
void check_integrity(sql::Connection& db);
void enable_wal(sql::Connection& db);
// A consistent copy of `from` into `to` (SQLite's online backup).
void copy_database(sql::Connection& from, sql::Connection& to);
std::string host_of_this_process();
// The CREATE statement of a table or view, "" when there is none.
std::string stored_sql(sql::Connection& db, const std::string& name);

class Schema {
 public:
  explicit Schema(sql::Connection& db) : db_(db) {}

  struct Definition {
    long long id;
    std::string name;
    int version;
    std::string column;  // of the metrics table
  };

  void create();  // the tables of an empty database
  // Registers the writer's metric definitions (adding their columns), its metric set and
  // fingerprint method; refreshes every view when its set is new to the database.
  void register_writer(const WriterDefinitions& writer);
  // The same lookups for a reader, writing nothing (a definition the file lacks leaves
  // metric_set() at -1: every stored result then counts as of other definitions).
  void load(const WriterDefinitions& writer);
  // Schema 1 -> 2 in place, in one transaction; then registers the writer.
  void migrate_from_1(const WriterDefinitions& writer);

  long long metric_set() const { return set_; }
  long long fingerprint_id() const { return fingerprint_; }
  // The id of the metric set of these values' definitions (registered when new).
  long long metric_set_of(const std::vector<MetricValue>& metrics);
  std::vector<const Definition*> metric_set_definitions(long long set);
  const Definition* definition(const std::string& name, int version);

  // A job's metric row and series (a series over SQLite's length limit is refused and the
  // reason recorded in jobs.series_refused). With `only_if_serving`, a stored series is
  // replaced only by one that serves it (its every divides the stored one's and it has
  // the stored channels): a series one study asked for is never lost to another's.
  // Inside the caller's transaction.
  void write_metrics(long long job, const std::vector<MetricValue>& metrics);
  // True when it changed what is stored.
  bool write_series(long long job, const JobResult& r, bool only_if_serving);
  long long ensure_definition(const MetricDefinitionRecord& d);
  long long ensure_fingerprint(const FingerprintMethod& f);

  // The columns p0.. of study_jobs: how many there are; made up to n.
  size_t swept_columns();
  void ensure_swept_columns(size_t n);
  // (Re)creates the view of a study from its swept keys and the writer's metric columns.
  void refresh_view(long long study);
  void refresh_all_views();
  // Makes the table boundaries when missing and the view b_<study> of a boundary study
  // searching along `keys[0]` (runner/boundary.h); it shows the design point's swept keys
  // but `keys` (the searched key and, with members, solver.perturbation).
  void refresh_boundary_view(long long study, const std::vector<std::string>& keys);

 private:
  void load_definitions();
  void register_in_transaction(const WriterDefinitions& writer);
  long long find_set(const std::string& definitions_json, bool insert);

  sql::Connection& db_;
  std::map<long long, Definition> definitions_;             // by id
  std::map<long long, std::vector<long long>> sets_;        // metric set -> definition ids
  std::vector<long long> writer_metrics_;                   // the writer's definitions, in order
  long long set_ = -1, fingerprint_ = -1;
};

}  // namespace cyclo
