#include "db/results.h"

#include <fmt/format.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/statfs.h>
#include <unistd.h>

#include <algorithm>
#include <cassert>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>
#include <unordered_map>

#include "db/json.h"
#include "db/schema.h"
#include "db/sqlite.h"
#include "engine/sha256.h"

namespace cyclo {

namespace {

constexpr const char* kStatusNames[] = {"pending", "done", "diverged", "failed"};

JobStatus parse_status(const std::string& name) {
  for (size_t i = 0; i < std::size(kStatusNames); ++i)
    if (name == kStatusNames[i]) return static_cast<JobStatus>(i);
  throw sql::Error("unknown job status '" + name + "' in the database");
}

double unix_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string utc_text() {
  std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// A process of this host exists (a zombie, killed but not yet reaped, does not count).
bool process_exists(long long pid) {
  if (pid <= 0) return false;
  if (kill(static_cast<pid_t>(pid), 0) != 0 && errno != EPERM) return false;
  std::ifstream stat(fmt::format("/proc/{}/stat", pid));
  std::string text;
  std::getline(stat, text);
  const size_t close = text.rfind(')');
  return close == std::string::npos || close + 2 >= text.size() || text[close + 2] != 'Z';
}

// A JSON number as a SQL number, exactly (SQLite's own parser may miss by an ulp).
void bind_json_number(sql::Statement& q, int i, std::string_view json) {
  const char* end = json.data() + json.size();
  long long n = 0;
  if (auto r = std::from_chars(json.data(), end, n); r.ec == std::errc() && r.ptr == end) {
    q.bind(i, n);
    return;
  }
  double x = 0;
  if (auto r = std::from_chars(json.data(), end, x); r.ec == std::errc() && r.ptr == end) {
    q.bind(i, x);
    return;
  }
  q.bind_null(i);
}

std::string provenance_fingerprint(const Provenance& p) {
  Sha256 h;
  for (const std::string* s : {&p.version, &p.commit, &p.compiler, &p.flags, &p.build_type,
                               &p.eigen, &p.sqlite, &p.yaml_cpp, &p.host})
    h.update(fmt::format("{}:{};", s->size(), *s));
  h.update(fmt::format("{};{}", p.dirty, p.threads));
  return h.hex().substr(0, 16);
}

// File systems on which SQLite's locks are not reliable (statfs f_type).
bool network_filesystem(const std::string& path) {
  struct statfs fs {};
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  if (statfs(dir.empty() ? "." : dir.c_str(), &fs) != 0) return false;
  switch (static_cast<unsigned long>(fs.f_type)) {
    case 0x6969:      // NFS
    case 0x517B:      // SMB
    case 0xFF534D42:  // CIFS
    case 0xFE534D42:  // SMB2
    case 0x5346414F:  // AFS
    case 0x00C36400:  // Ceph
    case 0x0BD00BD0:  // Lustre
    case 0x47504653:  // GPFS
    case 0x01021997:  // 9p
    case 0x65735546:  // FUSE (sshfs and others)
      return true;
    default:
      return false;
  }
}

// The first bytes of every SQLite database file.
bool looks_like_sqlite(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char head[16] = {};
  in.read(head, sizeof head);
  return in.gcount() == sizeof head && std::memcmp(head, "SQLite format 3", 16) == 0;
}

long long file_size(const std::string& path) {
  std::error_code ec;
  const auto n = std::filesystem::file_size(path, ec);
  return ec ? 0 : static_cast<long long>(n);
}

}  // namespace

const char* status_name(JobStatus s) { return kStatusNames[static_cast<size_t>(s)]; }
bool is_result(JobStatus s) { return s == JobStatus::done || s == JobStatus::diverged; }

std::string study_view_name(const std::string& study) { return "v_" + study; }

std::string boundary_view_name(const std::string& study) { return "b_" + study; }

std::string parameter_column(const std::string& key) {
  std::string column = key;
  std::replace(column.begin(), column.end(), '.', '_');
  return column;
}

// ---- the connection and what it knows of the schema --------------------------------------

struct ResultsDb::Impl {
  Impl(const std::string& file, sql::Open mode) : path(file), db(file, mode) {}
  std::string path;  // the file named by the user (also of an in-memory copy)
  sql::Connection db;
  Schema schema{db};
  Holder self;
  std::optional<sql::Statement> state_q, states_q, insert_job_q, link_get_q;
  std::map<size_t, sql::Statement> link_qs;  // by the number of swept values
  std::unordered_map<std::string, long long> provenance_ids;  // by fingerprint
  std::string base_json;                                      // of base_id
  long long base_id = -1;

