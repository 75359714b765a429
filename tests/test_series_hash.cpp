// The series fingerprint's hash against the reference implementation's values (xxhsum -H2
// of Debian's xxhash package) and its use: a run's fingerprint follows its trajectory.
#include <gtest/gtest.h>

#include <string>

#include "engine/series_hash.h"

namespace cyclo {
namespace {

std::string hash_of(const std::string& text, size_t pieces) {
  SeriesHash h;
  const size_t n = text.size() / pieces;
  for (size_t i = 0; i < pieces; ++i)
    h.update(text.data() + i * n, i + 1 == pieces ? text.size() - i * n : n);
  return h.hex();
}

TEST(SeriesHash, ReferenceValues) {
  EXPECT_EQ(hash_of("", 1), "99aa06d3014798d86001c324468d497f");
  EXPECT_EQ(hash_of("abc", 1), "06b05ab6733a618578af5f94892f3950");
}

TEST(SeriesHash, StreamingEqualsOneUpdate) {
  std::string text;
  for (int i = 0; i < 5000; ++i) text += static_cast<char>(i * 31 + 7);
  EXPECT_EQ(hash_of(text, 1), hash_of(text, 7));
  EXPECT_EQ(hash_of(text, 1), hash_of(text, 4999));
  const std::string before = hash_of(text, 1);
  text[2500] ^= 1;  // one bit
  EXPECT_NE(hash_of(text, 1), before);
}

}  // namespace
}  // namespace cyclo
