// The plan (runner/plan.h): decide() is the resume policy, a pure function of a job's stored
// state; Plan walks a study in batches against a real database in memory.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "db/results.h"
#include "runner/job.h"
#include "runner/plan.h"
#include "tests/temp_dir.h"

namespace cyclo {
namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kChannels = {"t", "torque_out", "torque_in", "force_ext_01"};

JobState result(const std::string& commit = "now") {
  JobState s;
  s.status = JobStatus::done;
  s.commit = commit;
  return s;
}

PlanOptions options(int every = 0, std::vector<std::string> channels = {}) {
  PlanOptions o;
  o.commit = "now";
  o.series = {every, std::move(channels)};
  return o;
}

TEST(Decide, ANewOrPendingJobRuns) {
  const Decision d = decide(JobState{}, options(), kChannels);
  EXPECT_EQ(d.action, Todo::run);
  EXPECT_FALSE(d.series);  // the study's own request
  EXPECT_FALSE(d.result || d.replaces_result || d.failed_before);
}

TEST(Decide, AStoredResultIsNotRunAgain) {
  const Decision d = decide(result(), options(), kChannels);
  EXPECT_EQ(d.action, Todo::skip);
  EXPECT_TRUE(d.result);
  EXPECT_FALSE(d.stale);
}

TEST(Decide, AFailureRunsAgainOnlyWhenAsked) {
  JobState failed;
  failed.status = JobStatus::failed;
  EXPECT_EQ(decide(failed, options(), kChannels).action, Todo::skip);
  EXPECT_TRUE(decide(failed, options(), kChannels).failed_before);
  PlanOptions retry = options();
  retry.retry_failed = true;
  EXPECT_EQ(decide(failed, retry, kChannels).action, Todo::run);
}

TEST(Decide, StaleResultsAreCountedAndRecomputedOnlyWhenAsked) {
  JobState older = result("then");
  JobState old_metrics = result();
  old_metrics.stale_metrics = true;
  for (const JobState& s : {older, old_metrics}) {
    const Decision d = decide(s, options(), kChannels);
    EXPECT_EQ(d.action, Todo::skip);
    EXPECT_TRUE(d.stale || d.stale_metrics);
    PlanOptions rerun = options();
    rerun.rerun_stale = true;
    const Decision r = decide(s, rerun, kChannels);
    EXPECT_EQ(r.action, Todo::run);
    EXPECT_TRUE(r.replaces_result);
  }
}

TEST(Decide, ASeriesIsServedByAFinerOneWithTheChannels) {
  JobState s = result();
  s.series_every = 10;
  s.series_columns = R"(["t","torque_out"])";
  EXPECT_EQ(decide(s, options(100, {"torque_out"}), kChannels).action, Todo::skip);
  EXPECT_EQ(decide(s, options(10, {"torque_out"}), kChannels).action, Todo::skip);
  // Coarser than asked, or without a channel asked for: run again for the series alone,
  // storing the finer sampling of the two with the channels of both.
  Decision d = decide(s, options(4, {"torque_in"}), kChannels);
  EXPECT_EQ(d.action, Todo::series_only);
  EXPECT_TRUE(d.series_missing);
  ASSERT_TRUE(d.series);
  EXPECT_EQ(d.series->every, 2);
  EXPECT_EQ(d.series->channels, (std::vector<std::string>{"torque_in", "torque_out"}));
  // A channel the job does not record (another sleeve count) is not missing.
  EXPECT_EQ(decide(s, options(10, {"torque_out", "force_ext_17"}), kChannels).action, Todo::skip);
  // Every channel asked for: the joined request is every channel too.
  d = decide(s, options(5), kChannels);
  EXPECT_EQ(d.action, Todo::series_only);
  EXPECT_TRUE(d.series->channels.empty());
}

TEST(Decide, ASeriesTooLargeToStoreIsNotTriedAgainUnlessAsked) {
  JobState s = result();
  s.series_refused = "too large";
  const Decision d = decide(s, options(1), kChannels);
  EXPECT_EQ(d.action, Todo::skip);
  EXPECT_TRUE(d.series_refused);
  PlanOptions retry = options(1);
  retry.retry_failed = true;
  EXPECT_EQ(decide(s, retry, kChannels).action, Todo::series_only);
}

// A study of six jobs walked in batches of four against a database in memory: linked
// there, the finished ones skipped, the others planned with the version of their state.
TEST(Plan, WalksInBatchesLinkingEveryJobAndPlanningThoseToRun) {
  test::TempDir dir;
  const fs::path src(CYCLO_SOURCE_DIR);
  fs::copy_file(src / "studies/cases/paper.yaml", dir.file("paper.yaml"));
  std::ofstream(dir.file("s.yaml"))
      << "study: s\ncase: paper.yaml\nsweep:\n  - grid: {contact.damping: [100, 200, 300], "
         "profile.points: [1000, 2000]}\n  - list: [{contact.damping: 100, profile.points: 1000}]\n";
  const Study study = load_study(dir.file("s.yaml"));
  auto db = ResultsDb::in_memory(engine_definitions());
  const long long id = db->put_study({"s", "", study.yaml_text, "[]", study.case_text,
                                      study.definition_sha256(), study.swept_names(), ""},
                                     false);
  Plan plan(study, options());
  int batches = 0;
  const Linker link = [&](const std::vector<JobLink>& links) {
    ++batches;
    return db->link_jobs(id, links, plan.base_json());
  };
  std::vector<PlannedJob> planned;
  while (plan.next(4, link, planned)) {
  }
  EXPECT_EQ(batches, 2);
  EXPECT_EQ(plan.counts().jobs, 6);
  EXPECT_EQ(plan.counts().repeats, 1);  // the list entry repeats the grid's first job
  ASSERT_EQ(planned.size(), 6u);
  for (size_t i = 0; i < planned.size(); ++i) {
    EXPECT_EQ(planned[i].index, static_cast<long long>(i));
    EXPECT_EQ(planned[i].id, job_hash(plan.job_case(planned[i])));  // the case made again
    EXPECT_EQ(planned[i].version, 0);
  }
  EXPECT_EQ(plan.job_case(planned[5]).contact.damping, 300);
  EXPECT_EQ(plan.job_case(planned[5]).profile.points, 2000);
  // One job finished: a second plan skips it and counts it.
  JobResult r;
  r.id = planned[2].id;
  db->store(r, current_provenance(1), Holder{});
  Plan again(study, options());
  std::vector<PlannedJob> rest;
  while (again.next(4, link, rest)) {
  }
  EXPECT_EQ(rest.size(), 5u);
  EXPECT_EQ(again.counts().already, 1);
  EXPECT_EQ(again.counts().to_run, 5);
  // A shard walks only its jobs.
  PlanOptions shard = options();
  shard.shard = 1, shard.shards = 2;
  Plan part(study, shard);
  std::vector<PlannedJob> odd;
  while (part.next(4, link, odd)) {
  }
  ASSERT_EQ(odd.size(), 3u);
  for (const PlannedJob& j : odd) EXPECT_EQ(j.index % 2, 1);
}

}  // namespace
}  // namespace cyclo
