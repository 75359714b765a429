#include "runner/executor.h"

#include <omp.h>

#include <exception>

#include "runner/job.h"

namespace cyclo {

namespace {

// One worker: tasks until none is left or the run stops. Nothing leaves it as an
// exception (an OpenMP region must not throw): a source that fails stops this worker
// and is rethrown by the caller.
void work(TaskSource& source, const std::function<void(JobResult&&)>& done,
          const std::atomic<bool>& stop, const ExecutorOptions& options, int thread,
          std::exception_ptr& error) {
  const JobControl control{&stop, options.job_timeout, thread};
  try {
    while (!stop.load()) {
      std::optional<Task> task = source.next();
      if (!task) return;
      std::optional<JobResult> r = execute_job(task->id, task->value, task->series, control);
      if (!r) return;  // abandoned: the run stops
      r->series_only = task->series_only;
      r->replaces_result = task->replaces_result;
      done(std::move(*r));
    }
  } catch (...) {
    error = std::current_exception();
  }
}

}  // namespace

void SerialExecutor::run(TaskSource& source, const std::function<void(JobResult&&)>& done,
                         const std::atomic<bool>& stop, const ExecutorOptions& options) {
  std::exception_ptr error;
  work(source, done, stop, options, 0, error);
  if (error) std::rethrow_exception(error);
}

void OpenMpExecutor::run(TaskSource& source, const std::function<void(JobResult&&)>& done,
                         const std::atomic<bool>& stop, const ExecutorOptions& options) {
  std::vector<std::exception_ptr> errors(static_cast<size_t>(threads_));
#pragma omp parallel num_threads(threads_)
  {
    const int t = omp_get_thread_num();
    work(source, done, stop, options, t, errors[static_cast<size_t>(t)]);
  }
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace cyclo
