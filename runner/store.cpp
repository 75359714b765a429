#include "runner/store.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <future>

#include "db/sqlite.h"
#include "runner/job.h"

namespace cyclo {

Store::Store(ResultsDb& db, const Provenance& provenance, std::atomic<bool>& stop)
    : db_(db),
      provenance_(provenance),
      holder_{host_name(), static_cast<long long>(getpid())},
      stop_(stop),
      thread_([this] { loop(); }) {}

Store::~Store() {
  try {
    finish();
  } catch (...) {
  }
}

void Store::fail(const std::string& why) {
  {
    std::lock_guard lock(mutex_);
    if (!error_) error_ = why;
  }
  stop_ = true;
}

template <class T>
T Store::call(std::function<T()> f, bool urgent) {
  auto task = std::make_shared<std::packaged_task<T()>>([this, f] {
    if (error_) throw StorageError(*error_);
    try {
      return f();
    } catch (const sql::Error& e) {
      fail(e.what());
      throw StorageError(e.what());
    }
  });
  std::future<T> answer = task->get_future();
  {
    std::lock_guard lock(mutex_);
    if (closed_ || error_) throw StorageError(error_.value_or("the database writer has stopped"));
    (urgent ? urgent_ : queue_).push_back([task] { (*task)(); });
  }
  ready_.notify_one();
  return answer.get();
}

std::vector<JobState> Store::link(long long study, const std::vector<JobLink>& jobs,
                                  const std::string& base_json) {
  return call<std::vector<JobState>>(
      [&] { return db_.link_jobs(study, jobs, base_json, &relinked_); });
}

ClaimOutcome Store::claim(const std::string& id, long long planned_version) {
  return call<ClaimOutcome>([&] { return db_.claim(id, holder_, planned_version, kLease); });
}

std::optional<JobState> Store::state(const std::string& id) {
  return call<std::optional<JobState>>([&] { return db_.job_state(id); });
}

long long Store::unlink_from(long long study, long long count) {
  return call<long long>([&] { return db_.unlink_from(study, count); });
}

Outcomes Store::outcomes(const std::string& study) {
  return call<Outcomes>([&] { return db_.outcomes(study); });
}

void Store::put_boundaries(long long study, const std::vector<std::string>& keys,
                           long long max_jobs, const std::vector<BoundaryRow>& rows) {
  call<bool>([&] {
    db_.put_boundaries(study, keys, max_jobs, rows);
    return true;
  });
}

void Store::flush() {
  call<bool>([] { return true; }, false);
}

void Store::push(JobResult result) {
  {
    std::lock_guard lock(mutex_);
    if (closed_ || error_) {
      ++lost_;
      return;
    }
    queue_.push_back([this, r = std::move(result)] {
      if (error_) {
        ++lost_;
        return;
      }
      try {
        switch (db_.store(r, provenance_, holder_)) {
          case StoreOutcome::stored:
            ++stored_;
            break;
          case StoreOutcome::kept_result:
            ++kept_;
            spdlog::warn("job {}: a result is stored already; this run's {} was not stored over it",
                         r.id.substr(0, 16), r.status == JobStatus::failed ? "failure" : "result");
            break;
          case StoreOutcome::series_not_stored:
            ++series_not_stored_;
            spdlog::warn("job {}: run again for its time series, it gave other results than the "
                         "stored ones (another cyclo commit?): series not stored; --rerun-stale "
                         "recomputes the job",
                         r.id.substr(0, 16));
            break;
        }
      } catch (const sql::Error& e) {
        ++lost_;
        fail(e.what());
      }
    });
  }
  ready_.notify_one();
}

void Store::loop() {
  using clock = std::chrono::steady_clock;
  auto last_beat = clock::now();
  for (;;) {
    Op op;
    {
      std::unique_lock lock(mutex_);
      ready_.wait_for(lock, std::chrono::seconds(1),
                      [&] { return closed_ || !urgent_.empty() || !queue_.empty(); });
      if (!urgent_.empty()) {
        op = std::move(urgent_.front());
        urgent_.pop_front();
      } else if (!queue_.empty()) {
        op = std::move(queue_.front());
        queue_.pop_front();
      } else if (closed_) {
        break;
      }
    }
    if (op) op();
    if (clock::now() - last_beat > std::chrono::duration<double>(kHeartbeat) && !error_) {
      try {
        db_.heartbeat(holder_);
      } catch (const sql::Error& e) {
        fail(e.what());
      }
      last_beat = clock::now();
    }
  }
  try {
    db_.release_claims(holder_);  // jobs abandoned in flight are free for others at once
  } catch (const sql::Error& e) {
    if (!error_) fail(e.what());
  }
}

void Store::finish() {
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  ready_.notify_one();
  if (thread_.joinable()) thread_.join();
}

StoreCounts Store::counts() const {
  return {stored_.load(), kept_.load(), series_not_stored_.load(), lost_.load()};
}

std::optional<std::string> Store::error() const {
  std::lock_guard lock(mutex_);
  return error_;
}

}  // namespace cyclo
