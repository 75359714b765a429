// Design: a merge is two passes in one write transaction on the output. The plan reads
// every input (each in its own read snapshot) and decides, per job id, which database holds
// the state to keep, collecting every refusal; only a plan without refusals is written,
// by copying jobs, studies and links from the chosen inputs through the database's own
// writes (integer keys differ between files: rows are copied by what they mean). A new
// output is built in a temporary file beside it and renamed into place at the end, so a
// refused or failed merge never removes a file another process may have made meanwhile.
#include "db/merge.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <stdio.h>
#include <unistd.h>

#include <bit>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <set>

#include "db/results.h"
#include "db/sqlite.h"

namespace cyclo {

namespace {

namespace fs = std::filesystem;

enum Rank { kAbsent = -1, kPending = 0, kFailure = 1, kResult = 2 };

int rank_of(const std::optional<JobState>& s) {
  if (!s) return kAbsent;
  return s->status == JobStatus::pending  ? kPending
         : s->status == JobStatus::failed ? kFailure
                                          : kResult;
}

std::string show(const std::optional<double>& v) {
  return v ? fmt::format("{}", *v) : "NULL";
}

// The first thing that differs between two results, or "" when they are the same bits.
std::string difference(const JobRecord& a, const JobRecord& b) {
  const JobResult &x = a.result, &y = b.result;
  if (x.status != y.status)
    return fmt::format("status {} vs {}", status_name(x.status), status_name(y.status));
  if (a.fingerprint.name != b.fingerprint.name)
    return fmt::format("series fingerprints of two methods ({} vs {})", a.fingerprint.name,
                       b.fingerprint.name);
  if (x.series_fingerprint != y.series_fingerprint)
    return fmt::format("series_fingerprint {:.12} vs {:.12}", x.series_fingerprint,
                       y.series_fingerprint);
  std::map<std::string, std::optional<double>> mx, my;
  for (const auto& m : x.metrics) mx[fmt::format("{}@{}", m.name, m.version)] = m.value;
  for (const auto& m : y.metrics) my[fmt::format("{}@{}", m.name, m.version)] = m.value;
  if (mx.size() != my.size()) return "different metric definitions";
  for (const auto& [name, v] : mx) {
    auto it = my.find(name);
    if (it == my.end()) return "different metric definitions";
    auto bits = [](const std::optional<double>& d) {
      return d ? std::optional(std::bit_cast<uint64_t>(*d)) : std::nullopt;
    };
    if (bits(v) != bits(it->second))
      return fmt::format("{} {} vs {}", name, show(v), show(it->second));
  }
  return "";
}

// Where the state a job id keeps comes from.
struct Kept {
  size_t source = 0;  // 0: the output, i: inputs[i - 1]
  int rank = kAbsent;
  bool stored = false;  // the output had the id before the merge
  bool same = false;    // taken for its series only: the result is the one kept
};

// A study's definition or a link's job, and the database it was first seen in.
struct Held {
  size_t source = 0;
  std::string value;  // "" when not seen yet
};

enum class Take { existing, incoming, conflict };

class Merge {
 public:
  Merge(std::vector<std::unique_ptr<ResultsDb>> sources, Prefer prefer)
      : sources_(std::move(sources)), prefer_(prefer) {}

  MergeSummary run() {
    sql::Transaction t(out().connection());
    std::deque<sql::Transaction> snapshots;  // each input read as of one moment
    for (size_t i = 1; i < sources_.size(); ++i)
      snapshots.emplace_back(sources_[i]->connection(), sql::Transaction::read);
    for (size_t i = 1; i < sources_.size(); ++i) plan(i);
    if (!summary_.refusals.empty()) return summary_;
    write();
    count_jobs();
    t.commit();
    return summary_;
  }

 private:
  ResultsDb& out() { return *sources_[0]; }
  void refuse(std::string why) { summary_.refusals.push_back(std::move(why)); }

