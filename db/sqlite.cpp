#include "db/sqlite.h"

#include "db/fault_vfs.h"

#include <fmt/format.h>
#include <limits.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <filesystem>

namespace cyclo::sql {

namespace {

namespace fs = std::filesystem;

// `path` as a file:// URI of its absolute, lexically normal form (so that a leading "//"
// never reads as an authority), every byte but unreserved ones and '/' percent-encoded
// (RFC 3986), so that '?', '#', '%', spaces or non-ASCII bytes stay part of the name.
std::string file_uri(const std::string& path) {
  std::error_code ec;
  const fs::path abs = fs::absolute(path, ec);
  if (ec) throw Error(fmt::format("{}: cannot make the path absolute: {}", path, ec.message()));
  std::string uri = "file://";
  for (unsigned char ch : abs.lexically_normal().string()) {
    if (std::isalnum(ch) || ch == '/' || ch == '-' || ch == '.' || ch == '_' || ch == '~')
      uri += static_cast<char>(ch);
    else
      uri += fmt::format("%{:02X}", ch);
  }
  return uri;
}

// The name SQLite is given for a file path: a relative one as ./PATH, which SQLite never
// reads as ":memory:" or a URI ("file:..."; Debian builds SQLite with SQLITE_USE_URI).
std::string plain_file_name(const std::string& path) {
  return path.front() == '/' ? path : "./" + path;
}

bool nonempty_file(const std::string& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec) && fs::file_size(path, ec) > 0;
}

// Error "cannot access FILE: WHY" unless FILE exists or plainly does not (which a reader
// is told as such).
void require_accessible(const std::string& file, Open mode) {
  std::error_code ec;
  static_cast<void>(fs::symlink_status(file, ec));
  if (ec == std::errc::no_such_file_or_directory && mode != Open::create)
    throw Error(fmt::format("{}: no such database file", file));
  if (ec && ec != std::errc::no_such_file_or_directory)
    throw Error(fmt::format("cannot access {}: {}", file, ec.message()));
}

}  // namespace

// A name that is no file path, or whose companions SQLite cannot create, is refused: SQLite
// would fail after making the database file (a 254-byte name left an empty file).
void require_file_name(const std::string& path) {
  if (path.empty()) throw Error("an empty database name: name the file");
  if (path.find('\0') != std::string::npos)
    throw Error(fmt::format("{}: a database name with a NUL byte in it", path.c_str()));
  constexpr size_t kLongestSuffix = sizeof "-journal" - 1;
  const size_t name = fs::path(path).filename().string().size();
  if (name + kLongestSuffix > NAME_MAX)
    throw Error(fmt::format(
        "{}: a file name of {} bytes, too long for the NAME-journal, NAME-wal and NAME-shm "
        "files SQLite puts beside it (a file name has at most {} bytes): name the database "
        "at most {} bytes long",
        path, name, NAME_MAX, NAME_MAX - kLongestSuffix));
}

bool directory_writable(const std::string& path) {
  const fs::path dir = fs::path(path).parent_path();
  return access(dir.empty() ? "." : dir.c_str(), W_OK) == 0;
}

Connection::Connection(const std::string& path, Open mode) : path_(path) {
  install_fault_vfs_if_asked();
  int flags = mode == Open::read_only ? SQLITE_OPEN_READONLY
              : mode == Open::read_write ? SQLITE_OPEN_READWRITE
                                         : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE;
  std::string name = ":memory:";
  if (mode == Open::memory) {
    flags |= SQLITE_OPEN_MEMORY;
  } else {
    require_file_name(path);
    name = plain_file_name(path);
    // A file that cannot even be looked at (a directory on the way not searchable): say
    // so, rather than as whatever the checks below or SQLite would make of it.
    require_accessible(path, mode);
  }
  std::error_code shm_ec;
  // Even a reader of a WAL database creates PATH-shm beside it, which a read-only directory
  // forbids. With no -shm there, no connection has the file open; with no -wal content
  // either, the file alone holds every commit and is read as immutable (no locks, no -shm);
  // only a writer with more rights there, starting while it reads, would go unseen.
  if (mode == Open::read_only && !directory_writable(path) &&
      !fs::exists(path + "-shm", shm_ec)) {
    if (shm_ec) throw Error(fmt::format("cannot access {}-shm: {}", path, shm_ec.message()));
    if (nonempty_file(path + "-wal"))
      throw Error(fmt::format(
          "{0}: cannot create {0}-shm: the directory is read-only, and {0}-wal holds commits "
          "not yet in {0}. Open it once where the directory is writable (or copy the three "
          "files to one that is).",
          path));
    name = file_uri(path) + "?immutable=1";
    flags |= SQLITE_OPEN_URI;
  }
  if (sqlite3_open_v2(name.c_str(), &db_, flags, nullptr) != SQLITE_OK) {
    std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw Error(fmt::format("{}: cannot open the database: {}", path, msg));
  }
  sqlite3_extended_result_codes(db_, 1);
  sqlite3_busy_timeout(db_, kBusyTimeoutMs);
}

