// The single writer of a run (ninja's BuildLog): one thread owns the database connection
// and does every read and write of the run in order, each in its own short transaction —
// links from the planner, claims and state lookups for the workers (answered first, so
// that dispatching a job never waits behind a queue of results), each finished job's
// result, and a heartbeat of this process's claims.
//
// Design note. A storage error (a full disk, a damaged file, a series SQLite refuses)
// stops the run at once: the error is kept, `stop` is set so that the workers abandon
// their jobs (which stay pending), every later call fails with StorageError, and every job
// stored before stays stored. Nothing computed is thrown away silently: a result that
// cannot be stored is counted and said.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "db/results.h"

namespace cyclo {

struct StorageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct StoreCounts {
  long long stored = 0;             // results stored
  long long kept_results = 0;       // failures (or unasked results) not stored over a result
  long long series_not_stored = 0;  // series-only runs that gave another result
  long long lost = 0;               // results not stored because of the storage error
};

class Store {
 public:
  // A claim is live while its heartbeat is younger than kLease seconds; this process
  // renews its own every kHeartbeat seconds.
  static constexpr double kLease = 60.0, kHeartbeat = 10.0;

  Store(ResultsDb& db, const Provenance& provenance, std::atomic<bool>& stop);
  ~Store();
  Store(const Store&) = delete;

  // Calls that wait for their answer; they throw StorageError after a storage error.
  std::vector<JobState> link(long long study, const std::vector<JobLink>& jobs,
                             const std::string& base_json);
  ClaimOutcome claim(const std::string& id, long long planned_version);
  std::optional<JobState> state(const std::string& id);
  long long unlink_from(long long study, long long count);
  // The study's finished jobs (ResultsDb::outcomes).
  Outcomes outcomes(const std::string& study);
  void put_boundaries(long long study, const std::vector<std::string>& keys, long long max_jobs,
                      const std::vector<BoundaryRow>& rows);
  // Waits until every result pushed before is stored (or lost to a storage error).
  void flush();
  // Queues a finished job's result.
  void push(JobResult result);
  // Stores what is queued, releases this process's claims and stops the thread.
  void finish();

  const Holder& holder() const { return holder_; }
  StoreCounts counts() const;
  long long relinked() const { return relinked_; }
  // The storage error that stopped the run, if one did.
  std::optional<std::string> error() const;

 private:
  using Op = std::function<void()>;
  // Runs f on the writer thread and waits for it: before the queued results when `urgent`.
  template <class T>
  T call(std::function<T()> f, bool urgent = true);
  void loop();
  void fail(const std::string& why);

  ResultsDb& db_;
  Provenance provenance_;
  Holder holder_;
  std::atomic<bool>& stop_;
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<Op> urgent_, queue_;
  bool closed_ = false;
  std::optional<std::string> error_;  // written under mutex_, read by the writer thread freely
  std::atomic<long long> stored_{0}, kept_{0}, series_not_stored_{0}, lost_{0};
  long long relinked_ = 0;
  std::thread thread_;
};

}  // namespace cyclo
