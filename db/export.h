// A study's results, or one stored time series, as a file for other tools: CSV with a
// header row, or JSON (an array of objects). Numbers are written in shortest round-trip
// form, so reading them back gives the stored bits; NULL is an empty CSV field or null.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace cyclo {

class ResultsDb;

enum class TableFormat { csv, json };

// The study's view (which must exist), one row per job in index order.
std::string export_study(ResultsDb& db, const std::string& study, TableFormat format);
// A job's stored time series as CSV (its columns as header); nullopt when it has none,
// sql::Error when its stored shape is damaged (no columns, or a partial row).
std::optional<std::string> export_timeseries(ResultsDb& db, const std::string& job);

}  // namespace cyclo
