#include "db/export.h"

#include <fmt/format.h>

#include <cmath>
#include <cstring>

#include "db/json.h"
#include "db/results.h"
#include "db/sqlite.h"

namespace cyclo {

namespace {

// RFC 4180: a field with a comma, quote or line break is quoted, its quotes doubled.
std::string csv_field(std::string_view text) {
  if (text.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(text);
  std::string out = "\"";
  for (char ch : text) {
    if (ch == '"') out += '"';
    out += ch;
  }
  return out + "\"";
}

std::string csv_cell(const sql::Statement& q, int col) {
  switch (q.type(col)) {
    case SQLITE_NULL:
      return "";
    case SQLITE_INTEGER:
      return fmt::format("{}", q.integer(col));
    case SQLITE_FLOAT:
      return fmt::format("{}", q.real(col));
    default:
      return csv_field(q.text(col));
  }
}

// JSON has no infinity: a non-finite number is null, like an undefined one.
std::string json_cell(const sql::Statement& q, int col) {
  switch (q.type(col)) {
    case SQLITE_NULL:
      return "null";
    case SQLITE_INTEGER:
      return fmt::format("{}", q.integer(col));
    case SQLITE_FLOAT:
      return std::isfinite(q.real(col)) ? fmt::format("{}", q.real(col)) : "null";
    default:
      return json_quote(q.text(col));
  }
}

std::string to_csv(sql::Statement& q) {
  std::string out;
  for (int c = 0; c < q.columns(); ++c) out += (c ? "," : "") + csv_field(q.column_name(c));
  out += '\n';
  while (q.step()) {
    for (int c = 0; c < q.columns(); ++c) out += (c ? "," : "") + csv_cell(q, c);
    out += '\n';
  }
  return out;
}

std::string to_json(sql::Statement& q) {
  std::string out = "[";
  for (bool first = true; q.step(); first = false) {
    out += first ? "\n  {" : ",\n  {";
    for (int c = 0; c < q.columns(); ++c)
      out += fmt::format("{}{}: {}", c ? ", " : "", json_quote(q.column_name(c)), json_cell(q, c));
    out += "}";
  }
  return out + (out.size() > 1 ? "\n]\n" : "]\n");
}

}  // namespace

std::string export_study(ResultsDb& db, const std::string& study, TableFormat format) {
  auto q = db.connection().prepare(
      fmt::format("SELECT * FROM {} ORDER BY idx", sql::quote_identifier(study_view_name(study))));
  return format == TableFormat::csv ? to_csv(q) : to_json(q);
}

std::optional<std::string> export_timeseries(ResultsDb& db, const std::string& job) {
  sql::Connection& c = db.connection();
  auto q = c.prepare(
      "SELECT t.columns_json, t.data FROM timeseries t JOIN jobs j ON j.id = t.job WHERE j.hash = ?");
  q.bind(1, job);
  if (!q.step()) return std::nullopt;
  std::vector<std::string> columns;
  try {
    columns = json_strings(q.text(0));
  } catch (const std::invalid_argument&) {
  }
  const std::string_view data = q.blob(1);
  // store() writes whole rows of columns.size() doubles; anything else was changed since.
  if (columns.empty() || data.size() % (sizeof(double) * columns.size()) != 0)
    throw sql::Error(fmt::format(
        "{}: the stored time series of job {} is damaged: {} columns and {} bytes of data, "
        "expected at least one column and whole rows of 8 bytes per column",
        c.path(), job, columns.size(), data.size()));
  std::string out;
  for (size_t i = 0; i < columns.size(); ++i) out += (i ? "," : "") + csv_field(columns[i]);
  out += '\n';
  for (size_t i = 0; i < data.size() / sizeof(double); ++i) {
    double x;
    std::memcpy(&x, data.data() + i * sizeof x, sizeof x);
    out += fmt::format("{}{}", x, (i + 1) % columns.size() ? ',' : '\n');
  }
  return out;
}

}  // namespace cyclo
