// A resolved case as plain text, one "KEY VALUE" line per case key in for_each_key order:
// numbers in shortest round-trip form (reading them back gives the same bits), enums by
// name, `null` for an unset option, a window as two numbers. golden_jobs writes the jobs of
// a study this way on the host, so that golden_engine, which is the engine alone (no YAML,
// no SQLite) and can be cross-built, runs exactly those cases.
#pragma once

#include <fmt/format.h>

#include <charconv>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "engine/case.h"

namespace cyclo::golden {

inline std::string case_text(const Case& c) {
  std::string out;
  for_each_key(c, [&](std::string_view key, const auto& v) {
    using T = std::decay_t<decltype(v)>;
    if constexpr (std::is_enum_v<T>)
      out += fmt::format("{} {}\n", key, enum_name(v));
    else if constexpr (std::is_same_v<T, std::optional<double>>)
      out += v ? fmt::format("{} {}\n", key, *v) : fmt::format("{} null\n", key);
    else if constexpr (std::is_same_v<T, std::array<double, 2>>)
      out += fmt::format("{} {} {}\n", key, v[0], v[1]);
    else
      out += fmt::format("{} {}\n", key, v);
  });
  return out;
}

// The case of `values` (key -> the text after "KEY "); every key must be there.
inline Case case_from_text(const std::map<std::string, std::string, std::less<>>& values) {
  auto number = [](std::string_view text, auto& x) {
    const auto r = std::from_chars(text.data(), text.data() + text.size(), x);
    if (r.ec != std::errc() || r.ptr != text.data() + text.size())
      throw std::runtime_error(fmt::format("expected a number, got '{}'", text));
  };
  Case c;
  for_each_key(c, [&](std::string_view key, auto& v) {
    const auto it = values.find(key);
    if (it == values.end()) throw std::runtime_error(fmt::format("no value of {}", key));
    const std::string_view text = it->second;
    using T = std::decay_t<decltype(v)>;
    if constexpr (std::is_enum_v<T>) {
      const auto names = enum_names(T{});
      size_t i = 0;
      while (i < names.size() && names[i] != text) ++i;
      if (i == names.size())
        throw std::runtime_error(fmt::format("{}: unknown value '{}'", key, text));
      v = static_cast<T>(i);
    } else if constexpr (std::is_same_v<T, std::optional<double>>) {
      if (text == "null") {
        v.reset();
      } else {
        double x;
        number(text, x);
        v = x;
      }
    } else if constexpr (std::is_same_v<T, std::array<double, 2>>) {
      const size_t space = text.find(' ');
      number(text.substr(0, space), v[0]);
      number(space == std::string_view::npos ? "" : text.substr(space + 1), v[1]);
    } else {
      number(text, v);
    }
  });
  return c;
}

}  // namespace cyclo::golden
