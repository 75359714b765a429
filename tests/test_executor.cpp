// Executors and the store (runner/executor.h, runner/store.h) with their real parts: a
// task source in memory, real simulations of short cases, a real database file.
#include <gtest/gtest.h>

#include <atomic>
#include <mutex>
#include <set>

#include "db/results.h"
#include "db/sqlite.h"
#include "runner/executor.h"
#include "runner/job.h"
#include "runner/case_file.h"
#include "runner/store.h"
#include "tests/temp_dir.h"

namespace cyclo {
namespace {

// Short cases that differ in damping; one with too short a window is refused by the engine
// at run time (a failed job), one diverges.
Case short_case(double damping) {
  Case c;
  c.solver.t_end = 0.005;
  c.metrics.window = {0.0025, 0.005};
  c.profile.points = 500;
  c.contact.damping = damping;
  return c;
}

class ListSource : public TaskSource {
 public:
  explicit ListSource(std::vector<Task> tasks) : tasks_(std::move(tasks)) {}
  std::optional<Task> next() override {
    std::lock_guard lock(mutex_);
    ++calls;
    if (next_ >= tasks_.size()) return std::nullopt;
    return tasks_[next_++];
  }
  int calls = 0;

 private:
  std::mutex mutex_;
  std::vector<Task> tasks_;
  size_t next_ = 0;
};

std::vector<Task> tasks(int n) {
  std::vector<Task> out;
  for (int i = 0; i < n; ++i) {
    const Case c = short_case(100.0 + 10 * i);
    out.push_back({job_hash(c), c, {}, false, false});
  }
  return out;
}

template <class E>
std::map<std::string, JobResult> run_all(E&& executor, std::vector<Task> list,
                                         const std::atomic<bool>& stop) {
  ListSource source(std::move(list));
  std::mutex m;
  std::map<std::string, JobResult> out;
  executor.run(source, [&](JobResult&& r) {
    std::lock_guard lock(m);
    EXPECT_TRUE(out.emplace(r.id, std::move(r)).second) << "a job run twice";
  }, stop, {});
  return out;
}

TEST(Executor, SerialAndOpenMpRunEveryTaskOnceWithTheSameBits) {
  const std::atomic<bool> go{false};
  const auto serial = run_all(SerialExecutor(), tasks(6), go);
  const auto parallel = run_all(OpenMpExecutor(2), tasks(6), go);
  ASSERT_EQ(serial.size(), 6u);
  ASSERT_EQ(parallel.size(), 6u);
  for (const auto& [id, r] : serial) {
    const JobResult& p = parallel.at(id);
    EXPECT_EQ(r.status, JobStatus::done);
    EXPECT_EQ(r.series_fingerprint, p.series_fingerprint);
    ASSERT_EQ(r.metrics.size(), p.metrics.size());
    for (size_t k = 0; k < r.metrics.size(); ++k) EXPECT_EQ(r.metrics[k].value, p.metrics[k].value);
  }
}

TEST(Executor, AStoppedRunTakesNoTaskAndGivesNothing) {
  const std::atomic<bool> stopped{true};
  ListSource source(tasks(3));
  int results = 0;
  OpenMpExecutor(2).run(source, [&](JobResult&&) { ++results; }, stopped, {});
  EXPECT_EQ(results, 0);
  EXPECT_EQ(source.calls, 0);
}

TEST(Executor, AnErrorOfTheSourceReachesTheCaller) {
  struct Failing : TaskSource {
    std::optional<Task> next() override { throw StorageError("the disk is gone"); }
  } source;
  const std::atomic<bool> go{false};
  EXPECT_THROW(OpenMpExecutor(2).run(source, [](JobResult&&) {}, go, {}), StorageError);
  EXPECT_THROW(SerialExecutor().run(source, [](JobResult&&) {}, go, {}), StorageError);
}

TEST(Executor, AJobOverItsTimeoutFails) {
  Case c = short_case(300);
  c.solver.t_end = 5.0;  // far longer than a second
  c.metrics.window = {0.25, 0.5};
  const std::atomic<bool> go{false};
  ListSource source({{job_hash(c), c, {}, false, false}});
  std::optional<JobResult> got;
  SerialExecutor().run(source, [&](JobResult&& r) { got = std::move(r); }, go, {1});
  ASSERT_TRUE(got);
  EXPECT_EQ(got->status, JobStatus::failed);
  EXPECT_NE(got->failure_reason.find("timeout"), std::string::npos) << got->failure_reason;
}

// The store: every call in order on one connection; a storage error stops the run, keeps
// what was stored, and fails every later call.
TEST(Store, StoresInOrderAndAStorageErrorStopsEverything) {
  test::TempDir dir;
  ResultsDb db(dir.file("r.db"), Access::create, engine_definitions());
  const long long study = db.put_study({"s", "", "study: s\n", "[]", "", "sha", {}, "{}"}, false);
  const auto list = tasks(3);
  std::vector<JobLink> links;
  for (size_t i = 0; i < list.size(); ++i) links.push_back({static_cast<long long>(i), list[i].id, "{}", {}});
  std::atomic<bool> stop{false};
  {
    Store store(db, current_provenance(1), stop);
    const auto states = store.link(study, links, "{}");
    ASSERT_EQ(states.size(), 3u);
    EXPECT_EQ(store.claim(list[0].id, states[0].version), ClaimOutcome::claimed);
    JobResult r;
    r.id = list[0].id;
    store.push(r);
    store.finish();
    EXPECT_EQ(store.counts().stored, 1);
    EXPECT_FALSE(store.error());
    EXPECT_FALSE(stop);
  }
  EXPECT_EQ(db.job_state(list[0].id)->status, JobStatus::done);
  EXPECT_EQ(db.running("s").size(), 0u);  // the claim went with the result
  {
    Store store(db, current_provenance(1), stop);
    EXPECT_EQ(store.claim(list[1].id, 0), ClaimOutcome::claimed);
    JobResult unlinked;
    unlinked.id = std::string(64, 'f');  // not in the database: the store refuses it
    store.push(unlinked);
    JobResult later;
    later.id = list[2].id;
    store.push(later);
    store.finish();
    EXPECT_TRUE(store.error());
    EXPECT_TRUE(stop);
    EXPECT_EQ(store.counts().lost, 2);
    EXPECT_THROW(store.claim(list[2].id, 0), StorageError);
  }
  EXPECT_EQ(db.job_state(list[2].id)->status, JobStatus::pending);
  EXPECT_EQ(db.running("s").size(), 0u);  // its claims were released on the way out
}

}  // namespace
}  // namespace cyclo
