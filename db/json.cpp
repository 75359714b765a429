#include "db/json.h"

#include <fmt/format.h>

#include "db/sqlite.h"

namespace cyclo {

std::string json_quote(std::string_view text) {
  std::string out = "\"";
  for (char ch : text) {
    const auto u = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\')
      out += {'\\', ch};
    else if (ch == '\n')
      out += "\\n";
    else if (u < 0x20)
      out += fmt::format("\\u{:04x}", u);
    else
      out += ch;
  }
  return out + "\"";
}

std::string json_array(std::span<const std::string> items) {
  std::string out = "[";
  for (const auto& item : items) out += (out.size() > 1 ? "," : "") + json_quote(item);
  return out + "]";
}

std::vector<std::string> json_strings(sql::Connection& db, const std::string& json) {
  auto q = db.prepare("SELECT value FROM json_each(?)");
  q.bind(1, json);
  std::vector<std::string> out;
  while (q.step()) out.push_back(q.text(0));
  return out;
}

}  // namespace cyclo