  JobState read_state(sql::Statement& q, int c) {
    JobState s;
    s.status = parse_status(q.text(c));
    s.commit = q.text(c + 1);
    s.stale_metrics = is_result(s.status) && (q.is_null(c + 2) || q.integer(c + 2) != schema.metric_set());
    if (!q.is_null(c + 3)) {
      s.series_every = static_cast<int>(q.integer(c + 3));
      s.series_columns = q.text(c + 4);
    }
    s.series_refused = q.text(c + 5);
    s.version = q.integer(c + 6);
    return s;
  }
  static constexpr const char* kStateColumns =
      "j.status, p.git_commit, j.metric_set, t.every, t.columns_json, j.series_refused, "
      "j.revision";
  sql::Statement& state_query() {
    if (!state_q)
      state_q.emplace(db.prepare(fmt::format(
          "SELECT j.id, {} FROM jobs j LEFT JOIN provenance p ON p.id = j.provenance "
          "LEFT JOIN timeseries t ON t.job = j.id WHERE j.hash = ?",
          kStateColumns)));
    return *state_q;
  }
  sql::Statement& states_query() {  // of a JSON array of job ids
    if (!states_q)
      states_q.emplace(db.prepare(fmt::format(
          "SELECT j.hash, j.id, {} FROM json_each(?) v JOIN jobs j ON j.hash = v.value "
          "LEFT JOIN provenance p ON p.id = j.provenance LEFT JOIN timeseries t ON t.job = j.id",
          kStateColumns)));
    return *states_q;
  }

  long long case_id(const std::string& json) {
    if (json == base_json && base_id >= 0) return base_id;
    db.prepare("INSERT OR IGNORE INTO cases (case_json) VALUES (?)").bind(1, json).run();
    auto q = db.prepare("SELECT id FROM cases WHERE case_json = ?");
    q.bind(1, json).step();
    base_json = json;
    return base_id = q.integer(0);
  }

  long long provenance_id(const Provenance& p) {
    const std::string fp = provenance_fingerprint(p);
    auto it = provenance_ids.find(fp);
    if (it != provenance_ids.end()) return it->second;
    auto insert = db.prepare(
        "INSERT OR IGNORE INTO provenance (fingerprint, version, git_commit, git_dirty, compiler, "
        "flags, build_type, eigen, sqlite, yaml_cpp, host, threads) VALUES (?, ?, ?, ?, ?, ?, ?, "
        "?, ?, ?, ?, ?)");
    insert.bind(1, fp).bind(2, p.version).bind(3, p.commit).bind(4, p.dirty ? 1 : 0);
    insert.bind(5, p.compiler).bind(6, p.flags).bind(7, p.build_type).bind(8, p.eigen);
    insert.bind(9, p.sqlite).bind(10, p.yaml_cpp).bind(11, p.host).bind(12, p.threads).run();
    auto q = db.prepare("SELECT id FROM provenance WHERE fingerprint = ?");
    q.bind(1, fp).step();
    return provenance_ids[fp] = q.integer(0);
  }

  // A study's link at `idx` to `job` with its swept values (JSON texts, in the order of the
  // study's swept keys): a number binds exactly, any other value through SQLite ("rk4" ->
  // rk4, null -> NULL).
  void write_link(long long study, long long idx, long long job,
                  const std::vector<std::string>& values) {
    schema.ensure_swept_columns(values.size());
    auto it = link_qs.find(values.size());
    if (it == link_qs.end()) {
      std::string columns = "study, idx, job", marks = "?1, ?2, ?3", update = "job = excluded.job";
      for (size_t k = 0; k < values.size(); ++k) {
        columns += fmt::format(", p{}", k);
        marks += fmt::format(", coalesce(?{}, json_extract(?{}, '$'))", 4 + 2 * k, 5 + 2 * k);
        update += fmt::format(", p{0} = excluded.p{0}", k);
      }
      it = link_qs
               .emplace(values.size(),
                        db.prepare(fmt::format("INSERT INTO study_jobs ({}) VALUES ({}) ON "
                                               "CONFLICT (study, idx) DO UPDATE SET {}",
                                               columns, marks, update)))
               .first;
    }
    sql::Statement& q = it->second;
    q.bind(1, study).bind(2, idx).bind(3, job);
    for (size_t k = 0; k < values.size(); ++k) {
      bind_json_number(q, static_cast<int>(4 + 2 * k), values[k]);
      q.bind(static_cast<int>(5 + 2 * k), values[k]);
    }
    q.run();
  }

