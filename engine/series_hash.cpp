#include "engine/series_hash.h"

// Header-only use of Debian's libxxhash-dev, so that the cross builds (aarch64) need no
// library of their architecture. XXH3's output does not depend on the SIMD path taken.
#define XXH_INLINE_ALL
#include <xxhash.h>

#include <stdexcept>

namespace cyclo {

struct SeriesHash::State {
  XXH3_state_t xxh;
};

SeriesHash::SeriesHash() : state_(std::make_unique<State>()) {
  if (XXH3_128bits_reset(&state_->xxh) != XXH_OK) throw std::runtime_error("XXH3 reset failed");
}

SeriesHash::~SeriesHash() = default;

void SeriesHash::update(const void* data, size_t size) {
  XXH3_128bits_update(&state_->xxh, data, size);
}

std::string SeriesHash::hex() const {
  XXH128_canonical_t c;
  XXH128_canonicalFromHash(&c, XXH3_128bits_digest(&state_->xxh));
  static const char digits[] = "0123456789abcdef";
  std::string out;
  for (unsigned char b : c.digest) {
    out += digits[b >> 4];
    out += digits[b & 15];
  }
  return out;
}

}  // namespace cyclo
