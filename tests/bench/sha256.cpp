// Throughput of Sha256 on rows like a run's time series (330 doubles a step), with the
// SHA-NI block function (where the CPU has it) and the portable one: `bench_sha256 [MB]`.
#include "engine/sha256.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

double mb_per_s(size_t rows, std::string& hex) {
  std::vector<double> row(330, 1.2345);
  const auto start = std::chrono::steady_clock::now();
  cyclo::Sha256 h;
  for (size_t i = 0; i < rows; ++i) {
    row[0] = double(i);
    h.update(row.data(), row.size() * sizeof(double));
  }
  hex = h.hex();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return rows * row.size() * sizeof(double) / s / 1e6;
}

}  // namespace

int main(int argc, char** argv) {
  const double mb = argc > 1 ? std::max(1.0, std::atof(argv[1])) : 132;
  const size_t rows = size_t(mb * 1e6 / (330 * sizeof(double)));
  std::string fast_hex, portable_hex;
  const double fast = mb_per_s(rows, fast_hex);
  cyclo::detail::sha256_force_portable(true);
  const double portable = mb_per_s(rows, portable_hex);
  cyclo::detail::sha256_force_portable(false);
  std::printf("sha256 over %.0f MB: %s %.0f MB/s, portable %.0f MB/s (%.1fx), digests %s\n",
              mb, cyclo::detail::sha256_fast_path_available() ? "SHA-NI" : "default (no SHA-NI)",
              fast, portable, fast / portable, fast_hex == portable_hex ? "equal" : "DIFFER");
  return fast_hex == portable_hex ? 0 : 1;
}