  long long study_id(const std::string& name) {
    auto q = db.prepare("SELECT id FROM studies WHERE name = ? COLLATE BINARY");
    q.bind(1, name);
    if (!q.step()) throw sql::Error(fmt::format("{}: no study '{}'", path, name));
    return q.integer(0);
  }
};

ResultsDb::ResultsDb(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

std::unique_ptr<ResultsDb> ResultsDb::in_memory(const WriterDefinitions& writer) {
  auto impl = std::make_unique<Impl>(":memory:", sql::Open::memory);
  impl->schema.create();
  if (!writer.metrics.empty()) impl->schema.register_writer(writer);
  impl->self = {host_of_this_process(), static_cast<long long>(getpid())};
  return std::unique_ptr<ResultsDb>(new ResultsDb(std::move(impl)));
}

ResultsDb::ResultsDb(const std::string& path, Access access, const WriterDefinitions& writer) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw sql::Error(fmt::format("{} is a directory, expected a results database file", path));
  // SQLite takes a file shorter than a page as an empty database: a file of other content
  // must never be replaced by one.
  if (file_size(path) > 0 && !looks_like_sqlite(path))
    throw sql::Error(fmt::format(
        "{}: not a SQLite database (it does not start with SQLite's header); it was left "
        "unchanged. Name a cyclo results database, or a new file to create one.",
        path));
  const sql::Open mode = access == Access::read_only ? sql::Open::read_only
                         : access == Access::write   ? sql::Open::read_write
                                                     : sql::Open::create;
  impl_ = std::make_unique<Impl>(path, mode);
  impl_->self = {host_of_this_process(), static_cast<long long>(getpid())};
  const FileKind kind = inspect_file(impl_->db);
  if (kind == FileKind::empty && access != Access::create)
    throw sql::Error(fmt::format(
        "{0}: an empty database, it holds no results yet (`cyclo run STUDY --db {0}` stores "
        "some)",
        path));
  if (kind == FileKind::schema1) {
    if (access != Access::read_only)
      throw sql::Error(fmt::format(
          "{0}: a results database of schema version 1 (cyclo 0.1.0); this cyclo writes "
          "version {1}. Upgrade it once with `cyclo migrate {0}` (it keeps a copy of the old "
          "file as {0}.schema1.bak); reading it (status, export, repro, merge inputs) works "
          "as it is.",
          path, kSchemaVersion));
    // Read through a migrated copy in memory: the file stays as it is.
    auto copy = std::make_unique<Impl>(path, sql::Open::memory);
    copy_database(impl_->db, copy->db);
    copy->schema.migrate_from_1(writer);
    copy->self = impl_->self;
    impl_ = std::move(copy);
    return;
  }
  sql::Connection& db = impl_->db;
  if (access != Access::read_only) {
    if (kind == FileKind::current) check_integrity(db);  // before anything is written
    // A new file's pages: 16 KiB, not SQLite's 4 KiB (fixed once WAL is on). The views read
    // every job's wide row; larger pages cut that by about a fifth (README query 2 at 10^6
    // jobs), and the writer commits a few pages a job, whatever their size.
    if (kind == FileKind::empty) db.exec("PRAGMA page_size = 16384");
    // WAL: readers never block the writer nor see half a job; NORMAL: a commit survives a
    // crash of the process (only a power cut may lose the last ones), at no fsync per job.
    enable_wal(db);
    db.exec("PRAGMA synchronous = NORMAL");
    if (network_filesystem(path))
      spdlog::warn("{}: the database lies on a network file system, where SQLite's locks are "
                   "not reliable: run one cyclo at a time on it, or give each machine its own "
                   "database (--shard) and merge them",
                   path);
  }
  db.exec("PRAGMA foreign_keys = ON");
  if (kind == FileKind::empty) impl_->schema.create();
  if (access != Access::read_only && !writer.metrics.empty())
    impl_->schema.register_writer(writer);
  else
    impl_->schema.load(writer);
}

ResultsDb::~ResultsDb() = default;

const std::string& ResultsDb::path() const { return impl_->path; }
sql::Connection& ResultsDb::connection() { return impl_->db; }

// ---- studies ------------------------------------------------------------------------------

std::optional<StudyRecord> ResultsDb::study(const std::string& name) {
  auto q = impl_->db.prepare(
      "SELECT s.description, s.yaml_text, s.sets_json, s.case_text, s.definition_sha256, "
      "s.swept_json, c.case_json FROM studies s LEFT JOIN cases c ON c.id = s.base "
      "WHERE s.name = ? COLLATE BINARY");
  q.bind(1, name);
  if (!q.step()) return std::nullopt;
  return StudyRecord{name,      q.text(0), q.text(1), q.text(2), q.text(3),
                     q.text(4), json_strings(q.text(5)), q.text(6)};
}

std::vector<std::string> ResultsDb::study_names() {
  auto q = impl_->db.prepare("SELECT name FROM studies ORDER BY name COLLATE BINARY");
  std::vector<std::string> names;
  while (q.step()) names.push_back(q.text(0));
  return names;
}

long long ResultsDb::put_study(const StudyRecord& s, bool replace) {
  Impl& im = *impl_;
  sql::Connection& db = im.db;
  sql::Transaction t(db);
  // SQL names ignore letter case: studies "crash" and "CRASH" would share a view.
  auto same = db.prepare("SELECT name FROM studies WHERE name = ? COLLATE NOCASE");
  same.bind(1, s.name);
  if (same.step() && same.text(0) != s.name)
    throw sql::Error(fmt::format(
        "{}: study '{}' is stored; the name '{}' differs from it only in letter case, which "
        "SQL does not tell apart (their views v_{} would be one): choose another name",
        im.path, same.text(0), s.name, s.name));
  same.reset();
  const long long base = s.base_json.empty() ? -1 : im.case_id(s.base_json);
  if (auto stored = study(s.name)) {
    if (stored->definition_sha256 != s.definition_sha256 && !replace)
      throw sql::Error(fmt::format(
          "{}: study '{}' is stored with another definition: replace it, or give the study "
          "a new name",
          im.path, s.name));
    if (replace)
      db.prepare("DELETE FROM study_jobs WHERE study = (SELECT id FROM studies WHERE name = ?)")
          .bind(1, s.name)
          .run();
  }
  auto q = db.prepare(
      "INSERT INTO studies (name, description, yaml_text, sets_json, case_text, "
      "definition_sha256, swept_json, base, created) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, "
      "?9) ON CONFLICT (name) DO UPDATE SET description = ?2, yaml_text = ?3, sets_json = ?4, "
      "case_text = ?5, definition_sha256 = ?6, swept_json = ?7, base = ?8");
  q.bind(1, s.name).bind(2, s.description).bind(3, s.yaml_text).bind(4, s.sets_json);
  q.bind(5, s.case_text).bind(6, s.definition_sha256).bind(7, json_array(s.swept));
  if (base >= 0)
    q.bind(8, base);
  else
    q.bind_null(8);
  q.bind(9, utc_text()).run();
  const long long id = im.study_id(s.name);
  im.schema.refresh_view(id);
  t.commit();
  return id;
}

std::vector<JobState> ResultsDb::link_jobs(long long study, const std::vector<JobLink>& jobs,
                                           const std::string& base_json, long long* relinked) {
  Impl& im = *impl_;
  sql::Connection& db = im.db;
  sql::Transaction t(db);
  const long long base = im.case_id(base_json);
  if (!im.insert_job_q) {
    im.insert_job_q.emplace(db.prepare(
        "INSERT INTO jobs (hash, base, case_diff, status) VALUES (?, ?, ?, 'pending') "
        "ON CONFLICT (hash) DO NOTHING"));
    im.link_get_q.emplace(db.prepare("SELECT job FROM study_jobs WHERE study = ? AND idx = ?"));
  }
  sql::Statement &insert = *im.insert_job_q, &get = *im.link_get_q, &state = im.state_query();
  std::vector<JobState> out;
  out.reserve(jobs.size());
  for (const JobLink& j : jobs) {
    insert.bind(1, j.id).bind(2, base).bind(3, j.case_diff).run();
    state.bind(1, j.id);
    state.step();
    const long long job = state.integer(0);
    out.push_back(im.read_state(state, 1));
    state.reset();
    get.bind(1, study).bind(2, j.index);
    const bool moved = get.step() && get.integer(0) != job;
    get.reset();
    if (moved && relinked) ++*relinked;
    std::vector<std::string> values;
    for (const auto& [key, json] : j.parameters) values.push_back(json);
    im.write_link(study, j.index, job, values);
  }
  t.commit();
  return out;
}

long long ResultsDb::unlink_from(long long study, long long count) {
  sql::Transaction t(impl_->db);
  impl_->db.prepare("DELETE FROM study_jobs WHERE study = ? AND idx >= ?")
      .bind(1, study)
      .bind(2, count)
      .run();
  const long long n = impl_->db.changes();
  t.commit();
  return n;
}

void ResultsDb::put_boundaries(long long study, const std::vector<std::string>& keys,
                               long long max_jobs, const std::vector<BoundaryRow>& rows) {
  sql::Transaction t(impl_->db);
  impl_->schema.refresh_boundary_view(study, keys);
  impl_->db.prepare("DELETE FROM boundaries WHERE study = ?").bind(1, study).run();
  auto insert = impl_->db.prepare("INSERT INTO boundaries VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  auto unlink =
      impl_->db.prepare("DELETE FROM study_jobs WHERE study = ? AND idx >= ? AND idx < ?");
  auto flag = [&](int i, std::optional<bool> b) {
    if (b)
      insert.bind(i, *b ? 1 : 0);
    else
      insert.bind_null(i);
  };
  for (const BoundaryRow& r : rows) {
    insert.bind(1, study).bind(2, r.point).bind(3, r.first_idx).bind(4, r.low).bind(5, r.high);
    flag(6, r.criterion_low);
    flag(7, r.criterion_high);
    insert.bind(8, r.evaluations);
    insert.bind(9, r.outcome).bind(10, r.note).run();
    if (r.finished)
      unlink.bind(1, study).bind(2, r.first_idx + r.jobs).bind(3, r.first_idx + max_jobs).run();
  }
  t.commit();
}

std::optional<ResultsDb::Boundaries> ResultsDb::read_boundaries(const std::string& study) {
  sql::Connection& db = impl_->db;
  if (stored_sql(db, "boundaries").empty()) return std::nullopt;
  const auto record = this->study(study);
  if (!record) return std::nullopt;
  auto q = db.prepare(
      "SELECT b.point, b.first_idx, b.low, b.high, b.criterion_low, b.criterion_high, "
      "b.evaluations, b.outcome, b.note FROM boundaries b JOIN studies s ON s.id = b.study "
      "WHERE s.name = ? COLLATE BINARY ORDER BY b.point");
  q.bind(1, study);
  Boundaries out;
  auto number = [&](int c) { return q.is_null(c) ? std::nullopt : std::optional(q.real(c)); };
  auto flag = [&](int c) { return q.is_null(c) ? std::nullopt : std::optional(q.integer(c) != 0); };
  while (q.step())
    out.rows.push_back({q.integer(0), q.integer(1), number(2), number(3), flag(4), flag(5),
                        static_cast<int>(q.integer(6)), q.text(7), q.text(8), false, 0});
  if (out.rows.empty()) return std::nullopt;
  // The view shows every swept key but the hidden ones.
  auto view = db.prepare(fmt::format("SELECT * FROM {} LIMIT 0",
                                     sql::quote_identifier(boundary_view_name(study))));
  std::set<std::string> shown;
  for (int c = 0; c < view.columns(); ++c) shown.insert(view.column_name(c));
  for (const std::string& k : record->swept)
    if (!shown.count(parameter_column(k))) out.hidden.push_back(k);
  return out;
}

void ResultsDb::write_boundaries(const std::string& study, const Boundaries& b) {
  put_boundaries(impl_->study_id(study), b.hidden, 0, b.rows);
}

std::optional<JobState> ResultsDb::job_state(const std::string& id) {
  sql::Statement& q = impl_->state_query();
  q.bind(1, id);
  std::optional<JobState> s;
  if (q.step()) s = impl_->read_state(q, 1);
  q.reset();
  return s;
}

std::vector<JobState> ResultsDb::job_states(const std::vector<JobLink>& jobs) {
  std::vector<JobState> out(jobs.size());
  if (jobs.empty()) return out;
  // One statement for the batch: the ids as a JSON array the query joins (the hashes are
  // hex digits, nothing to escape).
  std::string ids = "[";
  std::unordered_map<std::string_view, size_t> at;
  at.reserve(jobs.size());
  for (size_t i = 0; i < jobs.size(); ++i) {
    ids += i ? ",\"" : "\"", ids += jobs[i].id, ids += '"';
    at.emplace(jobs[i].id, i);
  }
  ids += ']';
  sql::Statement& q = impl_->states_query();
  q.bind(1, ids);
  while (q.step()) out[at.at(q.text(0))] = impl_->read_state(q, 2);
  q.reset();
  return out;
}

// ---- claims -------------------------------------------------------------------------------

ClaimOutcome ResultsDb::claim(const std::string& id, const Holder& holder,
                              long long planned_version, double lease) {
  sql::Connection& db = impl_->db;
  sql::Transaction t(db);
  auto q = db.prepare(
      "SELECT j.id, j.revision, c.host, c.pid, c.heartbeat FROM jobs j LEFT JOIN claims c ON "
      "c.job = j.id WHERE j.hash = ?");
  q.bind(1, id);
  if (!q.step()) throw sql::Error(fmt::format("{}: job {} is not in the database", impl_->path, id));
  const long long job = q.integer(0);
  if (q.integer(1) != planned_version) return ClaimOutcome::changed;
  const double now = unix_now();
  if (!q.is_null(2)) {
    const std::string host = q.text(2);
    const long long pid = q.integer(3);
    const bool mine = host == holder.host && pid == holder.pid;
    const bool live = now - q.real(4) < lease && (host != holder.host || process_exists(pid));
    if (!mine && live) return ClaimOutcome::held;
  }
  db.prepare("INSERT OR REPLACE INTO claims VALUES (?, ?, ?, ?, ?)")
      .bind(1, job)
      .bind(2, holder.host)
      .bind(3, holder.pid)
      .bind(4, utc_text())
      .bind(5, now)
      .run();
  t.commit();
  return ClaimOutcome::claimed;
}

void ResultsDb::heartbeat(const Holder& holder) {
  impl_->db.prepare("UPDATE claims SET heartbeat = ? WHERE host = ? AND pid = ?")
      .bind(1, unix_now())
      .bind(2, holder.host)
      .bind(3, holder.pid)
      .run();
}

void ResultsDb::release_claims(const Holder& holder) {
  impl_->db.prepare("DELETE FROM claims WHERE host = ? AND pid = ?")
      .bind(1, holder.host)
      .bind(2, holder.pid)
      .run();
}

// ---- results ------------------------------------------------------------------------------

StoreOutcome ResultsDb::store(const JobResult& r, const Provenance& p, const Holder& holder) {
  assert(r.status != JobStatus::pending);
  assert(r.columns.empty() || r.rows.size() % r.columns.size() == 0);
  Impl& im = *impl_;
  sql::Connection& db = im.db;
  Schema& schema = im.schema;
  sql::Transaction t(db);
  auto q = db.prepare(
      "SELECT id, status, series_fingerprint, fingerprint FROM jobs WHERE hash = ?");
  q.bind(1, r.id);
  if (!q.step())
    throw sql::Error(fmt::format("{}: job {} is not in the database (it is linked first)",
                                 im.path, r.id));
  const long long job = q.integer(0);
  const JobStatus stored = parse_status(q.text(1));
  const std::string stored_fingerprint = q.text(2);
  const long long stored_method = q.is_null(3) ? -1 : q.integer(3);
  q.reset();
  auto drop_claim = [&] {
    db.prepare("DELETE FROM claims WHERE job = ? AND host = ? AND pid = ?")
        .bind(1, job)
        .bind(2, holder.host)
        .bind(3, holder.pid)
        .run();
  };
  auto bump = [&] { db.prepare("UPDATE jobs SET revision = revision + 1 WHERE id = ?").bind(1, job).run(); };

  if (r.series_only) {
    const bool same = stored == r.status && stored_fingerprint == r.series_fingerprint &&
                      stored_method == schema.fingerprint_id();
    if (same && schema.write_series(job, r, true)) bump();
    drop_claim();
    t.commit();
    return same ? StoreOutcome::stored : StoreOutcome::series_not_stored;
  }
  // A stored result is never replaced by a failure, nor by another run's result unless
  // the run was asked to recompute it; the same result may bring a series that serves more.
  if (is_result(stored) && (r.status == JobStatus::failed || !r.replaces_result)) {
    const bool same = stored == r.status && stored_fingerprint == r.series_fingerprint &&
                      stored_method == schema.fingerprint_id();
    if (same && schema.write_series(job, r, true)) bump();
    drop_claim();
    t.commit();
    return same ? StoreOutcome::stored : StoreOutcome::kept_result;
  }
  const long long prov = im.provenance_id(p);
  auto u = db.prepare(
      "UPDATE jobs SET status = ?2, failure_reason = ?3, end_time = ?4, started = ?5, "
      "finished = ?6, wall_time = ?7, thread = ?8, series_fingerprint = ?9, fingerprint = ?10, "
      "metric_set = ?11, series_refused = NULL, provenance = ?12, revision = revision + 1 "
      "WHERE id = ?1");
  u.bind(1, job).bind(2, status_name(r.status)).bind_text_or_null(3, r.failure_reason);
  u.bind(4, r.end_time).bind_text_or_null(5, r.started).bind_text_or_null(6, r.finished);
  u.bind(7, r.wall_time).bind(8, r.thread).bind_text_or_null(9, r.series_fingerprint);
  if (r.series_fingerprint.empty())
    u.bind_null(10);
  else
    u.bind(10, schema.fingerprint_id());
  if (r.metrics.empty())
    u.bind_null(11);
  else
    u.bind(11, schema.metric_set_of(r.metrics));
  u.bind(12, prov).run();
  schema.write_metrics(job, r.metrics);
  schema.write_series(job, r, false);
  drop_claim();
  t.commit();
  return StoreOutcome::stored;
}

// ---- merging ------------------------------------------------------------------------------

std::optional<JobRecord> ResultsDb::read_job(const std::string& id) {
  Impl& im = *impl_;
  sql::Connection& db = im.db;
  auto q = db.prepare(
      "SELECT j.id, coalesce(b.case_json, ''), j.case_diff, j.status, j.failure_reason, "
      "j.end_time, j.started, j.finished, j.wall_time, j.thread, j.series_fingerprint, "
      "f.name, f.algorithm, f.covers, j.metric_set, j.series_refused, p.version, p.git_commit, "
      "p.git_dirty, p.compiler, p.flags, p.build_type, p.eigen, p.sqlite, p.yaml_cpp, p.host, "
      "p.threads, t.every, t.columns_json, t.data FROM jobs j LEFT JOIN cases b ON b.id = j.base "
      "LEFT JOIN series_fingerprints f ON f.id = j.fingerprint LEFT JOIN provenance p ON p.id = "
      "j.provenance LEFT JOIN timeseries t ON t.job = j.id WHERE j.hash = ?");
  q.bind(1, id);
  if (!q.step()) return std::nullopt;
  JobRecord rec;
  const long long job = q.integer(0);
  rec.id = id;
  rec.base_json = q.text(1);
  rec.case_diff = q.text(2);
  JobResult& r = rec.result;
  r.id = id;
  r.status = parse_status(q.text(3));
  r.failure_reason = q.text(4);
  r.end_time = q.optional_real(5);
  r.started = q.text(6);
  r.finished = q.text(7);
  r.wall_time = q.optional_real(8).value_or(0.0);
  r.thread = static_cast<int>(q.integer(9));
  r.series_fingerprint = q.text(10);
  rec.fingerprint = {q.text(11), q.text(12), q.text(13)};
  const long long set = q.is_null(14) ? -1 : q.integer(14);
  rec.series_refused = q.text(15);
  if (!q.is_null(16))
    rec.provenance = Provenance{q.text(16), q.text(17), q.text(19), q.text(20), q.text(21),
                                q.text(22), q.text(23), q.text(24), q.text(25),
                                q.integer(18) != 0, static_cast<int>(q.integer(26))};
  if (!q.is_null(27)) {
    r.every = static_cast<int>(q.integer(27));
    r.columns = json_strings(q.text(28));
    const std::string_view blob = q.blob(29);
    r.rows.resize(blob.size() / sizeof(double));
    std::memcpy(r.rows.data(), blob.data(), r.rows.size() * sizeof(double));
  }
  q.reset();
  if (set >= 0) {
    auto m = db.prepare("SELECT * FROM jobs WHERE id = ?");
    m.bind(1, job);
    const bool row = m.step();
    std::map<std::string, int> column_of;
    for (int c = 0; c < m.columns(); ++c) column_of[m.column_name(c)] = c;
    auto d = db.prepare("SELECT label, unit, meaning FROM metric_definitions WHERE id = ?");
    for (const Schema::Definition* def : im.schema.metric_set_definitions(set)) {
      const auto c = column_of.find(def->column);
      r.metrics.push_back({def->name, def->version,
                           row && c != column_of.end() ? m.optional_real(c->second) : std::nullopt});
      d.bind(1, def->id).step();
      rec.definitions.push_back({def->name, def->version, d.text(0), d.text(1), d.text(2)});
      d.reset();
    }
  }
  return rec;
}

std::vector<std::string> ResultsDb::job_ids() {
  auto q = impl_->db.prepare("SELECT hash FROM jobs ORDER BY id");
  std::vector<std::string> ids;
  while (q.step()) ids.push_back(q.text(0));
  return ids;
}

std::vector<LinkRecord> ResultsDb::links() {
  std::string values;
  for (size_t k = 0; k < impl_->schema.swept_columns(); ++k) values += fmt::format(", sj.p{}", k);
  auto q = impl_->db.prepare(fmt::format(
      "SELECT s.name, sj.idx, j.hash, json_array_length(s.swept_json){} FROM study_jobs sj JOIN "
      "studies s ON s.id = sj.study JOIN jobs j ON j.id = sj.job ORDER BY s.name, sj.idx",
      values));
  std::vector<LinkRecord> out;
  while (q.step()) {
    LinkRecord& l = out.emplace_back(LinkRecord{q.text(0), q.integer(1), q.text(2), {}});
    // Back to the JSON texts link_jobs takes; a REAL in shortest round-trip form is exact.
    for (int k = 0; k < q.integer(3); ++k) {
      const int c = 4 + k;
      switch (q.type(c)) {
        case SQLITE_NULL: l.values.push_back("null"); break;
        case SQLITE_INTEGER: l.values.push_back(std::to_string(q.integer(c))); break;
        case SQLITE_FLOAT: l.values.push_back(fmt::format("{}", q.real(c))); break;
        default: l.values.push_back(json_quote(q.text(c))); break;
      }
    }
  }
  return out;
}

void ResultsDb::write_job(const JobRecord& rec) {
  Impl& im = *impl_;
  sql::Connection& db = im.db;
  Schema& schema = im.schema;
  sql::Transaction t(db);
  auto insert = db.prepare(
      "INSERT INTO jobs (hash, base, case_diff, status) VALUES (?, ?, ?, 'pending') ON CONFLICT "
      "(hash) DO NOTHING");
  insert.bind(1, rec.id);
  if (rec.base_json.empty())
    insert.bind_null(2);
  else
    insert.bind(2, im.case_id(rec.base_json));
  insert.bind(3, rec.case_diff).run();
  auto q = db.prepare(
      "SELECT j.id, j.status, coalesce(j.series_fingerprint, ''), coalesce(f.name, '') FROM "
      "jobs j LEFT JOIN series_fingerprints f ON f.id = j.fingerprint WHERE j.hash = ?");
  q.bind(1, rec.id).step();
  const long long job = q.integer(0);
  // The series of the same result may only gain; another result brings its own.
  const bool same_result = q.text(1) == status_name(rec.result.status) &&
                           q.text(2) == rec.result.series_fingerprint &&
                           q.text(3) == rec.fingerprint.name;
  q.reset();
  const JobResult& r = rec.result;
  if (r.status != JobStatus::pending && !same_result) {
    std::vector<long long> ids;
    for (const auto& d : rec.definitions) ids.push_back(schema.ensure_definition(d));
    auto u = db.prepare(
        "UPDATE jobs SET status = ?2, failure_reason = ?3, end_time = ?4, started = ?5, "
        "finished = ?6, wall_time = ?7, thread = ?8, series_fingerprint = ?9, fingerprint = "
        "?10, metric_set = ?11, series_refused = ?12, provenance = ?13, revision = revision + 1 "
        "WHERE id = ?1");
    u.bind(1, job).bind(2, status_name(r.status)).bind_text_or_null(3, r.failure_reason);
    u.bind(4, r.end_time).bind_text_or_null(5, r.started).bind_text_or_null(6, r.finished);
    u.bind(7, r.wall_time).bind(8, r.thread).bind_text_or_null(9, r.series_fingerprint);
    if (rec.fingerprint.name.empty())
      u.bind_null(10);
    else
      u.bind(10, schema.ensure_fingerprint(rec.fingerprint));
    if (r.metrics.empty())
      u.bind_null(11);
    else
      u.bind(11, schema.metric_set_of(r.metrics));
    u.bind_text_or_null(12, rec.series_refused);
    if (rec.provenance)
      u.bind(13, im.provenance_id(*rec.provenance));
    else
      u.bind_null(13);
    u.run();
    schema.write_metrics(job, r.metrics);
  }
  if (schema.write_series(job, r, same_result) && same_result)
    db.prepare("UPDATE jobs SET revision = revision + 1 WHERE id = ?").bind(1, job).run();
  t.commit();
}

void ResultsDb::write_link(const LinkRecord& l) {
  auto q = impl_->db.prepare("SELECT id FROM jobs WHERE hash = ?");
  q.bind(1, l.job);
  if (!q.step()) throw sql::Error(fmt::format("{}: job {} is not in the database", impl_->path, l.job));
  impl_->write_link(impl_->study_id(l.study), l.index, q.integer(0), l.values);
}

// ---- reading ------------------------------------------------------------------------------

StatusCounts ResultsDb::counts(const std::string& study) {
  auto q = impl_->db.prepare(
      "SELECT j.status, count(*), total(j.wall_time) FROM study_jobs sj JOIN jobs j ON j.id = "
      "sj.job WHERE sj.study = ? GROUP BY j.status");
  q.bind(1, impl_->study_id(study));
  StatusCounts c;
  while (q.step()) {
    long long* n[] = {&c.pending, &c.done, &c.diverged, &c.failed};
    *n[static_cast<size_t>(parse_status(q.text(0)))] = q.integer(1);
    c.wall_time += q.real(2);
  }
  return c;
}

namespace {

std::vector<JobLine> lines(sql::Statement& q) {
  std::vector<JobLine> out;
  while (q.step())
    out.push_back({q.integer(0), q.text(1), q.text(2), q.optional_real(3), q.optional_real(4),
                   q.text(5)});
  return out;
}

}  // namespace

std::vector<JobLine> ResultsDb::slowest(const std::string& study, int n) {
  auto q = impl_->db.prepare(
      "SELECT sj.idx, j.hash, j.status, j.end_time, j.wall_time, '' FROM study_jobs sj JOIN jobs "
      "j ON j.id = sj.job WHERE sj.study = ? AND j.wall_time IS NOT NULL ORDER BY j.wall_time "
      "DESC, sj.idx LIMIT ?");
  q.bind(1, impl_->study_id(study)).bind(2, n);
  return lines(q);
}

std::vector<JobLine> ResultsDb::failures(const std::string& study, int n) {
  auto q = impl_->db.prepare(
      "SELECT sj.idx, j.hash, j.status, j.end_time, j.wall_time, j.failure_reason FROM study_jobs "
      "sj JOIN jobs j ON j.id = sj.job WHERE sj.study = ? AND j.status IN ('failed', 'diverged') "
      "ORDER BY j.status DESC, sj.idx LIMIT ?");
  q.bind(1, impl_->study_id(study)).bind(2, n);
  return lines(q);
}

std::vector<JobLine> ResultsDb::running(const std::string& study) {
  auto q = impl_->db.prepare(
      "SELECT min(sj.idx), j.hash, j.status, NULL, ?2 - c.heartbeat, c.host || ' pid ' || c.pid "
      "|| ' since ' || c.since FROM claims c JOIN jobs j ON j.id = c.job JOIN study_jobs sj ON "
      "sj.job = j.id WHERE sj.study = ?1 GROUP BY j.id ORDER BY 1");
  q.bind(1, impl_->study_id(study)).bind(2, unix_now());
  return lines(q);
}

Outcomes ResultsDb::outcomes(const std::string& study) {
  Impl& im = *impl_;
  sql::Connection& c = im.db;
  const long long study_id = study.empty() ? -1 : im.study_id(study);
  auto q = c.prepare(
      "SELECT j.hash, j.status, coalesce(j.series_fingerprint, ''), coalesce(f.name, ''), "
      "coalesce(b.case_json, ''), j.case_diff, (SELECT min(idx) FROM study_jobs WHERE job = j.id), "
      "j.metric_set, j.* FROM jobs j LEFT JOIN series_fingerprints f ON f.id = j.fingerprint "
      "LEFT JOIN cases b ON b.id = j.base "
      "WHERE j.status IN ('done', 'diverged') AND (?1 < 0 OR j.id IN (SELECT job FROM "
      "study_jobs WHERE study = ?1))");
  q.bind(1, study_id);
  constexpr int kFirstMetric = 8;  // j.*
  std::map<std::string, int> column_of;
  for (int col = kFirstMetric; col < q.columns(); ++col) column_of[q.column_name(col)] = col;
  Outcomes out;
  while (q.step()) {
    const std::string id = q.text(0);
    const bool hash = id.size() == 64 && std::all_of(id.begin(), id.end(), [](char ch) {
                        return (ch >= '0' && ch <= '9') || (ch >= 'a' && ch <= 'f');
                      });
    if (!hash)
      throw sql::Error(fmt::format(
          "{}: job id '{}' is not a job hash (64 hex digits): the database was changed by "
          "hand or is damaged",
          im.path, id));
    JobOutcome& o = out[id];
    o.status = q.text(1);
    o.series_fingerprint = q.text(2);
    o.fingerprint_method = q.text(3);
    o.base_json = q.text(4);
    o.case_diff = q.text(5);
    o.index = q.is_null(6) ? 0 : q.integer(6);
    if (q.is_null(7)) continue;
    for (const Schema::Definition* d : im.schema.metric_set_definitions(q.integer(7))) {
      auto col = column_of.find(d->column);
      o.metrics[d->name] = col == column_of.end() ? std::nullopt : q.optional_real(col->second);
      o.versions[d->name] = d->version;
    }
  }
  return out;
}

bool migrate_database(const std::string& path, const std::string& backup,
                      const WriterDefinitions& writer) {
  if (file_size(path) > 0 && !looks_like_sqlite(path))
    throw sql::Error(fmt::format("{}: not a SQLite database; it was left unchanged", path));
  sql::Connection db(path, sql::Open::read_write);
  const FileKind kind = inspect_file(db);
  if (kind == FileKind::empty)
    throw sql::Error(fmt::format("{}: an empty database, nothing to migrate", path));
  if (kind == FileKind::current) return false;
  check_integrity(db);
  std::error_code ec;
  if (std::filesystem::exists(backup, ec))
    throw sql::Error(fmt::format("{}: the backup copy {} exists already; move it away first",
                                 path, backup));
  {
    sql::Connection copy(backup, sql::Open::create);
    copy_database(db, copy);
  }
  enable_wal(db);
  db.exec("PRAGMA foreign_keys = OFF");  // the old tables go while the new ones fill
  Schema(db).migrate_from_1(writer);
  return true;
}

std::vector<std::string> ResultsDb::ids_with_prefix(const std::string& prefix) {
  auto q = impl_->db.prepare(
      "SELECT hash FROM jobs WHERE substr(hash, 1, length(?1)) = ?1 ORDER BY hash");
  q.bind(1, prefix);
  std::vector<std::string> ids;
  while (q.step()) ids.push_back(q.text(0));
  return ids;
}

}  // namespace cyclo
