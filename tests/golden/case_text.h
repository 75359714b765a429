// A resolved case as plain text, one "KEY VALUE" line per case key in for_each_key order:
// numbers in shortest round-trip form (reading them back gives the same bits), enums by
// name, `null` for an unset option, a window as two numbers. golden_jobs writes the jobs of
// a study this way on the host, so that golden_engine, which is the engine alone (no YAML,
// no SQLite) and can be cross-built, runs exactly those cases.
#pragma once

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <charconv>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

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
    else if constexpr (std::is_same_v<T, PerSleeve>)
      out += fmt::format("{} {} {}\n", key, v.values.size(), fmt::join(v.values, " "));
    else if constexpr (std::is_same_v<T, TimeProfile>)
      out += fmt::format("{} {} {} {} {} {} {} {} {} {} {}\n", key, static_cast<int>(v.shape),
                         v.value, v.transition, v.mean, v.amplitude, v.frequency, v.phase,
                         v.t.size(), fmt::join(v.t, " "), fmt::join(v.v, " "));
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
  // The numbers of a list, separated by spaces (an empty list leaves two together).
  auto numbers = [&](std::string_view text) {
    std::vector<double> out;
    for (size_t start = 0; start < text.size();) {
      size_t end = text.find(' ', start);
      if (end == std::string_view::npos) end = text.size();
      if (end > start) number(text.substr(start, end - start), out.emplace_back());
      start = end + 1;
    }
    return out;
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
    } else if constexpr (std::is_same_v<T, PerSleeve>) {
      std::vector<double> x = numbers(text);
      if (x.empty() || x[0] != static_cast<double>(x.size() - 1))
        throw std::runtime_error(fmt::format("{}: expected a count and its values", key));
      v.values.assign(x.begin() + 1, x.end());
    } else if constexpr (std::is_same_v<T, TimeProfile>) {
      const std::vector<double> x = numbers(text);
      if (x.size() < 8 || x.size() != 8 + 2 * static_cast<size_t>(x[7]) ||
          x[0] < 0 || x[0] >= static_cast<double>(shape_names().size()))
        throw std::runtime_error(fmt::format("{}: expected a time profile", key));
      v.shape = static_cast<TimeProfile::Shape>(static_cast<int>(x[0]));
      v.value = x[1], v.transition = x[2], v.mean = x[3], v.amplitude = x[4];
      v.frequency = x[5], v.phase = x[6];
      const size_t n = static_cast<size_t>(x[7]);
      v.t.assign(x.begin() + 8, x.begin() + 8 + n);
      v.v.assign(x.begin() + 8 + n, x.end());
    } else {
      number(text, v);
    }
  });
  return c;
}

}  // namespace cyclo::golden
