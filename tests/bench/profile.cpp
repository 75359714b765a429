// Build time of the wheel profile per discretization and curvature method (paper case),
// median of several repetitions: `bench_profile [repetitions]`.
#include "engine/profile.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

namespace {

double build_ms(const cyclo::ProfileOptions& p, int repetitions) {
  std::vector<double> ms;
  for (int r = 0; r < repetitions; ++r) {
    const auto start = std::chrono::steady_clock::now();
    const cyclo::WheelProfile w = cyclo::build_profile(cyclo::GearboxOptions{}, p, 1.0);
    const auto stop = std::chrono::steady_clock::now();
    if (w.size() != p.points) std::abort();  // keeps the build from being optimized away
    ms.push_back(std::chrono::duration<double, std::milli>(stop - start).count());
  }
  std::nth_element(ms.begin(), ms.begin() + ms.size() / 2, ms.end());
  return ms[ms.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  using namespace cyclo;
  const int repetitions = argc > 1 ? std::max(1, std::atoi(argv[1])) : 5;
  std::printf("build_profile, paper case, median of %d [ms]\n", repetitions);
  std::printf("%-12s %-9s %10s %10s\n", "discretize", "curvature", "N=4000", "N=64000");
  for (auto d :
       {Discretization::parametric, Discretization::arc_length, Discretization::adaptive}) {
    for (auto c : {CurvatureMethod::fd, CurvatureMethod::analytic}) {
      ProfileOptions p;
      p.discretization = d;
      p.curvature = c;
      std::printf("%-12s %-9s", enum_name(d).data(), enum_name(c).data());
      for (int n : {4000, 64000}) {
        p.points = n;
        std::printf(" %10.2f", build_ms(p, repetitions));
      }
      std::printf("\n");
    }
  }
}
