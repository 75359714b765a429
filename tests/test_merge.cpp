// cyclo merge on real files: idempotence, the union of shards, which state of a job wins,
// and refusals that leave the output exactly as it was.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "db/merge.h"
#include "db/results.h"
#include "db/sqlite.h"
#include "engine/sha256.h"
#include "runner/commands.h"
#include "runner/errors.h"
#include "tests/temp_dir.h"

namespace cyclo {
namespace {

namespace fs = std::filesystem;

using test::TempDir;

// A writer of two metrics only, so that the tables stay short.
const WriterDefinitions kTwo{{{"torque_out_p2p", 1, "Output torque, peak to peak", "N m", ""},
                              {"efficiency", 1, "Efficiency", "", ""}},
                             {},
                             {"test-sha", "SHA-256", "test rows"}};

StudyRecord make_study(const std::string& name, const std::string& yaml = "sweep: h\n") {
  return {name, "", yaml, "[]", "case\n", sha256_hex(yaml), {"profile.fd_step"}, "{}"};
}

JobLink make_job(long long index) {
  const std::string json = fmt::format("{{\"fd_step\":{}}}", index + 1);
  return {index, sha256_hex(json), json, {{"profile.fd_step", fmt::format("{}", index + 1)}}};
}

JobResult result(const JobLink& j, JobStatus status, double p2p) {
  JobResult r;
  r.id = j.id;
  r.status = status;
  r.failure_reason = status == JobStatus::done ? "" : "it went wrong";
  r.started = "2026-01-01T00:00:00Z", r.finished = "2026-01-01T00:00:02Z";
  r.host = "node-1";
  if (status == JobStatus::failed) return r;
  r.series_fingerprint = sha256_hex(fmt::format("{}", p2p));
  r.metrics = {{"torque_out_p2p", 1, p2p}, {"efficiency", 1, std::nullopt}};
  r.every = 10, r.columns = {"t", "torque_out"}, r.rows = {0.0, p2p, 0.1, -p2p};
  return r;
}

Provenance provenance(const std::string& commit) {
  Provenance p;
  p.version = "0.1.0", p.commit = commit, p.host = "node-1";
  return p;
}

// A shard database: the study, the links of `indices`, and results for some of them.
void make_shard(const std::string& path, const StudyRecord& study, std::vector<long long> indices,
                const std::vector<JobResult>& results, const std::string& commit = "abc1234") {
  ResultsDb db(path, Access::create, kTwo);
  std::vector<JobLink> jobs;
  for (long long i : indices) jobs.push_back(make_job(i));
  db.link_jobs(db.put_study(study, false), jobs, study.base_json);
  for (const auto& r : results) db.store(r, provenance(commit), Holder{});
}

// Every row of every table and the schema, as text: equal dumps = equal content.
std::string dump(const std::string& path) {
  sql::Connection c(path, sql::Open::read_only);
  std::string out;
  for (const char* table :
       {"studies", "jobs", "provenance", "study_jobs", "timeseries", "metric_definitions",
        "metric_sets", "cases", "series_fingerprints"}) {
    auto q = c.prepare(fmt::format("SELECT * FROM {} ORDER BY 1, 2", table));
    out += fmt::format("[{}]\n", table);
    while (q.step()) {
      for (int i = 0; i < q.columns(); ++i)
        out += q.type(i) == SQLITE_FLOAT ? fmt::format("{}|", q.real(i)) : q.text(i) + "|";
      out += "\n";
    }
  }
  auto q = c.prepare("SELECT name, sql FROM sqlite_schema ORDER BY name");
  while (q.step()) out += q.text(0) + ": " + q.text(1) + "\n";
  return out;
}

long long scalar(const std::string& path, const std::string& query) {
  sql::Connection c(path, sql::Open::read_only);
  auto q = c.prepare(query);
  EXPECT_TRUE(q.step()) << query;
  return q.integer(0);
}

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// `cyclo merge ARGS` through its command function, as cli.cpp runs it.
int cyclo_merge(std::vector<std::string> args) {
  CLI::App app;
  Action action;
  setup_merge(*app.add_subcommand("merge"), action);
  args.insert(args.begin(), "merge");
  std::reverse(args.begin(), args.end());  // CLI11 takes the arguments last first
  app.parse(args);
  return action();
}

TEST(Merge, TheSameShardTwiceChangesNothing) {
  TempDir dir;
  const auto s = make_study("s");
  make_shard(
      dir.file("a.db"), s, {0, 1, 2, 3},
      {result(make_job(0), JobStatus::done, 1.5), result(make_job(1), JobStatus::failed, 0)});
  const std::string out = dir.file("out.db");
  MergeSummary first = merge_databases(out, {dir.file("a.db")}, Prefer::none, kTwo);
  ASSERT_TRUE(first.refusals.empty());
  EXPECT_EQ(first.studies_added, 1);
  EXPECT_EQ(first.jobs_added, 4);
  const std::string once = dump(out);
  MergeSummary second = merge_databases(out, {dir.file("a.db"), dir.file("a.db")}, Prefer::none, kTwo);
  ASSERT_TRUE(second.refusals.empty());
  EXPECT_EQ(second.studies_added, 0);
  EXPECT_EQ(second.jobs_added + second.jobs_replaced, 0);
  EXPECT_EQ(second.jobs_kept, 4);
  EXPECT_EQ(dump(out), once);
}

TEST(Merge, ShardsUnionWhetherTheyLinkTheirJobsOrAll) {
  TempDir dir;
  const auto s = make_study("s");
  // Shard 0 links only its own jobs; shard 1 links all, the others pending.
  make_shard(
      dir.file("s0.db"), s, {0, 2},
      {result(make_job(0), JobStatus::done, 1.0), result(make_job(2), JobStatus::done, 3.0)});
  make_shard(
      dir.file("s1.db"), s, {0, 1, 2, 3},
      {result(make_job(1), JobStatus::done, 2.0), result(make_job(3), JobStatus::diverged, 4.0)});
  for (const auto& order : {std::vector{"s0.db", "s1.db"}, std::vector{"s1.db", "s0.db"}}) {
    const std::string out = dir.file(fmt::format("out-{}", order[0]));
    ASSERT_TRUE(merge_databases(out, {dir.file(order[0]), dir.file(order[1])}, Prefer::none, kTwo)
                    .refusals.empty());
    EXPECT_EQ(scalar(out, "SELECT count(*) FROM v_s WHERE status IN ('done', 'diverged')"), 4);
    EXPECT_EQ(scalar(out, "SELECT sum(torque_out_p2p) FROM v_s"), 10);
    EXPECT_EQ(scalar(out, "SELECT count(*) FROM timeseries"), 4);
    EXPECT_EQ(scalar(out, "SELECT count(*) FROM pragma_foreign_key_check"), 0);
  }
}

TEST(Merge, AResultBeatsAFailureWhichBeatsPending) {
  TempDir dir;
  const auto s = make_study("s");
  make_shard(dir.file("failed.db"), s, {0, 1}, {result(make_job(0), JobStatus::failed, 0)});
  make_shard(dir.file("done.db"), s, {0, 1}, {result(make_job(0), JobStatus::done, 7.0)});
  make_shard(dir.file("pending.db"), s, {0, 1}, {});
  make_shard(dir.file("failed1.db"), s, {0, 1}, {result(make_job(1), JobStatus::failed, 0)});
  for (const auto& order : {std::vector{"failed.db", "done.db", "pending.db", "failed1.db"},
                            std::vector{"failed1.db", "pending.db", "done.db", "failed.db"}}) {
    const std::string out = dir.file(fmt::format("out-{}", order[0]));
    std::vector<std::string> inputs;
    for (const char* name : order) inputs.push_back(dir.file(name));
    ASSERT_TRUE(merge_databases(out, inputs, Prefer::none, kTwo).refusals.empty());
    EXPECT_EQ(scalar(out,
                     "SELECT count(*) FROM v_s WHERE idx = 0 AND status = 'done' AND "
                     "torque_out_p2p = 7"),
              1);
    EXPECT_EQ(scalar(out, "SELECT count(*) FROM v_s WHERE idx = 1 AND status = 'failed'"), 1);
    EXPECT_EQ(scalar(out, "SELECT count(*) FROM jobs WHERE metric_set IS NOT NULL"), 1);
  }
}

TEST(Merge, DifferentResultsAreRefusedUnlessPreferSaysWhich) {
  TempDir dir;
  const auto s = make_study("s");
  make_shard(dir.file("a.db"), s, {0}, {result(make_job(0), JobStatus::done, 1.0)});
  make_shard(dir.file("b.db"), s, {0}, {result(make_job(0), JobStatus::done, 1.25)}, "def5678");
  const std::string out = dir.file("out.db");
  ASSERT_TRUE(merge_databases(out, {dir.file("a.db")}, Prefer::none, kTwo).refusals.empty());
  const std::string before = dump(out);

  const MergeSummary refused = merge_databases(out, {dir.file("b.db")}, Prefer::none, kTwo);
  ASSERT_EQ(refused.refusals.size(), 1u);
  EXPECT_NE(refused.refusals[0].find("different results"), std::string::npos);
  EXPECT_NE(refused.refusals[0].find("--prefer"), std::string::npos);
  EXPECT_EQ(dump(out), before);

  ASSERT_TRUE(merge_databases(out, {dir.file("b.db")}, Prefer::existing, kTwo).refusals.empty());
  EXPECT_EQ(dump(out), before);
  ASSERT_TRUE(merge_databases(out, {dir.file("b.db")}, Prefer::incoming, kTwo).refusals.empty());
  EXPECT_EQ(scalar(out, "SELECT torque_out_p2p * 4 FROM v_s"), 5);
  EXPECT_EQ(scalar(out,
                   "SELECT count(*) FROM jobs j JOIN provenance p ON p.id = "
                   "j.provenance WHERE p.git_commit = 'def5678'"),
            1);
}

TEST(Merge, ADifferentStudyDefinitionIsRefusedWithNothingWritten) {
  TempDir dir;
  make_shard(dir.file("a.db"), make_study("s"), {0}, {result(make_job(0), JobStatus::done, 1.0)});
  make_shard(dir.file("other.db"), make_study("t"), {5}, {});
  make_shard(dir.file("changed.db"), make_study("s", "sweep: other\n"), {0}, {});
  const std::string out = dir.file("out.db");
  ASSERT_TRUE(merge_databases(out, {dir.file("a.db")}, Prefer::none, kTwo).refusals.empty());
  const std::string before = file_bytes(out);

  const MergeSummary s =
      merge_databases(out, {dir.file("other.db"), dir.file("changed.db")}, Prefer::incoming, kTwo);
  ASSERT_EQ(s.refusals.size(), 1u);
  EXPECT_NE(s.refusals[0].find("study 's' is defined differently"), std::string::npos)
      << s.refusals[0];
  EXPECT_EQ(file_bytes(out), before);
  EXPECT_EQ(scalar(out, "SELECT count(*) FROM studies"), 1);

  // A new output is not left behind either.
  const std::string fresh = dir.file("fresh.db");
  EXPECT_FALSE(merge_databases(fresh, {dir.file("a.db"), dir.file("changed.db")}, Prefer::none, kTwo)
                   .refusals.empty());
  EXPECT_FALSE(fs::exists(fresh));
  // Nor its temporary: a refused merge never made (nor removed) a file of that name, so a
  // database another process creates there meanwhile is safe.
  for (const auto& f : fs::directory_iterator(dir.file("")))
    EXPECT_FALSE(f.path().filename().string().starts_with(".cyclo-merge-")) << f.path();
}

TEST(Merge, DifferentStudiesAndSharedJobsCombine) {
  TempDir dir;
  make_shard(dir.file("a.db"), make_study("s"), {0, 1},
             {result(make_job(0), JobStatus::done, 1.0)});
  make_shard(dir.file("b.db"), make_study("t-2", "sweep: t\n"), {0, 1, 2},
             {result(make_job(2), JobStatus::done, 3.0)});
  const std::string out = dir.file("out.db");
  const MergeSummary s = merge_databases(out, {dir.file("a.db"), dir.file("b.db")}, Prefer::none, kTwo);
  ASSERT_TRUE(s.refusals.empty());
  EXPECT_EQ(s.studies_added, 2);
  EXPECT_EQ(s.jobs_added, 3);
  EXPECT_EQ(scalar(out, "SELECT count(*) FROM v_s WHERE status = 'done'"), 1);
  EXPECT_EQ(scalar(out, "SELECT count(*) FROM \"v_t-2\" WHERE status = 'done'"), 2);
  EXPECT_EQ(scalar(out, "SELECT count(*) FROM jobs"), 3);
}

TEST(Merge, TheCommandRefusesWithExit2AndNothingWritten) {
  TempDir dir;
  make_shard(dir.file("a.db"), make_study("s"), {0}, {result(make_job(0), JobStatus::done, 1.0)});
  make_shard(dir.file("b.db"), make_study("s"), {0}, {result(make_job(0), JobStatus::done, 2.0)});
  const std::string out = dir.file("out.db");
  EXPECT_EQ(cyclo_merge({out, dir.file("a.db")}), kExitOk);
  const std::string before = file_bytes(out);
  try {
    cyclo_merge({out, dir.file("b.db")});
    FAIL() << "merged different results";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("nothing written"), std::string::npos) << e.what();
  }
  EXPECT_EQ(file_bytes(out), before);
  EXPECT_EQ(cyclo_merge({out, dir.file("b.db"), "--prefer", "incoming"}), kExitOk);
  EXPECT_THROW(cyclo_merge({out, dir.file("b.db"), "--prefer", "newest"}), CLI::ParseError);

  const std::string text = dir.file("notes.txt");
  std::ofstream(text) << "precious notes\n";
  EXPECT_THROW(cyclo_merge({out, text}), InputError);
  EXPECT_THROW(cyclo_merge({text, dir.file("a.db")}), InputError);
  EXPECT_EQ(file_bytes(text), "precious notes\n");
  EXPECT_THROW(cyclo_merge({out, out}), InputError);
}

}  // namespace
}  // namespace cyclo
