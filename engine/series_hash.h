// XXH3-128 of a run's steps: the series fingerprint (series_fingerprint_method()). It
// detects drift between builds, it does not resist an attacker, so a fast
// non-cryptographic hash is enough (SHA-256 of every channel cost 16% of a run).
#pragma once

#include <cstddef>
#include <memory>
#include <string>

namespace cyclo {

class SeriesHash {
 public:
  SeriesHash();
  ~SeriesHash();
  SeriesHash(const SeriesHash&) = delete;
  SeriesHash& operator=(const SeriesHash&) = delete;
  void update(const void* data, size_t size);
  std::string hex() const;  // 32 lowercase hex digits, XXH3-128's canonical (big-endian) form

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace cyclo
