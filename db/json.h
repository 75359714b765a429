// The little JSON the results database writes itself (it reads JSON back through SQLite's
// json_each and json_extract).
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace cyclo {

namespace sql {
class Connection;
}

// A JSON string literal, with quotes and escapes.
std::string json_quote(std::string_view text);
// A JSON array of strings.
std::string json_array(std::span<const std::string> items);
// The strings of a JSON array (parsed by SQLite's json_each).
std::vector<std::string> json_strings(sql::Connection& db, const std::string& json);

}  // namespace cyclo
