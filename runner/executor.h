// Executors (ninja's CommandRunner): run jobs taken from a source and hand each finished
// one to a sink. The OpenMP executor runs `threads` jobs at a time, one per thread; the
// serial one runs them in the calling thread (tests, and a single job). Neither knows
// where jobs come from (a plan, the stored jobs of a repro) nor where results go (the
// database's single writer, a table in memory).
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <optional>
#include <string>

#include "db/results.h"
#include "engine/case.h"
#include "runner/study.h"

namespace cyclo {

struct Task {
  std::string id;  // job hash
  Case value;
  TimeseriesRequest series;      // what to record (every 0: none)
  bool series_only = false;      // see JobResult
  bool replaces_result = false;
};

// Where an executor takes tasks from. next() is called from several threads at once
// (it must be thread-safe) and may block; nullopt means there are no more.
class TaskSource {
 public:
  virtual ~TaskSource() = default;
  virtual std::optional<Task> next() = 0;
};

struct ExecutorOptions {
  std::optional<long long> job_timeout;  // [s] wall clock per job: a job over it fails
};

class Executor {
 public:
  virtual ~Executor() = default;
  // Runs tasks until the source has no more or `stop` is set; gives every finished job's
  // result to `done` (called from the thread that ran it; it must be thread-safe). A job
  // abandoned because `stop` was set gives nothing.
  virtual void run(TaskSource& source, const std::function<void(JobResult&&)>& done,
                   const std::atomic<bool>& stop, const ExecutorOptions& options) = 0;
};

class SerialExecutor : public Executor {
 public:
  void run(TaskSource& source, const std::function<void(JobResult&&)>& done,
           const std::atomic<bool>& stop, const ExecutorOptions& options) override;
};

class OpenMpExecutor : public Executor {
 public:
  explicit OpenMpExecutor(int threads) : threads_(threads) {}
  void run(TaskSource& source, const std::function<void(JobResult&&)>& done,
           const std::atomic<bool>& stop, const ExecutorOptions& options) override;

 private:
  int threads_;
};

}  // namespace cyclo
