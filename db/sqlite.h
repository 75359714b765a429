// A thin RAII layer over the SQLite C API: a connection, prepared statements and
// transactions, with every failure turned into an exception that names the database file.
#pragma once

#include <sqlite3.h>

#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>

namespace cyclo::sql {

struct Error : std::runtime_error {
  explicit Error(const std::string& what, int code = 0) : std::runtime_error(what), code(code) {}
  int code;  // SQLite's extended result code, 0 when the error is cyclo's own
};

// A failure of the storage (a full disk, an I/O error), not of the input.
inline bool is_storage_error(int code) {
  return (code & 0xff) == SQLITE_FULL || (code & 0xff) == SQLITE_IOERR;
}

// memory: a new private database in memory, its path only a label.
enum class Open { read_only, read_write, create, memory };

// Whether this process may create files beside `path` (its -wal, -shm, a temporary file).
bool directory_writable(const std::string& path);
// Error unless `path` can name a database file (see Connection), for a check before use.
void require_file_name(const std::string& path);

class Statement;

class Connection {
 public:
  // Opens the database file at `path` (creating it with Open::create); waits up to
  // kBusyTimeoutMs for another process's lock before giving up. Open::read_only also
  // reads a database in a directory it cannot write to. `path` is a file path, always:
  // never a URI ("file:x.db") nor SQLite's ":memory:", which name files of those names.
  // Refused (Error, before any file is made): an empty name, a NUL byte, a file name too
  // long for its -journal, -wal and -shm beside it.
  Connection(const std::string& path, Open mode);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  static constexpr int kBusyTimeoutMs = 60000;

  void exec(std::string_view sql);
  Statement prepare(std::string_view sql);
  // Rows changed by the last INSERT, UPDATE or DELETE.
  long long changes() { return sqlite3_changes64(db_); }
  sqlite3* handle() { return db_; }
  const std::string& path() const { return path_; }
  [[noreturn]] void fail(std::string_view what);

 private:
  sqlite3* db_ = nullptr;
  std::string path_;
};

class Statement {
 public:
  Statement(Connection& c, std::string_view sql);
  ~Statement();
  Statement(Statement&& o) noexcept : c_(o.c_), s_(o.s_) { o.s_ = nullptr; }
  Statement(const Statement&) = delete;

  Statement& bind(int i, std::string_view v);
  Statement& bind(int i, double v);
  Statement& bind(int i, long long v);
  Statement& bind(int i, int v) { return bind(i, static_cast<long long>(v)); }
  Statement& bind(int i, std::optional<double> v);
  Statement& bind(int i, std::span<const double> blob);  // as a BLOB of native doubles
  Statement& bind_null(int i);
  Statement& bind_text_or_null(int i, std::string_view v);  // "" binds NULL
  // Binds column `col` of the current row of `from`, whatever its type (to copy rows).
  Statement& bind_column(int i, const Statement& from, int col);
  // Steps once; true while a row is available.
  bool step();
  void reset();
  // Runs to completion (for statements without rows).
  void run() {
    while (step()) {
    }
    reset();
  }

  int type(int col) const { return sqlite3_column_type(s_, col); }  // SQLITE_INTEGER...
  bool is_null(int col) const { return type(col) == SQLITE_NULL; }
  std::string text(int col) const;
  double real(int col) const { return sqlite3_column_double(s_, col); }
  long long integer(int col) const { return sqlite3_column_int64(s_, col); }
  std::optional<double> optional_real(int col) const;
  std::string_view blob(int col) const;
  int columns() const { return sqlite3_column_count(s_); }
  std::string column_name(int col) const { return sqlite3_column_name(s_, col); }

 private:
  Connection& c_;
  sqlite3_stmt* s_ = nullptr;
};

// A transaction that rolls back unless committed. `write` takes the write lock at once
// (BEGIN IMMEDIATE), so waiting for another writer happens here and never mid-way. Inside
// another transaction it is a savepoint of it.
class Transaction {
 public:
  enum Kind { read, write };
  explicit Transaction(Connection& c, Kind kind = write);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  void commit();

 private:
  Connection& c_;
  bool nested_;
  bool open_ = true;
};

// Quotes an identifier for SQL ("x" -> "\"x\""), doubling inner quotes: a name from user
// input can never change the statement it is put in.
std::string quote_identifier(std::string_view name);
// Quotes a string literal ("it's" -> "'it''s'"), for SQL that takes no parameters (views).
std::string quote_literal(std::string_view text);

}  // namespace cyclo::sql
