// SHA-256 (FIPS 180-4), for job identities and the hash of a run's whole time series.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace cyclo {

class Sha256 {
 public:
  Sha256();
  void update(const void* data, size_t size);
  void update(std::string_view s) { update(s.data(), s.size()); }
  void update(double v) { update(&v, sizeof v); }
  std::array<uint8_t, 32> digest();  // finishes; the object must not be updated after
  std::string hex();                 // digest() as 64 lowercase hex digits

 private:
  std::array<uint32_t, 8> h_;
  std::array<uint8_t, 64> buf_{};
  size_t used_ = 0;
  uint64_t bytes_ = 0;
};

namespace detail {
// For tests and benchmarks only: force the portable block function even where the CPU has
// the SHA extensions, and whether this CPU has them (the fast path is then the default).
void sha256_force_portable(bool on);
bool sha256_fast_path_available();
}  // namespace detail

inline std::string sha256_hex(std::string_view s) {
  Sha256 h;
  h.update(s);
  return h.hex();
}

}  // namespace cyclo
