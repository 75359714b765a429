// A thin RAII layer over the SQLite C API: a connection and prepared statements, with
// every failure turned into an exception that names the database file.
#pragma once

#include <sqlite3.h>

#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

namespace cyclo::sql {

struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Statement;

class Connection {
 public:
  // Opens (creating when `create`) the database file at `path`.
  Connection(const std::string& path, bool create);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  void exec(std::string_view sql);
  Statement prepare(std::string_view sql);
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
  Statement& bind_null(int i);
  // Steps once; true while a row is available.
  bool step();
  void reset();
  // Runs to completion (for statements without rows).
  void run() {
    while (step()) {
    }
    reset();
  }

  bool is_null(int col) const { return sqlite3_column_type(s_, col) == SQLITE_NULL; }
  std::string text(int col) const;
  double real(int col) const { return sqlite3_column_double(s_, col); }
  long long integer(int col) const { return sqlite3_column_int64(s_, col); }
  std::optional<double> optional_real(int col) const;
  int columns() const { return sqlite3_column_count(s_); }
  std::string column_name(int col) const { return sqlite3_column_name(s_, col); }

 private:
  Connection& c_;
  sqlite3_stmt* s_ = nullptr;
};

// Quotes an identifier for SQL ("x" -> "\"x\""), doubling inner quotes: a name from user
// input can never change the statement it is put in.
std::string quote_identifier(std::string_view name);

}  // namespace cyclo::sql
