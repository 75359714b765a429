// The little JSON the results database writes and reads itself: arrays of strings.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace cyclo {

// A JSON string literal, with quotes and escapes.
std::string json_quote(std::string_view text);
// A JSON array of strings.
std::string json_array(std::span<const std::string> items);
// The strings of a JSON array of strings as json_array() writes them; throws
// std::invalid_argument on anything else.
std::vector<std::string> json_strings(std::string_view json);

}  // namespace cyclo
