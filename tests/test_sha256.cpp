// Sha256 against the FIPS 180-4 / NIST test vectors, split updates against one update, and
// the SHA-NI block function against the portable one (the same digests by construction).
#include "engine/sha256.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace {

using cyclo::Sha256;
using cyclo::sha256_hex;

std::string hex_of(const void* data, size_t size) {
  Sha256 h;
  h.update(data, size);
  return h.hex();
}

// Runs f with the portable path forced, then restores the default (fast where available).
template <class F>
auto portable(F f) {
  cyclo::detail::sha256_force_portable(true);
  auto r = f();
  cyclo::detail::sha256_force_portable(false);
  return r;
}

void expect_vectors() {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256_hex("abcdefghbcdefghicdefghijdefghijkefghijklfghijklmghijklmnhijklmno"
                       "ijklmnopjklmnopqklmnopqrlmnopqrsmnopqrstnopqrstu"),
            "cf5b16a778af8380036ce59e7b0492370b249b11e8f07a51afac45037afee9d1");
  const std::string million(1000000, 'a');
  EXPECT_EQ(sha256_hex(million),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  Sha256 byte_by_byte;
  for (char c : million) byte_by_byte.update(&c, 1);
  EXPECT_EQ(byte_by_byte.hex(),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, NistVectors) {
  if (!cyclo::detail::sha256_fast_path_available())
    std::printf("note: no SHA-NI on this CPU, only the portable path is tested\n");
  expect_vectors();
}

TEST(Sha256, NistVectorsPortable) {
  portable([] {
    expect_vectors();
    return 0;
  });
}

TEST(Sha256, SplitUpdatesMatchOneUpdate) {
  std::string msg;
  for (int i = 0; i < 200; ++i) msg += char('a' + i % 26);
  for (size_t len : {size_t(0), size_t(1), size_t(63), size_t(64), size_t(65), size_t(130),
                     size_t(200)}) {
    const std::string whole = sha256_hex(std::string_view(msg).substr(0, len));
    for (size_t cut = 0; cut <= 130 && cut <= len; ++cut) {
      Sha256 h;
      h.update(msg.data(), cut);
      h.update(msg.data() + cut, len - cut);
      ASSERT_EQ(h.hex(), whole) << "len " << len << " cut " << cut;
    }
  }
}

TEST(Sha256, FastAndPortablePathsAgree) {
  std::mt19937_64 rng(20240601);  // raw bits: the same data on every machine
  std::vector<uint8_t> data(70000);
  for (auto& b : data) b = uint8_t(rng());
  std::vector<size_t> lengths;
  for (size_t n = 0; n <= 300; ++n) lengths.push_back(n);
  for (size_t n : {1000, 4095, 4096, 4097, 65536, 70000}) lengths.push_back(n);
  for (size_t len : lengths) {
    const std::string fast = hex_of(data.data(), len);
    ASSERT_EQ(portable([&] { return hex_of(data.data(), len); }), fast) << "len " << len;
    // Uneven pieces: partial buffers followed by runs of several whole blocks.
    Sha256 h;
    for (size_t at = 0; at < len;) {
      const size_t n = std::min<size_t>(len - at, rng() % 300);
      h.update(data.data() + at, n);
      at += n;
    }
    ASSERT_EQ(h.hex(), fast) << "len " << len << " in pieces";
  }
}

}  // namespace
