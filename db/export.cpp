#include "db/export.h"

#include <fmt/format.h>

#include <bit>
#include <cmath>
#include <cstring>

#include "db/json.h"
#include "db/results.h"
#include "db/schema.h"
#include "db/sqlite.h"
#include "db/statistics_view.h"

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

std::optional<std::string> export_statistics(ResultsDb& db, const std::string& study,
                                             TableFormat format) {
  const std::string view = statistics_view_name(study);
  if (stored_sql(db.connection(), view).empty()) return std::nullopt;
  auto q = db.connection().prepare("SELECT * FROM " + sql::quote_identifier(view));
  return format == TableFormat::csv ? to_csv(q) : to_json(q);
}

std::optional<std::string> export_timeseries(ResultsDb& db, const std::string& job) {
  sql::Connection& c = db.connection();
  auto q = c.prepare(
      "SELECT t.columns_json, t.data FROM timeseries t JOIN jobs j ON j.id = t.job WHERE j.hash = ?");
  q.bind(1, job);
  if (!q.step()) return std::nullopt;
  return series_csv(decode_series(c, job, q.text(0), q.blob(1)));
}

Series decode_series(sql::Connection& c, const std::string& job, const std::string& columns_json,
                     std::string_view data) {
  static_assert(std::endian::native == std::endian::little, "the blob holds little-endian doubles");
  auto damaged = [&](const std::string& what) {
    return sql::Error(fmt::format("{}: the stored time series of job {} is damaged: {}", c.path(),
                                  job, what));
  };
  // CASE evaluates lazily, so that json_type never sees malformed JSON (an SQL error).
  auto q = c.prepare(
      "SELECT CASE WHEN NOT json_valid(?1) THEN 'not JSON' WHEN json_type(?1) <> 'array' "
      "THEN 'not a JSON array' WHEN EXISTS (SELECT 1 FROM json_each(?1) WHERE type <> 'text') "
      "THEN 'not all strings' END");
  q.bind(1, columns_json);
  q.step();
  if (!q.is_null(0)) throw damaged("its column names are " + q.text(0));
  Series s;
  s.columns = json_strings(columns_json);
  // The writer stores t and whole rows of the channels asked for.
  if (s.columns.empty() || s.columns[0] != "t")
    throw damaged(fmt::format("its first column is {}, expected t",
                              s.columns.empty() ? "missing" : json_quote(s.columns[0])));
  if (data.size() % (sizeof(double) * s.columns.size()) != 0)
    throw damaged(fmt::format("{} columns and {} bytes of data, expected whole rows of 8 bytes "
                              "per column",
                              s.columns.size(), data.size()));
  s.values.resize(data.size() / sizeof(double));
  if (!data.empty()) std::memcpy(s.values.data(), data.data(), data.size());  // no rows: null
  return s;
}

std::string series_csv(const Series& s) {
  std::string out;
  for (size_t i = 0; i < s.columns.size(); ++i) out += (i ? "," : "") + csv_field(s.columns[i]);
  out += '\n';
  for (size_t i = 0; i < s.values.size(); ++i)
    out += fmt::format("{}{}", s.values[i], (i + 1) % s.columns.size() ? ',' : '\n');
  return out;
}

}  // namespace cyclo
