#include "db/json.h"

#include <fmt/format.h>

#include <cctype>
#include <stdexcept>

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

std::vector<std::string> json_strings(std::string_view json) {
  std::vector<std::string> out;
  size_t i = 0;
  auto fail = [&] { throw std::invalid_argument("not a JSON array of strings: " + std::string(json.substr(0, 80))); };
  auto skip_space = [&] {
    while (i < json.size() && (json[i] == ' ' || json[i] == '\n' || json[i] == '\t')) ++i;
  };
  skip_space();
  if (i >= json.size() || json[i++] != '[') fail();
  skip_space();
  if (i < json.size() && json[i] == ']') return out;
  for (;;) {
    skip_space();
    if (i >= json.size() || json[i++] != '"') fail();
    std::string item;
    while (i < json.size() && json[i] != '"') {
      char ch = json[i++];
      if (ch == '\\') {
        if (i >= json.size()) fail();
        const char e = json[i++];
        if (e == 'n') ch = '\n';
        else if (e == 't') ch = '\t';
        else if (e == 'u') {
          if (i + 4 > json.size()) fail();
          unsigned code = 0;
          for (int k = 0; k < 4; ++k) {
            const char h = json[i++];
            code = code * 16 + static_cast<unsigned>(std::isdigit(static_cast<unsigned char>(h)) ? h - '0' : (h | 32) - 'a' + 10);
          }
          if (code >= 0x80) fail();  // json_quote escapes control characters only
          ch = static_cast<char>(code);
        } else {
          ch = e;
        }
      }
      item += ch;
    }
    if (i >= json.size()) fail();
    ++i;
    out.push_back(std::move(item));
    skip_space();
    if (i < json.size() && json[i] == ',') { ++i; continue; }
    if (i < json.size() && json[i] == ']') return out;
    fail();
  }
}

}  // namespace cyclo