  void plan(size_t i) {
    ResultsDb& in = *sources_[i];
    for (const std::string& name : in.study_names()) {
      const std::string sha = in.study(name)->definition_sha256;
      auto it = definitions_.find(name);
      if (it == definitions_.end()) {
        const auto stored = out().study(name);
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
    if (out_links_.empty())
      for (const LinkRecord& l : out().links()) out_links_[{l.study, l.index}] = l.job;
    for (const LinkRecord& l : in.links()) {
      const auto key = std::pair(l.study, l.index);
      auto it = links_.find(key);
      if (it == links_.end()) {
        auto stored = out_links_.find(key);
        it = links_.emplace(key, Held{0, stored == out_links_.end() ? "" : stored->second}).first;
      }
      Held& held = it->second;
      if (held.value.empty())
        held = {i, l.job};
      else if (held.value != l.job)
        refuse(fmt::format("study '{}' index {} is job {:.16} in {} but job {:.16} in {}",
                           l.study, l.index, held.value, sources_[held.source]->path(), l.job,
                           in.path()));
    }
    for (const std::string& id : in.job_ids()) {
      auto it = jobs_.find(id);
      if (it == jobs_.end()) {
        const int r = rank_of(out().job_state(id));
        it = jobs_.emplace(id, Kept{0, r, r != kAbsent}).first;
      }
      Kept& kept = it->second;
      ResultsDb& existing = *sources_[kept.source];
      const int incoming = rank_of(in.job_state(id));
      Take take;
      std::string why;
      if (incoming != kept.rank) {
        take = incoming > kept.rank ? Take::incoming : Take::existing;
      } else if (prefer_ == Prefer::incoming) {
        take = Take::incoming;
      } else if (kept.rank < kResult || prefer_ == Prefer::existing) {
        take = Take::existing;
      } else {
        why = difference(*existing.read_job(id), *in.read_job(id));
        // The same result: the output keeps it, and takes a series that serves more.
        take = why.empty() ? Take::incoming : Take::conflict;
      }
      switch (take) {
        case Take::incoming:
          kept.same = kept.rank == kResult && incoming == kResult && why.empty() &&
                      prefer_ != Prefer::incoming;
          kept.source = i, kept.rank = incoming;
          break;
        case Take::conflict:
          refuse(fmt::format("job {:.16} has different results in {} and {} ({}): choose one "
                             "with --prefer existing|incoming",
                             id, existing.path(), in.path(), why));
          break;
        case Take::existing:
          break;
      }
    }
  }

  // Every input's studies, then the jobs each wins, then the links: the order their
  // references need.
  void write() {
    for (size_t i = 1; i < sources_.size(); ++i)
      for (const std::string& name : sources_[i]->study_names())
        if (!out().study(name)) {
          out().put_study(*sources_[i]->study(name), false);
          ++summary_.studies_added;
        }
    for (size_t i = 1; i < sources_.size(); ++i)
      for (const auto& [id, kept] : jobs_)
        if (kept.source == i) out().write_job(*sources_[i]->read_job(id));
    for (size_t i = 1; i < sources_.size(); ++i)
      for (const LinkRecord& l : sources_[i]->links()) out().write_link(l);
    write_boundaries();
  }

  // A boundary study's design points from every database that has them (the shards of one
  // run hold disjoint points): of one point, the search that went furthest, which is every
  // shorter one's continuation (the search is deterministic).
  void write_boundaries() {
    std::set<std::string> names;
    for (size_t i = 1; i < sources_.size(); ++i)
      for (const std::string& name : sources_[i]->study_names()) names.insert(name);
    for (const std::string& name : names) {
      std::optional<ResultsDb::Boundaries> merged;
      std::map<long long, BoundaryRow> points;
      for (auto& source : sources_) {
        auto b = source->read_boundaries(name);
        if (!b) continue;
        if (!merged) merged = ResultsDb::Boundaries{b->hidden, {}};
        for (BoundaryRow& r : b->rows) {
          auto [it, added] = points.emplace(r.point, r);
          if (!added && r.evaluations > it->second.evaluations) it->second = std::move(r);
        }
      }
      if (!merged) continue;
      for (auto& [point, r] : points) merged->rows.push_back(std::move(r));
      out().write_boundaries(name, *merged);
    }
  }

  void count_jobs() {
    for (const auto& [id, kept] : jobs_)
      ++(kept.source == 0 || kept.same ? summary_.jobs_kept
         : kept.stored    ? summary_.jobs_replaced
                          : summary_.jobs_added);
  }

  std::vector<std::unique_ptr<ResultsDb>> sources_;  // [0]: the output, then the inputs
  Prefer prefer_;
  std::map<std::string, Held> definitions_;                  // study -> definition_sha256
  std::map<std::pair<std::string, long long>, Held> links_;  // (study, idx) -> job
  std::map<std::pair<std::string, long long>, std::string> out_links_;
  std::map<std::string, Kept> jobs_;
  MergeSummary summary_;
};

void remove_database(const std::string& path) {
  std::error_code ec;
  for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(path + suffix, ec);
}

bool nonempty(const std::string& path) {
  std::error_code ec;
  return fs::exists(path, ec) && !(fs::is_regular_file(path, ec) && fs::file_size(path, ec) == 0);
}

// A short name for the new output's temporary file beside it (in its directory).
std::string temporary_beside(const std::string& path) {
  std::random_device rd;
  const fs::path dir = fs::path(path).parent_path();
  return (dir / fmt::format(".cyclo-merge-{:08x}.db", rd())).string();
}

}  // namespace

MergeSummary merge_databases(const std::string& out, const std::vector<std::string>& inputs,
                             Prefer prefer, const WriterDefinitions& writer) {
  sql::require_file_name(out);
  std::error_code ec;
  for (const auto& in : inputs)
    if (fs::exists(out, ec) && fs::equivalent(in, out, ec))
      return {{fmt::format("{} is the output database itself", in)}};
  // The inputs first: a bad one is refused before the output is touched.
  std::vector<std::unique_ptr<ResultsDb>> sources(1);
  for (const auto& in : inputs)
    sources.push_back(std::make_unique<ResultsDb>(in, Access::read_only, writer));
  const bool existed = nonempty(out);
  const std::string target = existed ? out : temporary_beside(out);
  MergeSummary summary;
  try {
    sources[0] = std::make_unique<ResultsDb>(target, Access::create, writer);
    summary = Merge(std::move(sources), prefer).run();
  } catch (...) {
    if (!existed) remove_database(target);
    throw;
  }
  if (existed) return summary;
  if (!summary.refusals.empty()) {
    remove_database(target);
    return summary;
  }
  // Closed (Merge's sources are gone), so the file alone holds every commit: into place,
  // unless another process made `out` meanwhile — then merge into that one.
  if (renameat2(AT_FDCWD, target.c_str(), AT_FDCWD, out.c_str(), RENAME_NOREPLACE) == 0)
    return summary;
  const int err = errno;
  remove_database(target);
  if (err == EEXIST) return merge_databases(out, inputs, prefer, writer);
  throw sql::Error(fmt::format("{}: cannot move the merged database into place: {}", out,
                               std::strerror(err)));
}

}  // namespace cyclo
