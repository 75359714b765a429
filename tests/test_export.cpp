// cyclo export on real files: the view as CSV or JSON (header, NULL, round-trip numbers),
// a stored time series by a prefix of its job id, and bad input as exit 2.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "db/export.h"
#include "db/results.h"
#include "db/sqlite.h"
#include "engine/sha256.h"
#include "runner/commands.h"
#include "runner/errors.h"
#include "tests/command.h"
#include "tests/temp_dir.h"

namespace cyclo {
namespace {

namespace fs = std::filesystem;

using test::TempDir;

const double kThird = 1.0 / 3.0;
const double kTenth = 0.1 + 0.2;  // 0.30000000000000004

// Job ids of 64 characters: ab0..., ab1..., cd2...
std::string job_id(int i) {
  return fmt::format("{}{}{:061}", i < 2 ? "ab" : "cd", i, 0);
}

// Study "h-sens": three jobs sweeping profile.fd_step and solver.integrator, the first two
// finished (efficiency undefined), the third pending. Job ids are chosen so that the first
// two share the prefix "ab".
// A writer of two metrics only, so that the tables stay short.
const WriterDefinitions kTwoMetrics{
    {{"torque_out_p2p", 1, "Output torque, peak to peak", "N m", ""},
     {"efficiency", 1, "Efficiency", "", ""}},
    {},
    {"test", "none", "nothing"}};

std::string make_database(const TempDir& dir) {
  const std::string path = dir.file("r.db");
  ResultsDb db(path, Access::create, kTwoMetrics);
  StudyRecord s{"h-sens",
                "",
                "study: h-sens\n",
                "[]",
                "case\n",
                sha256_hex("h-sens"),
                {"profile.fd_step", "solver.integrator"},
                "{}"};
  std::vector<JobLink> jobs;
  for (int i = 0; i < 3; ++i)
    jobs.push_back({i,
                    job_id(i),
                    "{}",
                    {{"profile.fd_step", fmt::format("{}", 1e-3 * (i + 1))},
                     {"solver.integrator", "\"rk4\""}}});
  db.link_jobs(db.put_study(s, false), jobs, s.base_json);
  for (int i = 0; i < 2; ++i) {
    JobResult r;
    r.id = jobs[i].id;
    r.metrics = {{"torque_out_p2p", 1, i == 0 ? kThird : kTenth}, {"efficiency", 1, std::nullopt}};
    if (i == 0)
      r.every = 10, r.columns = {"t", "torque, out"}, r.rows = {0.0, kThird, 1e-5, kTenth};
    db.store(r, Provenance{}, Holder{});
  }
  return path;
}

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// `cyclo export ARGS` through its command function, as cli.cpp runs it.
int cyclo_export(std::vector<std::string> args) {
  CLI::App app;
  Action action;
  setup_export(*app.add_subcommand("export"), action);
  args.insert(args.begin(), "export");
  std::reverse(args.begin(), args.end());  // CLI11 takes the arguments last first
  app.parse(args);
  return action();
}

std::string error_of(const std::vector<std::string>& args) {
  try {
    cyclo_export(args);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

double parse(const std::string& text) {
  double x = 0;
  std::from_chars(text.data(), text.data() + text.size(), x);
  return x;
}

TEST(Export, CsvHasTheViewColumnsEmptyNullsAndRoundTripNumbers) {
  TempDir dir;
  ResultsDb db(make_database(dir), Access::read_only, kTwoMetrics);
  const std::string csv = export_study(db, "h-sens", TableFormat::csv);
  std::istringstream lines(csv);
  std::string header, first, second, third;
  std::getline(lines, header), std::getline(lines, first), std::getline(lines, second);
  std::getline(lines, third);
  EXPECT_EQ(header, "idx,job,status,profile_fd_step,solver_integrator,torque_out_p2p,efficiency,"
                    "stale_metrics");
  EXPECT_EQ(first, fmt::format("0,{},done,0.001,rk4,0.3333333333333333,,0", job_id(0)));
  EXPECT_EQ(second, fmt::format("1,{},done,0.002,rk4,0.30000000000000004,,0", job_id(1)));
  EXPECT_EQ(third, fmt::format("2,{},pending,0.003,rk4,,,0", job_id(2)));
  EXPECT_EQ(parse("0.30000000000000004"), kTenth);
}

TEST(Export, JsonIsAnArrayOfObjectsWithNulls) {
  TempDir dir;
  ResultsDb db(make_database(dir), Access::read_only, kTwoMetrics);
  const std::string json = export_study(db, "h-sens", TableFormat::json);
  // SQLite's JSON functions read it back as a user's tool would.
  auto q = db.connection().prepare(
      "SELECT json_valid(?1), json_array_length(?1), json_extract(?1, '$[0].torque_out_p2p'), "
      "json_type(?1, '$[0].efficiency'), json_extract(?1, '$[1].solver_integrator'), "
      "json_type(?1, '$[2].torque_out_p2p'), json_extract(?1, '$[2].idx')");
  q.bind(1, json);
  ASSERT_TRUE(q.step());
  EXPECT_EQ(q.integer(0), 1) << json;
  EXPECT_EQ(q.integer(1), 3);
  EXPECT_EQ(q.real(2), kThird);
  EXPECT_EQ(q.text(3), "null");
  EXPECT_EQ(q.text(4), "rk4");
  EXPECT_EQ(q.text(5), "null");
  EXPECT_EQ(q.integer(6), 2);
  EXPECT_NE(json.find("\"torque_out_p2p\": 0.30000000000000004"), std::string::npos) << json;
}

TEST(Export, TheCommandWritesTheFileAsked) {
  TempDir dir;
  const std::string db = make_database(dir);
  const std::string out = dir.file("h.json");
  EXPECT_EQ(cyclo_export({"--db", db, "--study", "h-sens", "--format", "json", "-o", out}),
            kExitOk);
  ResultsDb r(db, Access::read_only, kTwoMetrics);
  EXPECT_EQ(file_bytes(out), export_study(r, "h-sens", TableFormat::json));
}

TEST(Export, ATimeseriesByAUniquePrefixOfItsJob) {
  TempDir dir;
  const std::string db = make_database(dir);
  const std::string out = dir.file("series.csv");
  EXPECT_EQ(cyclo_export({"--db", db, "--timeseries", "ab0", "-o", out}), kExitOk);
  EXPECT_EQ(file_bytes(out),
            "t,\"torque, out\"\n0,0.3333333333333333\n1e-05,0.30000000000000004\n");

  EXPECT_NE(error_of({"--db", db, "--timeseries", "ab"}).find("ambiguous"), std::string::npos);
  EXPECT_NE(error_of({"--db", db, "--timeseries", "ff"}).find("no job id starts with 'ff'"),
            std::string::npos);
  EXPECT_NE(error_of({"--db", db, "--timeseries", job_id(1)}).find("no stored time series"),
            std::string::npos);
  EXPECT_THROW(cyclo_export({"--db", db, "--timeseries", "ab0", "--format", "json"}),
               CLI::ParseError);
}

TEST(Export, BadInputIsExit2AndLeavesFilesAlone) {
  TempDir dir;
  const std::string db = make_database(dir);
  EXPECT_NE(error_of({"--db", db, "--study", "nope"}).find("no study 'nope' (studies: h-sens)"),
            std::string::npos);
  EXPECT_NE(error_of({"--db", db}).find("give --study"), std::string::npos);
  EXPECT_NE(error_of({"--db", dir.file("missing.db"), "--study", "h-sens"})
                .find("missing.db: no such database file"),
            std::string::npos);
  const std::string text = dir.file("notes.txt");
  std::ofstream(text) << "precious notes\n";
  EXPECT_NE(error_of({"--db", text, "--study", "h-sens"}).find("not a SQLite database"),
            std::string::npos);
  EXPECT_EQ(file_bytes(text), "precious notes\n");
}

TEST(Export, AHostileStudyNameIsOnlyAName) {
  TempDir dir;
  const WriterDefinitions steps{{{"steps", 1, "Steps", "", ""}}, {}, {"test", "none", "nothing"}};
  ResultsDb db(dir.file("r.db"), Access::create, steps);
  const std::string name = "x\"; DROP TABLE jobs; --";
  db.link_jobs(db.put_study({name, "", "y", "[]", "c", "sha", {}, "{}"}, false), {{0, "id0", "{}", {}}}, "{}");
  EXPECT_EQ(export_study(db, name, TableFormat::csv),
            "idx,job,status,steps,stale_metrics\n0,id0,pending,,0\n");
  EXPECT_EQ(db.ids_with_prefix("%").size(), 0u);  // a prefix, not a LIKE pattern
  EXPECT_EQ(db.ids_with_prefix("id").size(), 1u);
}

TEST(Export, ADamagedTimeseriesIsExit2SayingSo) {
  TempDir dir;
  const std::string db = make_database(dir);
  for (const char* damage : {"columns_json = '[]'", "data = substr(data, 1, 12)"}) {
    {
      sql::Connection c(db, sql::Open::read_write);
      c.exec(std::string("UPDATE timeseries SET ") + damage);
    }
    const test::Output o = test::run_cyclo("export --db " + db + " --timeseries ab0");
    EXPECT_EQ(o.code, 2) << damage << ": " << o.out;
    EXPECT_NE(o.out.find("the stored time series of job " + job_id(0) + " is damaged"),
              std::string::npos)
        << o.out;
  }
}

// decode_series: the blob is whole rows of little-endian doubles under a JSON array of
// names that starts with t; every other shape is refused naming what is wrong.
TEST(Export, ASeriesDecodesOnlyInTheShapeTheWriterStores) {
  sql::Connection c(":memory:", sql::Open::create);
  const std::vector<double> rows = {0.0, kThird, -1e300, 1e-5, kTenth, 0.0};
  const std::string blob(reinterpret_cast<const char*>(rows.data()), rows.size() * sizeof(double));
  const Series s = decode_series(c, "j", R"(["t","torque_out","a,b"])", blob);
  EXPECT_EQ(s.columns, (std::vector<std::string>{"t", "torque_out", "a,b"}));
  EXPECT_EQ(s.values, rows);
  EXPECT_EQ(series_csv(s), "t,torque_out,\"a,b\"\n0,0.3333333333333333,-1e+300\n1e-05,0.30000000000000004,0\n");
  EXPECT_EQ(decode_series(c, "j", R"(["t"])", "").values.size(), 0u);  // no rows yet

  const std::vector<std::pair<std::string, std::string>> damaged = {
      {"[\"t\"", "its column names are not JSON"},
      {R"({"t": 1})", "its column names are not a JSON array"},
      {R"("t")", "its column names are not a JSON array"},
      {R"(["t", 2, "x"])", "its column names are not all strings"},
      {R"(["t", ["x"]])", "its column names are not all strings"},
      {"[]", "its first column is missing, expected t"},
      {R"(["torque_out","t","x"])", "its first column is \"torque_out\", expected t"},
      {R"(["t","x","y","z"])", "4 columns and 48 bytes of data, expected whole rows"},
  };
  for (const auto& [columns, message] : damaged) {
    try {
      decode_series(c, "j", columns, blob);
      ADD_FAILURE() << columns << " decoded";
    } catch (const sql::Error& e) {
      EXPECT_NE(std::string(e.what()).find(":memory:: the stored time series of job j is damaged: " + message),
                std::string::npos)
          << e.what();
    }
  }
  EXPECT_THROW(decode_series(c, "j", R"(["t","x"])", blob.substr(0, 40)), sql::Error);  // 2.5 rows
}

TEST(Export, AnOutputThatIsTheDatabaseIsRefused) {
  TempDir dir;
  const std::string db = make_database(dir);
  const std::string before = file_bytes(db);
  const std::string link = dir.file("link.db");
  fs::create_hard_link(db, link);
  for (const std::string& out : {db, link, db + "-wal", dir.file("./r.db-shm")}) {
    EXPECT_NE(error_of({"--db", db, "--study", "h-sens", "-o", out})
                  .find("the database being read: name another output file"),
              std::string::npos)
        << out;
  }
  const test::Output o = test::run_cyclo("export --db " + link + " --study h-sens -o " + db);
  EXPECT_EQ(o.code, 2) << o.out;
  EXPECT_EQ(file_bytes(db), before);
  ResultsDb r(db, Access::read_only, kTwoMetrics);
  EXPECT_EQ(r.study_names(), std::vector<std::string>{"h-sens"});
}

std::set<std::string> files_in(const std::string& dir) {
  std::set<std::string> names;
  for (const auto& f : fs::directory_iterator(dir)) names.insert(f.path().filename().string());
  return names;
}

TEST(Export, AFailedWriteIsAnErrorAndLeavesNoTemporaryFile) {
  TempDir dir;
  const std::string db = make_database(dir);
  const std::string cyclo = std::string(CYCLO_EXE) + " export --db " + db + " --study h-sens";
  test::Output o = test::run_shell(cyclo + " > /dev/full", dir.file("stderr.txt"));
  EXPECT_EQ(o.code, 2) << o.err;
  EXPECT_NE(o.err.find("standard output: cannot write: No space left on device"), std::string::npos)
      << o.err;

  const std::string sub = dir.file("sub");
  fs::create_directory(sub);
  std::ofstream(dir.file("out.csv.tmp")) << "the user's own file\n";
  const auto before = files_in(dir.file(""));
  for (const std::string& out : {sub, sub + "/", dir.file("missing/"), dir.file("missing/x.csv")}) {
    o = test::run_cyclo("export --db " + db + " --study h-sens -o " + out);
    EXPECT_EQ(o.code, 2) << o.out;
    EXPECT_NE(o.out.find(out + ": "), std::string::npos) << o.out;
  }
  EXPECT_NE(error_of({"--db", db, "--study", "h-sens", "-o", sub}).find("a directory, expected"),
            std::string::npos);
  EXPECT_EQ(files_in(dir.file("")), before);
  EXPECT_TRUE(fs::is_empty(sub));

  // A write that works leaves the result alone, and the user's out.csv.tmp as it was.
  EXPECT_EQ(cyclo_export({"--db", db, "--study", "h-sens", "-o", dir.file("out.csv")}), kExitOk);
  auto after = files_in(dir.file(""));
  after.erase("out.csv");
  EXPECT_EQ(after, before);
  EXPECT_EQ(file_bytes(dir.file("out.csv.tmp")), "the user's own file\n");
  EXPECT_TRUE(file_bytes(dir.file("out.csv")).starts_with("idx,job,status,"));
}

const std::string kPaperCase = std::string(CYCLO_SOURCE_DIR) + "/studies/cases/paper.yaml";
const std::string kSmallStudy = std::string(CYCLO_SOURCE_DIR) + "/studies/slurm_small.yaml";

// No command writes an output over a SQLite database (known by its header), nor over the
// -wal or -shm beside one; other files are written as before.
TEST(Export, NoCommandWritesOverADatabase) {
  TempDir dir;
  const std::string db = make_database(dir);
  const std::string before = file_bytes(db);
  const std::string victim = dir.file("victim.db");
  fs::copy_file(db, victim);
  struct Attempt {
    std::string args, named;
  } attempts[] = {
      {"profile " + kPaperCase + " -o " + victim, victim},
      {"slurm " + kSmallStudy + " --db " + victim + " -o " + victim, victim},
      {"export --db " + db + " --study h-sens -o " + victim, victim},
      {"profile " + kPaperCase + " -o " + victim + "-wal", victim},
      {"profile " + kPaperCase + " -o " + victim + "-shm", victim},
  };
  for (const auto& a : attempts) {
    const test::Output o = test::run_cyclo(a.args);
    EXPECT_EQ(o.code, 2) << a.args << ": " << o.out;
    EXPECT_NE(o.out.find(a.named + " is a SQLite database"), std::string::npos) << o.out;
    EXPECT_NE(o.out.find("cyclo never writes over one"), std::string::npos) << o.out;
  }
  EXPECT_EQ(file_bytes(victim), before);
  EXPECT_FALSE(fs::exists(victim + "-wal"));
  EXPECT_FALSE(fs::exists(victim + "-shm"));
  // Through a symlink too.
  fs::create_symlink(victim, dir.file("alias.csv"));
  EXPECT_EQ(test::run_cyclo("profile " + kPaperCase + " -o " + dir.file("alias.csv")).code, 2);
  EXPECT_EQ(file_bytes(victim), before);
  // A file that only looks alike, or is too short for the header, is written.
  for (const char* text : {"SQLite format 2", "SQLite format 3"}) {
    std::ofstream(dir.file("other.csv")) << text;
    EXPECT_EQ(test::run_cyclo("profile " + kPaperCase + " -o " + dir.file("other.csv")).code, 0);
    EXPECT_TRUE(file_bytes(dir.file("other.csv")).starts_with("i,t,x,y,"));
  }
}

// An existing output keeps what it is: a symlink stays a link (its target is written, a
// dangling one's created), a FIFO or a device is written in place, a file keeps its mode.
TEST(Export, AnOutputKeepsItsKindLinksAndMode) {
  TempDir dir;
  const std::string db = make_database(dir);
  const std::string cyclo = std::string(CYCLO_EXE) + " export --db " + db + " --study h-sens";
  fs::create_directory(dir.file("sub"));
  std::ofstream(dir.file("sub/real.csv")) << "old\n";
  fs::create_symlink("sub/real.csv", dir.file("link.csv"));
  fs::create_symlink("sub/new.csv", dir.file("dangling.csv"));
  for (const char* link : {"link.csv", "dangling.csv"}) {
    const test::Output o = test::run_shell(cyclo + " -o " + dir.file(link));
    EXPECT_EQ(o.code, 0) << o.out;
    EXPECT_TRUE(fs::is_symlink(dir.file(link))) << link;
  }
  EXPECT_TRUE(file_bytes(dir.file("sub/real.csv")).starts_with("idx,job,status,"));
  EXPECT_TRUE(file_bytes(dir.file("sub/new.csv")).starts_with("idx,job,status,"));
  EXPECT_EQ(files_in(dir.file("sub")), (std::set<std::string>{"real.csv", "new.csv"}));

  std::ofstream(dir.file("private.csv")) << "old\n";
  fs::permissions(dir.file("private.csv"), fs::perms::owner_read | fs::perms::owner_write);
  EXPECT_EQ(test::run_shell(cyclo + " -o " + dir.file("private.csv")).code, 0);
  EXPECT_EQ(fs::status(dir.file("private.csv")).permissions(),
            fs::perms::owner_read | fs::perms::owner_write);
  EXPECT_TRUE(file_bytes(dir.file("private.csv")).starts_with("idx,job,status,"));

  test::Output o = test::run_shell(cyclo + " -o /dev/null");
  EXPECT_EQ(o.code, 0) << o.out;
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  o = test::run_shell(cyclo + " -o /dev/stdout | cat");  // a pipe, through /proc/self/fd/1
  EXPECT_EQ(o.code, 0) << o.out;
  EXPECT_TRUE(o.out.starts_with("idx,job,status,")) << o.out;

  const std::string fifo = dir.file("fifo1");
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  o = test::run_shell("cat " + fifo + " > " + dir.file("got.csv") + " & " + cyclo + " -o " +
                      fifo + "; code=$?; wait; exit $code");
  EXPECT_EQ(o.code, 0) << o.out;
  EXPECT_TRUE(fs::is_fifo(fifo));
  EXPECT_TRUE(file_bytes(dir.file("got.csv")).starts_with("idx,job,status,"));
}

bool can_act_as_nobody() {
  return geteuid() == 0 && test::run_shell("runuser -u nobody -- true").code == 0;
}

// A database path that cannot be looked at (a directory on the way not searchable) is bad
// input, exit 2, for every command: never an uncaught exception (abort, exit 134).
TEST(Export, AnInaccessibleDatabasePathIsExit2) {
  if (!can_act_as_nobody()) GTEST_SKIP() << "needs root and runuser to act as the user nobody";
  TempDir dir;
  fs::permissions(dir.file(""), fs::perms::others_exec, fs::perm_options::add);
  const std::string priv = dir.file("priv");
  fs::create_directory(priv);
  fs::permissions(priv, fs::perms::owner_all);
  fs::copy_file(make_database(dir), priv + "/x.db");
  const std::string x = priv + "/x.db";
  const std::string nobody = "runuser -u nobody -- " + std::string(CYCLO_EXE) + " ";
  for (const std::string& args :
       {"status --db " + x, "slurm " + kSmallStudy + " --db " + x,
        "run --dry-run " + kSmallStudy + " --db " + x, "repro --db " + x,
        "repro --db " + x + " --against " + x}) {
    const test::Output o = test::run_shell(nobody + args);
    EXPECT_EQ(o.code, 2) << args << ": " << o.out;
    EXPECT_NE(o.out.find("cannot access " + x + ": Permission denied"), std::string::npos)
        << args << ": " << o.out;
  }
  // (export's --db is checked by CLI11 as an existing file, in words of its own.)
  EXPECT_EQ(test::run_shell(nobody + "export --db " + x + " --study h-sens").code, 2);
  const test::Output o = test::run_shell(nobody + "profile " + kPaperCase + " -o " + priv + "/p.csv");
  EXPECT_EQ(o.code, 2) << o.out;
  EXPECT_NE(o.out.find("Permission denied"), std::string::npos) << o.out;
}

// A database in a read-only directory is read through a file:// URI of its absolute path:
// a leading "//" or a name with '?', '#', '%', a space or non-ASCII bytes still names it.
TEST(Export, AReadOnlyDatabaseIsFoundByAnyPathSpelling) {
  const bool as_nobody = can_act_as_nobody();
  if (geteuid() == 0 && !as_nobody)
    GTEST_SKIP() << "root ignores a read-only directory; needs runuser to act as nobody";
  TempDir dir;
  fs::permissions(dir.file(""), fs::perms::others_exec, fs::perm_options::add);
  const std::string ro = dir.file("r o?#%25\xc3\xa9");
  fs::create_directory(ro);
  fs::copy_file(make_database(dir), ro + "/r.db");
  fs::permissions(ro, fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read |
                          fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
  const std::string cyclo =
      std::string(as_nobody ? "runuser -u nobody -- " : "") + CYCLO_EXE + " status --db ";
  for (const std::string& db : {"/" + ro + "/r.db", "/" + ro + "//./r.db", ro + "/../" +
                               fs::path(ro).filename().string() + "/r.db"}) {
    const test::Output o = test::run_shell(cyclo + test::shell_quote(db));
    EXPECT_EQ(o.code, 0) << db << ": " << o.out;
    EXPECT_NE(o.out.find("h-sens"), std::string::npos) << db << ": " << o.out;
  }
  EXPECT_EQ(files_in(ro), std::set<std::string>{"r.db"});
  fs::permissions(ro, fs::perms::owner_all, fs::perm_options::add);
}

}  // namespace
}  // namespace cyclo
