// Design: a merge is two passes in one write transaction on the output. The plan reads
// every input (each in its own read snapshot) and decides, per job id, which database holds
// the state to keep, collecting every refusal; only a plan without refusals is written,
// by copying rows from the chosen inputs.
#include "db/merge.h"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>

#include "db/json.h"
#include "db/results.h"
#include "db/sqlite.h"

namespace cyclo {

namespace {

constexpr const char* kJobColumns =
    "id, case_json, status, failure_reason, end_time, started, finished, wall_time, host, "
    "thread, series_sha256, provenance_id";

enum Rank { kAbsent = -1, kPending = 0, kFailure = 1, kResult = 2 };

int rank_of(const std::string& status) {
  return status == "pending" ? kPending : status == "failed" ? kFailure : kResult;
}

// A job's result as a merge compares it: status, series hash and metrics, bit for bit.
struct Result {
  struct Metric {
    std::string name;
    std::optional<uint64_t> bits;  // nullopt: NULL (undefined)
    bool operator==(const Metric&) const = default;
  };
  std::string status, series_sha256;
  std::vector<Metric> metrics;  // sorted by name
  bool operator==(const Result&) const = default;
};

std::string show(const std::optional<uint64_t>& bits) {
  return bits ? fmt::format("{}", std::bit_cast<double>(*bits)) : "NULL";
}

// The first thing that differs between two results, for the refusal.
std::string difference(const Result& a, const Result& b) {
  if (a.status != b.status) return fmt::format("status {} vs {}", a.status, b.status);
  if (a.series_sha256 != b.series_sha256)
    return fmt::format("series_sha256 {:.12} vs {:.12}", a.series_sha256, b.series_sha256);
  for (size_t k = 0; k < std::min(a.metrics.size(), b.metrics.size()); ++k) {
    if (a.metrics[k].name != b.metrics[k].name) break;
    if (a.metrics[k].bits != b.metrics[k].bits)
      return fmt::format("{} {} vs {}", a.metrics[k].name, show(a.metrics[k].bits),
                         show(b.metrics[k].bits));
  }
  return "different metric names";
}

// One database taking part, with the statements the plan runs on it for every job.
struct Source {
  Source(const std::string& path, sql::Open mode)
      : db(path, mode),
        job(db.connection().prepare("SELECT status, series_sha256 FROM jobs WHERE id = ?")),
        metrics(db.connection().prepare(
            "SELECT name, value FROM metrics WHERE job = ? ORDER BY name")) {}
  const std::string& path() const { return db.path(); }
  sql::Connection& connection() { return db.connection(); }

  int rank(const std::string& id) {
    job.bind(1, id);
    const int r = job.step() ? rank_of(job.text(0)) : kAbsent;
    job.reset();
    return r;
  }
  Result result(const std::string& id) {
    Result r;
    job.bind(1, id).step();
    r.status = job.text(0), r.series_sha256 = job.text(1);
    job.reset();
    metrics.bind(1, id);
    while (metrics.step()) {
      Result::Metric& m = r.metrics.emplace_back(Result::Metric{metrics.text(0), {}});
      if (!metrics.is_null(1)) m.bits = std::bit_cast<uint64_t>(metrics.real(1));
    }
    metrics.reset();
    return r;
  }

  ResultsDb db;
  sql::Statement job, metrics;
};

// Where the state a job id keeps comes from.
struct Kept {
  size_t source = 0;  // 0: the output, i: inputs[i - 1]
  int rank = kAbsent;
  bool stored = false;  // the output had the id before the merge
};

// A study's definition or a link's job, and the database it was first seen in.
struct Held {
  size_t source = 0;
  std::string value;  // "" when not seen yet
};

enum class Take { existing, incoming, conflict };

Take decide(const Kept& existing, int incoming, Prefer prefer, const auto& same_result) {
  if (incoming != existing.rank) return incoming > existing.rank ? Take::incoming : Take::existing;
  if (prefer == Prefer::incoming) return Take::incoming;
  if (existing.rank < kResult || prefer == Prefer::existing) return Take::existing;
  return same_result() ? Take::existing : Take::conflict;
}

// Copies the rows a SELECT yields (given the key as ?1, if any) through an INSERT that
// takes their columns in order; counts the rows inserted.
struct RowCopy {
  RowCopy(sql::Connection& from, const std::string& select, sql::Connection& to,
          const std::string& insert)
      : to(to), select(from.prepare(select)), insert(to.prepare(insert)) {}
  long long run(const std::string& key) {
    select.bind(1, key);
    return run();
  }
  long long run() {
    long long n = 0;
    while (select.step()) {
      for (int c = 0; c < select.columns(); ++c) insert.bind_column(c + 1, select, c);
      insert.run();
      n += to.changes();
    }
    select.reset();
    return n;
  }
  sql::Connection& to;
  sql::Statement select, insert;
};

class Merge {
 public:
  Merge(std::vector<std::unique_ptr<Source>> sources, Prefer prefer)
      : sources_(std::move(sources)), prefer_(prefer) {}

