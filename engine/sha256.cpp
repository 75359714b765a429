// SHA-256 (FIPS 180-4).
//
// Design: update() buffers a partial block and hands every run of complete 64-byte blocks
// to one multi-block compression function, chosen once at run time: the x86 SHA extensions
// (SHA-NI, ~5x faster) when cpuid reports SHA, SSE4.1 and SSSE3, else the portable C++ one.
// The SHA-NI function is compiled with __attribute__((target(...))) so the project's
// portable flags (no -march) stay as they are and the binary still runs on any x86-64.
// SHA-256 is exact integer arithmetic, so both paths give the same digest by construction;
// tests/test_sha256.cpp checks that, and detail::sha256_force_portable() is its switch.
#include "engine/sha256.h"

#include <algorithm>
#include <atomic>
#include <cstring>

#if defined(__x86_64__)
#include <cpuid.h>
#include <immintrin.h>
#define CYCLO_SHA_NI 1
#endif

namespace cyclo {
namespace {

alignas(16) constexpr uint32_t kRound[64] = {
    0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4,
    0xab1c5ed5, 0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe,
    0x9bdc06a7, 0xc19bf174, 0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f,
    0x4a7484aa, 0x5cb0a9dc, 0x76f988da, 0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7,
    0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967, 0x27b70a85, 0x2e1b2138, 0x4d2c6dfc,
    0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85, 0xa2bfe8a1, 0xa81a664b,
    0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070, 0x19a4c116,
    0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
    0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7,
    0xc67178f2};

constexpr uint32_t rotr(uint32_t x, int n) { return (x >> n) | (x << (32 - n)); }

using BlocksFn = void (*)(uint32_t* h, const uint8_t* p, size_t n);

// n consecutive 64-byte blocks at p into the state h[8].
void blocks_portable(uint32_t* h_, const uint8_t* p, size_t n) {
  for (; n > 0; --n, p += 64) {
    uint32_t w[64];
    for (int i = 0; i < 16; ++i)
      w[i] = uint32_t(p[4 * i]) << 24 | uint32_t(p[4 * i + 1]) << 16 |
             uint32_t(p[4 * i + 2]) << 8 | uint32_t(p[4 * i + 3]);
    for (int i = 16; i < 64; ++i) {
      uint32_t s0 = rotr(w[i - 15], 7) ^ rotr(w[i - 15], 18) ^ (w[i - 15] >> 3);
      uint32_t s1 = rotr(w[i - 2], 17) ^ rotr(w[i - 2], 19) ^ (w[i - 2] >> 10);
      w[i] = w[i - 16] + s0 + w[i - 7] + s1;
    }
    uint32_t a = h_[0], b = h_[1], c = h_[2], d = h_[3], e = h_[4], f = h_[5], g = h_[6],
             h = h_[7];
    for (int i = 0; i < 64; ++i) {
      uint32_t t1 = h + (rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25)) + ((e & f) ^ (~e & g)) +
                    kRound[i] + w[i];
      uint32_t t2 = (rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22)) + ((a & b) ^ (a & c) ^ (b & c));
      h = g, g = f, f = e, e = d + t1, d = c, c = b, b = a, a = t1 + t2;
    }
    h_[0] += a, h_[1] += b, h_[2] += c, h_[3] += d, h_[4] += e, h_[5] += f, h_[6] += g,
        h_[7] += h;
  }
}

