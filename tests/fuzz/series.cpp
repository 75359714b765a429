// libFuzzer target: a stored time series (db/export.h) decoded and written as CSV, as
// `cyclo export --timeseries` does. The input's first line is the columns_json text, the rest
// the data BLOB. Passes when the series decodes or sql::Error says it is damaged (which the
// command reports as bad input, exit 2); anything else is a bug.
#include <cstdint>
#include <string>
#include <string_view>

#include "db/export.h"
#include "db/sqlite.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static cyclo::sql::Connection db(":memory:", cyclo::sql::Open::create);  // for its JSON
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const size_t newline = std::min(input.find('\n'), input.size());
  const std::string columns(input.substr(0, newline));
  const std::string_view blob = newline < input.size() ? input.substr(newline + 1) : "";
  try {
    cyclo::series_csv(cyclo::decode_series(db, "fuzz", columns, blob));
  } catch (const cyclo::sql::Error&) {
  }
  return 0;
}