  MergeSummary run() {
    sql::Transaction t(out().connection());
    std::deque<sql::Transaction> snapshots;  // each input read as of one moment
    for (size_t i = 1; i < sources_.size(); ++i)
      snapshots.emplace_back(sources_[i]->connection(), sql::Transaction::read);
    for (size_t i = 1; i < sources_.size(); ++i) plan(*sources_[i], i);
    if (!summary_.refusals.empty()) return summary_;
    write();
    count_jobs();
    t.commit();
    return summary_;
  }

 private:
  Source& out() { return *sources_[0]; }
  void refuse(std::string why) { summary_.refusals.push_back(std::move(why)); }

  void plan(Source& in, size_t i) {
    plan_studies(in, i);
    plan_links(in, i);
    plan_jobs(in, i);
  }

  void plan_studies(Source& in, size_t i) {
    auto q = in.connection().prepare("SELECT name, definition_sha256 FROM studies");
    while (q.step()) {
      const std::string name = q.text(0), sha = q.text(1);
      auto it = definitions_.find(name);
      if (it == definitions_.end()) {
        const auto stored = out().db.study(name);
        it = definitions_.emplace(name, Held{0, stored ? stored->definition_sha256 : ""}).first;
      }
      Held& held = it->second;
      if (held.value.empty())
        held = {i, sha};
      else if (held.value != sha)
        refuse(fmt::format(
            "study '{}' is defined differently in {} and {} (definition_sha256 {:.12} vs "
            "{:.12}): only databases of the same study definition merge",
            name, sources_[held.source]->path(), in.path(), held.value, sha));
    }
  }

  void plan_links(Source& in, size_t i) {
    auto q = in.connection().prepare("SELECT study, idx, job FROM study_jobs");
    auto stored =
        out().connection().prepare("SELECT job FROM study_jobs WHERE study = ? AND idx = ?");
    while (q.step()) {
      const auto key = std::pair(q.text(0), q.integer(1));
      const std::string job = q.text(2);
      auto it = links_.find(key);
      if (it == links_.end()) {
        stored.bind(1, key.first).bind(2, key.second);
        it = links_.emplace(key, Held{0, stored.step() ? stored.text(0) : ""}).first;
        stored.reset();
      }
      Held& held = it->second;
      if (held.value.empty())
        held = {i, job};
      else if (held.value != job)
        refuse(fmt::format("study '{}' index {} is job {:.16} in {} but job {:.16} in {}",
                           key.first, key.second, held.value, sources_[held.source]->path(), job,
                           in.path()));
    }
  }

  void plan_jobs(Source& in, size_t i) {
    auto q = in.connection().prepare("SELECT id, status FROM jobs");
    while (q.step()) {
      const std::string id = q.text(0);
      auto it = jobs_.find(id);
      if (it == jobs_.end()) {
        const int r = out().rank(id);
        it = jobs_.emplace(id, Kept{0, r, r != kAbsent}).first;
      }
      Kept& kept = it->second;
      Source& existing = *sources_[kept.source];
      const int incoming = rank_of(q.text(1));
      switch (
          decide(kept, incoming, prefer_, [&] { return existing.result(id) == in.result(id); })) {
        case Take::incoming:
          kept.source = i, kept.rank = incoming;
          break;
        case Take::conflict:
          refuse(fmt::format(
              "job {:.16} has different results in {} and {} ({}): choose "
              "one with --prefer existing|incoming",
              id, existing.path(), in.path(), difference(existing.result(id), in.result(id))));
          break;
        case Take::existing:
          break;
      }
    }
  }

