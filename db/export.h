// A study's results, or one stored time series, as a file for other tools: CSV with a
// header row, or JSON (an array of objects). Numbers are written in shortest round-trip
// form, so reading them back gives the stored bits; NULL is an empty CSV field or null.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace cyclo {

class ResultsDb;

enum class TableFormat { csv, json };

// The study's view (which must exist), one row per job in index order.
std::string export_study(ResultsDb& db, const std::string& study, TableFormat format);
// The statistics view s_<study> of a study with members, one row per design point;
// nullopt when the study has no such view (no members).
std::optional<std::string> export_statistics(ResultsDb& db, const std::string& study,
                                             TableFormat format);
// A job's stored time series as CSV (its columns as header); nullopt when it has none,
// sql::Error when it is damaged (decode_series).
std::optional<std::string> export_timeseries(ResultsDb& db, const std::string& job);

namespace sql {
class Connection;
}

// A stored time series: its channel names and its rows, one after the other.
struct Series {
  std::vector<std::string> columns;
  std::vector<double> values;  // row-major, columns.size() per row
};
// Decodes the timeseries table's columns_json and data of `job` as the writer stores them:
// a JSON array of channel names, t first, and whole rows of little-endian float64, one per
// column. sql::Error naming the database (c) and the job for anything else.
Series decode_series(sql::Connection& c, const std::string& job, const std::string& columns_json,
                     std::string_view data);
// The series as CSV: its columns as header, numbers in shortest round-trip form.
std::string series_csv(const Series& s);

}  // namespace cyclo
