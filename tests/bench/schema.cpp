// The results database at scale (schema 2): a study of 10^6 jobs, each stored through the
// real ResultsDb (link_jobs, store), then the figures of the README: bytes per job, the
// whole view read, the sqlite3 shell's dump of the view against the same dump of a flat
// table, the README's GROUP BY query 2; and the cyclo binary on a new 10^6-job study: the
// time to its first simulation (its first claim) and a dry run's time and peak memory.
//   bench_schema [JOBS] [DIRECTORY] [CYCLO] (CYCLO_BENCH_KEEP=1 keeps the database)
#include <fmt/format.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "db/results.h"
#include "db/sqlite.h"
#include "engine/metrics.h"
#include "engine/sha256.h"
#include "runner/job.h"

namespace {

using namespace cyclo;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

void remove_db(const std::string& path) {
  for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(path + suffix);
}

// The time of a shell command.
double timed(const std::string& command) {
  const auto t0 = Clock::now();
  if (std::system(command.c_str()) != 0) std::printf("  (failed: %s)\n", command.c_str());
  return since(t0);
}

// CPU time of this process [s]: on a shared machine the wall time varies with the load, the
// CPU time much less (both are printed).
double cpu_seconds() {
  rusage use{};
  getrusage(RUSAGE_SELF, &use);
  return static_cast<double>(use.ru_utime.tv_sec + use.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(use.ru_utime.tv_usec + use.ru_stime.tv_usec);
}

}  // namespace

int main(int argc, char** argv) {
  const long long n = argc > 1 ? std::atoll(argv[1]) : 1'000'000;
  const fs::path dir = argc > 2 ? argv[2] : fs::temp_directory_path();
  const std::string cyclo = argc > 3 ? argv[3] : "";
  const std::string path = (dir / "cyclo-bench-schema.db").string();
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // lines reach the output before a fork
  remove_db(path);

  // ---- a study of n jobs, linked and stored through ResultsDb -------------------------
  const std::string base = "{\"contact\":{\"damping\":300},\"profile\":{\"points\":4000}}";
  auto t0 = Clock::now();
  double link_s = 0, store_s = 0;
  {
    ResultsDb db(path, Access::create, engine_definitions());
    const long long study = db.put_study(
        {"big", "", "study: big\n", "[]", "", "sha", {"contact.damping", "profile.points"}, base},
        false);
    const Provenance p = current_provenance(1);
    const Holder holder{"bench", 1};
    constexpr long long kBatch = 10'000;
    for (long long first = 0; first < n; first += kBatch) {
      std::vector<JobLink> links;
      for (long long i = first; i < std::min(n, first + kBatch); ++i) {
        const double damping = 100 + static_cast<double>(i % 1000) * 0.9;
        const long long points = 1000 + i / 1000;
        const std::string diff = fmt::format(
            "{{\"contact\":{{\"damping\":{}}},\"profile\":{{\"points\":{}}}}}", damping, points);
        links.push_back({i, sha256_hex(diff), diff,
                         {{"contact.damping", fmt::format("{}", damping)},
                          {"profile.points", std::to_string(points)}}});
      }
      auto t = Clock::now();
      db.link_jobs(study, links, base);
      link_s += since(t);
      // Their results, each through store(), in one outer transaction per batch (each store
      // is then a savepoint of it: the same rows, without a commit per job).
      t = Clock::now();
      sql::Transaction batch(db.connection());
      for (const JobLink& l : links) {
        JobResult r;
        r.id = l.id;
        r.end_time = 0.5;
        r.started = "2026-12-17T10:00:00Z", r.finished = "2026-12-17T10:00:01Z";
        r.wall_time = 0.6;
        r.thread = 1;
        r.series_fingerprint = l.id.substr(0, 32);
        int k = 0;
        for (const MetricDefinition& d : metric_table())
          r.metrics.push_back({std::string(d.name), d.version,
                               static_cast<double>(l.index) * 1e-3 + 0.1 * k++});
        db.store(r, p, holder);
      }
      batch.commit();
      store_s += since(t);
    }
    db.connection().exec("PRAGMA wal_checkpoint(TRUNCATE)");
  }
  const double bytes = static_cast<double>(fs::file_size(path));
  std::printf("%lld jobs of one study (%zu metrics, 2 swept keys, no series): linked in %.1f s, "
              "stored in %.1f s (%.0f us a job)\n",
              n, metric_table().size(), link_s, store_s, 1e6 * store_s / static_cast<double>(n));
  std::printf("file: %.0f MB, %.0f bytes per job (target <= 1500)\n", bytes / 1e6,
              bytes / static_cast<double>(n));

  // ---- reading ------------------------------------------------------------------------
  {
    sql::Connection c(path, sql::Open::read_only);
    std::string sums = "count(*)";
    {
      auto q = c.prepare("SELECT * FROM v_big LIMIT 0");
      for (int i = 0; i < q.columns(); ++i)
        if (q.column_name(i) != "job" && q.column_name(i) != "status")
          sums += fmt::format(", sum({})", sql::quote_identifier(q.column_name(i)));
    }
    for (int round = 0; round < 2; ++round) {  // the second with a warm cache
      t0 = Clock::now();
      const double cpu0 = cpu_seconds();
      auto q = c.prepare("SELECT " + sums + " FROM v_big");
      q.step();
      std::printf("round %d: the whole view (count and sum of every column): %.2f s, CPU "
                  "%.2f s (target <= 5)\n",
                  round + 1, since(t0), cpu_seconds() - cpu0);
    }
    for (int round = 0; round < 2; ++round) {
      t0 = Clock::now();
      const double cpu0 = cpu_seconds();
      auto q = c.prepare(
          "SELECT profile_points AS N, avg(torque_out_p2p) AS ripple_p2p, avg(torque_out_std) "
          "AS ripple_std, count(*) AS jobs FROM v_big WHERE status = 'done' GROUP BY N ORDER "
          "BY N");
      long long groups = 0;
      while (q.step()) ++groups;
      std::printf("round %d: README query 2 (GROUP BY N, %lld groups): %.2f s, CPU %.2f s "
                  "(target <= 1)\n",
                  round + 1, groups, since(t0), cpu_seconds() - cpu0);
    }
  }
  const std::string flat = (dir / "cyclo-bench-flat.db").string();
  remove_db(flat);
  std::system(fmt::format("sqlite3 {} \"ATTACH '{}' AS b; CREATE TABLE flat AS SELECT * FROM "
                          "b.v_big\"",
                          flat, path)
                  .c_str());
  const double view_dump = timed(fmt::format(
      "sqlite3 -csv {} 'SELECT * FROM v_big' > /dev/null", path));
  const double flat_dump = timed(fmt::format(
      "sqlite3 -csv {} 'SELECT * FROM flat' > /dev/null", flat));
  std::printf("sqlite3 shell dump of the view: %.1f s, of the same rows in one flat table: "
              "%.1f s: %.2fx (target <= 1.5)\n",
              view_dump, flat_dump, view_dump / flat_dump);
  remove_db(flat);

  // ---- the binary on a new study of 10^6 jobs ------------------------------------------
  if (!cyclo.empty()) {
    const std::string study = (dir / "cyclo-bench-big.yaml").string();
    const std::string cases = fs::absolute(fs::path(CYCLO_SOURCE_DIR) / "studies/cases/paper.yaml");
    std::ofstream(study) << "study: big\ncase: " << cases
                         << "\nsweep:\n  - grid: {contact.damping: {linspace: [100, 1000, "
                            "1000]}, profile.points: {range: [1000, 2000, 1]}}\n";
    const std::string fresh = (dir / "cyclo-bench-new.db").string();
    remove_db(fresh);
    // Dry run: time and the peak memory of the child.
    t0 = Clock::now();
    const pid_t dry = fork();
    if (dry == 0) {
      freopen("/dev/null", "w", stdout);
      execl(cyclo.c_str(), "cyclo", "run", study.c_str(), "--dry-run", "--db", fresh.c_str(),
            static_cast<char*>(nullptr));
      _exit(127);
    }
    int status = 0;
    rusage use{};
    wait4(dry, &status, 0, &use);
    std::printf("cyclo run --dry-run of a new 10^6-job study: %.1f s, CPU %.1f s (target <= 5), "
                "peak memory %.0f MB (target <= 500)\n",
                since(t0),
                static_cast<double>(use.ru_utime.tv_sec + use.ru_stime.tv_sec) +
                    1e-6 * static_cast<double>(use.ru_utime.tv_usec + use.ru_stime.tv_usec),
                static_cast<double>(use.ru_maxrss) / 1024);
    // A real run: the time until its first claim (taken as a job is dispatched).
    t0 = Clock::now();
    const pid_t run = fork();
    if (run == 0) {
      freopen("/dev/null", "w", stdout);
      freopen("/dev/null", "w", stderr);
      execl(cyclo.c_str(), "cyclo", "run", study.c_str(), "--db", fresh.c_str(), "-j", "1",
            static_cast<char*>(nullptr));
      _exit(127);
    }
    double first = -1;
    while (since(t0) < 120) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      try {
        if (!fs::exists(fresh)) continue;
        sql::Connection c(fresh, sql::Open::read_only);
        auto q = c.prepare("SELECT count(*) FROM claims");
        if (q.step() && q.integer(0) > 0) {
          first = since(t0);
          break;
        }
      } catch (const sql::Error&) {
      }
    }
    std::printf("cyclo run of a new 10^6-job study: its first simulation after %.2f s "
                "(target <= 5)\n",
                first);
    // Let it link the whole study (the planner runs beside the first jobs), then stop it.
    std::this_thread::sleep_for(std::chrono::seconds(20));
    {
      sql::Connection c(fresh, sql::Open::read_only);
      auto q = c.prepare("SELECT count(*) FROM study_jobs");
      q.step();
      std::printf("  %lld jobs linked 20 s after it started\n", q.integer(0));
    }
    kill(run, SIGINT);
    waitpid(run, &status, 0);
    remove_db(fresh);
    fs::remove(study);
  }
  if (!std::getenv("CYCLO_BENCH_KEEP")) remove_db(path);
}