#ifdef CYCLO_SHA_NI
// The same with the SHA extensions. The instructions keep the state as ABEF and CDGH
// halves; sha256rnds2 does two rounds, sha256msg1/msg2 extend the message schedule.
__attribute__((target("sha,sse4.1,ssse3"))) void blocks_shani(uint32_t* h, const uint8_t* p,
                                                             size_t n) {
  const __m128i bswap = _mm_set_epi64x(0x0c0d0e0f08090a0bULL, 0x0405060700010203ULL);
  auto load = [](const void* q) { return _mm_loadu_si128(static_cast<const __m128i*>(q)); };
  __m128i t = _mm_shuffle_epi32(load(h), 0xB1);        // CDAB
  __m128i s1 = _mm_shuffle_epi32(load(h + 4), 0x1B);  // EFGH
  __m128i s0 = _mm_alignr_epi8(t, s1, 8);             // ABEF
  s1 = _mm_blend_epi16(s1, t, 0xF0);                  // CDGH
  for (; n > 0; --n, p += 64) {
    const __m128i s0_in = s0, s1_in = s1;
    __m128i m[4];  // the last 16 words of the message schedule, 4 per register
    for (int i = 0; i < 4; ++i) m[i] = _mm_shuffle_epi8(load(p + 16 * i), bswap);
#pragma GCC unroll 16
    for (int r = 0; r < 16; ++r) {  // rounds 4r .. 4r+3
      __m128i k = _mm_add_epi32(m[r & 3], load(&kRound[4 * r]));
      s1 = _mm_sha256rnds2_epu32(s1, s0, k);
      s0 = _mm_sha256rnds2_epu32(s0, s1, _mm_shuffle_epi32(k, 0x0E));
      if (r < 12) {  // W[t] = s1(W[t-2]) + W[t-7] + s0(W[t-15]) + W[t-16] for t = 4r+16..
        __m128i w = _mm_sha256msg1_epu32(m[r & 3], m[(r + 1) & 3]);
        w = _mm_add_epi32(w, _mm_alignr_epi8(m[(r + 3) & 3], m[(r + 2) & 3], 4));
        m[r & 3] = _mm_sha256msg2_epu32(w, m[(r + 3) & 3]);
      }
    }
    s0 = _mm_add_epi32(s0, s0_in);
    s1 = _mm_add_epi32(s1, s1_in);
  }
  t = _mm_shuffle_epi32(s0, 0x1B);   // FEBA
  s1 = _mm_shuffle_epi32(s1, 0xB1);  // DCHG
  _mm_storeu_si128(reinterpret_cast<__m128i*>(h), _mm_blend_epi16(t, s1, 0xF0));  // DCBA
  _mm_storeu_si128(reinterpret_cast<__m128i*>(h + 4), _mm_alignr_epi8(s1, t, 8));  // HGFE
}

bool cpu_has_sha_ni() {
  unsigned a, b, c, d;
  if (!__get_cpuid(1, &a, &b, &c, &d)) return false;
  const bool ssse3 = c & bit_SSSE3, sse41 = c & bit_SSE4_1;
  if (!__get_cpuid_count(7, 0, &a, &b, &c, &d)) return false;
  return ssse3 && sse41 && (b & (1u << 29));  // leaf 7 EBX bit 29: SHA
}
#endif

BlocksFn fast_blocks() {  // nullptr without SHA-NI; decided once
#ifdef CYCLO_SHA_NI
  static const BlocksFn f = cpu_has_sha_ni() ? blocks_shani : nullptr;
  return f;
#else
  return nullptr;
#endif
}

std::atomic<bool> force_portable{false};

void blocks(uint32_t* h, const uint8_t* p, size_t n) {
  static const BlocksFn fast = fast_blocks();
  (fast && !force_portable.load(std::memory_order_relaxed) ? fast : blocks_portable)(h, p, n);
}

}  // namespace

namespace detail {
void sha256_force_portable(bool on) { force_portable = on; }
bool sha256_fast_path_available() { return fast_blocks() != nullptr; }
}  // namespace detail

Sha256::Sha256()
    : h_{0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a, 0x510e527f, 0x9b05688c, 0x1f83d9ab,
         0x5be0cd19} {}

void Sha256::update(const void* data, size_t size) {
  if (size == 0) return;  // data may then be nullptr
  auto p = static_cast<const uint8_t*>(data);
  bytes_ += size;
  if (used_ > 0) {  // complete the buffered block first
    size_t n = std::min(size, buf_.size() - used_);
    std::memcpy(buf_.data() + used_, p, n);
    used_ += n, p += n, size -= n;
    if (used_ < buf_.size()) return;
    blocks(h_.data(), buf_.data(), 1);
    used_ = 0;
  }
  if (size >= 64) {  // all complete blocks straight from the caller's memory
    blocks(h_.data(), p, size / 64);
    p += size / 64 * 64, size %= 64;
  }
  std::memcpy(buf_.data(), p, size);
  used_ = size;
}

std::array<uint8_t, 32> Sha256::digest() {
  uint64_t bits = bytes_ * 8;
  uint8_t pad[72] = {0x80};  // 0x80, zeros up to 56 mod 64, then the length in bits
  size_t n = (used_ < 56 ? 56 : 120) - used_;
  for (int i = 0; i < 8; ++i) pad[n + i] = uint8_t(bits >> (56 - 8 * i));
  update(pad, n + 8);
  std::array<uint8_t, 32> out;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 4; ++j) out[4 * i + j] = uint8_t(h_[i] >> (24 - 8 * j));
  return out;
}

std::string Sha256::hex() {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string s;
  for (uint8_t b : digest()) {
    s += kHex[b >> 4];
    s += kHex[b & 15];
  }
  return s;
}

}  // namespace cyclo
