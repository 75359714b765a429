// splitmix64's output function (Steele, Lea & Flood 2014): a cheap, well-mixed 64-bit
// hash step, for the study's pseudo-random draws and the nightly check's sampling. Its
// values decide which jobs a study holds, so it must never change.
#pragma once

#include <cstdint>

namespace cyclo {

constexpr uint64_t splitmix64(uint64_t z) {
  z += 0x9e3779b97f4a7c15ull;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

}  // namespace cyclo