  // Every input's studies, then the jobs each wins (with their provenance), then the
  // parameters and links: the order their foreign keys need.
  void write() {
    sql::Connection& to = out().connection();
    for (size_t i = 1; i < sources_.size(); ++i)
      summary_.studies_added +=
          RowCopy(sources_[i]->connection(), "SELECT * FROM studies", to,
                  "INSERT OR IGNORE INTO studies VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)")
              .run();
    for (size_t i = 1; i < sources_.size(); ++i) write_jobs(sources_[i]->connection(), i);
    for (size_t i = 1; i < sources_.size(); ++i) write_links(sources_[i]->connection());
  }

  void write_links(sql::Connection& from) {
    sql::Connection& to = out().connection();
    RowCopy(from, "SELECT * FROM parameters", to,
            "INSERT OR IGNORE INTO parameters VALUES (?, ?, ?)")
        .run();
    RowCopy(from, "SELECT * FROM study_jobs", to,
            "INSERT OR IGNORE INTO study_jobs VALUES (?, ?, ?)")
        .run();
    auto q = from.prepare("SELECT name, metrics_json FROM studies");
    while (q.step()) out().db.add_metrics(q.text(0), json_strings(from, q.text(1)));
  }

  void write_jobs(sql::Connection& from, size_t i) {
    sql::Connection& to = out().connection();
    RowCopy provenance(
        from, "SELECT p.* FROM provenance p JOIN jobs j ON p.id = j.provenance_id WHERE j.id = ?",
        to, "INSERT OR IGNORE INTO provenance VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
    RowCopy job(from, fmt::format("SELECT {} FROM jobs WHERE id = ?", kJobColumns), to,
                fmt::format("INSERT INTO jobs ({0}) VALUES ({1}) ON CONFLICT (id) DO UPDATE "
                            "SET ({0}) = ({1})",
                            kJobColumns, "?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12"));
    RowCopy metrics(from, "SELECT * FROM metrics WHERE job = ?", to,
                    "INSERT INTO metrics VALUES (?, ?, ?)");
    RowCopy series(from, "SELECT * FROM timeseries WHERE job = ?", to,
                   "INSERT INTO timeseries VALUES (?, ?, ?, ?)");
    auto clear_metrics = to.prepare("DELETE FROM metrics WHERE job = ?");
    auto clear_series = to.prepare("DELETE FROM timeseries WHERE job = ?");
    for (const auto& [id, kept] : jobs_) {
      if (kept.source != i) continue;
      provenance.run(id);
      job.run(id);
      clear_metrics.bind(1, id).run();
      metrics.run(id);
      clear_series.bind(1, id).run();
      series.run(id);
    }
  }

  void count_jobs() {
    for (const auto& [id, kept] : jobs_)
      ++(kept.source == 0 ? summary_.jobs_kept
         : kept.stored    ? summary_.jobs_replaced
                          : summary_.jobs_added);
  }

  std::vector<std::unique_ptr<Source>> sources_;  // [0]: the output, then the inputs
  Prefer prefer_;
  std::map<std::string, Held> definitions_;                  // study -> definition_sha256
  std::map<std::pair<std::string, long long>, Held> links_;  // (study, idx) -> job
  std::map<std::string, Kept> jobs_;
  MergeSummary summary_;
};

void remove_database(const std::string& path) {
  std::error_code ec;
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path + suffix, ec);
}

}  // namespace

MergeSummary merge_databases(const std::string& out, const std::vector<std::string>& inputs,
                             Prefer prefer) {
  std::error_code ec;
  const bool existed = std::filesystem::exists(out, ec);
  for (const auto& in : inputs)
    if (existed && std::filesystem::equivalent(in, out, ec))
      return {{fmt::format("{} is the output database itself", in)}};
  // The inputs first: a bad one is refused before the output is created.
  std::vector<std::unique_ptr<Source>> sources(1);
  for (const auto& in : inputs)
    sources.push_back(std::make_unique<Source>(in, sql::Open::read_only));
  MergeSummary summary;
  try {
    sources[0] = std::make_unique<Source>(out, sql::Open::create);
    summary = Merge(std::move(sources), prefer).run();
  } catch (...) {
    if (!existed) remove_database(out);
    throw;
  }
  if (!existed && !summary.refusals.empty()) remove_database(out);
  return summary;
}

}  // namespace cyclo