Connection::~Connection() { sqlite3_close(db_); }

void Connection::fail(std::string_view what) {
  const int code = sqlite3_extended_errcode(db_);
  // SQLite reports some writes to a full disk as "disk I/O error".
  const bool full = (code & 0xff) == SQLITE_FULL ||
                    ((code & 0xff) == SQLITE_IOERR && sqlite3_system_errno(db_) == ENOSPC);
  throw Error(fmt::format("{}: {}: {}", path_, what,
                          full ? "disk full (no space left on the device)" : sqlite3_errmsg(db_)),
              code);
}

void Connection::exec(std::string_view sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, std::string(sql).c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    std::string msg = err ? err : "unknown error";
    sqlite3_free(err);
    const int code = sqlite3_extended_errcode(db_);
    if ((code & 0xff) == SQLITE_FULL ||
        ((code & 0xff) == SQLITE_IOERR && sqlite3_system_errno(db_) == ENOSPC))
      msg = "disk full (no space left on the device)";
    throw Error(fmt::format("{}: {}", path_, msg), code);
  }
}

Statement Connection::prepare(std::string_view sql) { return Statement(*this, sql); }

Statement::Statement(Connection& c, std::string_view sql) : c_(c) {
  if (sqlite3_prepare_v2(c.handle(), sql.data(), static_cast<int>(sql.size()), &s_, nullptr) !=
      SQLITE_OK)
    c.fail(fmt::format("cannot prepare '{}'", sql.substr(0, 60)));
}

Statement::~Statement() { sqlite3_finalize(s_); }

Statement& Statement::bind(int i, std::string_view v) {
  if (sqlite3_bind_text(s_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT) !=
      SQLITE_OK)
    c_.fail("bind");
  return *this;
}
Statement& Statement::bind(int i, double v) {
  if (sqlite3_bind_double(s_, i, v) != SQLITE_OK) c_.fail("bind");
  return *this;
}
Statement& Statement::bind(int i, long long v) {
  if (sqlite3_bind_int64(s_, i, v) != SQLITE_OK) c_.fail("bind");
  return *this;
}
Statement& Statement::bind(int i, std::optional<double> v) {
  return v ? bind(i, *v) : bind_null(i);
}
Statement& Statement::bind(int i, std::span<const double> blob) {
  if (sqlite3_bind_blob64(s_, i, blob.data(), blob.size_bytes(), SQLITE_TRANSIENT) != SQLITE_OK)
    c_.fail("bind");
  return *this;
}
Statement& Statement::bind_null(int i) {
  if (sqlite3_bind_null(s_, i) != SQLITE_OK) c_.fail("bind");
  return *this;
}
Statement& Statement::bind_text_or_null(int i, std::string_view v) {
  return v.empty() ? bind_null(i) : bind(i, v);
}
Statement& Statement::bind_column(int i, const Statement& from, int col) {
  if (sqlite3_bind_value(s_, i, sqlite3_column_value(from.s_, col)) != SQLITE_OK) c_.fail("bind");
  return *this;
}

bool Statement::step() {
  const int rc = sqlite3_step(s_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  const std::string what =
      fmt::format("'{}' failed", std::string_view(sqlite3_sql(s_)).substr(0, 60));
  sqlite3_reset(s_);  // ready for the next use; the error message stays
  c_.fail(what);
}

void Statement::reset() {
  sqlite3_reset(s_);
  sqlite3_clear_bindings(s_);
}

std::string Statement::text(int col) const {
  const auto* p = sqlite3_column_text(s_, col);
  return p ? std::string(reinterpret_cast<const char*>(p),
                         static_cast<size_t>(sqlite3_column_bytes(s_, col)))
           : std::string();
}

std::optional<double> Statement::optional_real(int col) const {
  if (is_null(col)) return std::nullopt;
  return real(col);
}

std::string_view Statement::blob(int col) const {
  const void* p = sqlite3_column_blob(s_, col);
  return {static_cast<const char*>(p), static_cast<size_t>(sqlite3_column_bytes(s_, col))};
}

Transaction::Transaction(Connection& c, Kind kind)
    : c_(c), nested_(sqlite3_get_autocommit(c.handle()) == 0) {
  c_.exec(nested_ ? "SAVEPOINT nested" : kind == write ? "BEGIN IMMEDIATE" : "BEGIN");
}

Transaction::~Transaction() {
  if (open_)
    sqlite3_exec(c_.handle(), nested_ ? "ROLLBACK TO nested; RELEASE nested" : "ROLLBACK", nullptr,
                 nullptr, nullptr);
}

void Transaction::commit() {
  c_.exec(nested_ ? "RELEASE nested" : "COMMIT");
  open_ = false;
}

std::string quote_identifier(std::string_view name) {
  std::string out = "\"";
  for (char ch : name) {
    out += ch;
    if (ch == '"') out += '"';
  }
  return out + "\"";
}

std::string quote_literal(std::string_view text) {
  std::string out = "'";
  for (char ch : text) {
    out += ch;
    if (ch == '\'') out += '\'';
  }
  return out + "'";
}

}  // namespace cyclo::sql
