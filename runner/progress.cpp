#include "runner/progress.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cstdio>
#include <fmt/format.h>

namespace cyclo {

Progress::Progress(long long total)
    : total_(total),
      tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_(start_) {}

void Progress::update(long long done, long long diverged, long long failed) {
  finished_ = done + diverged + failed;
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double per_minute = elapsed > 0 ? 60.0 * static_cast<double>(finished_) / elapsed : 0;
  const double eta = finished_ > 0 ? elapsed * static_cast<double>(total_ - finished_) /
                                         static_cast<double>(finished_)
                                   : 0;
  const std::string counts =
      fmt::format("{}/{} jobs, {} diverged, {} failed, {:.1f} jobs/min, ETA {:.0f} s", finished_,
                  total_, diverged, failed, per_minute, eta);
  if (tty_) {
    constexpr int kWidth = 30;
    const int filled = total_ > 0 ? static_cast<int>(kWidth * finished_ / total_) : kWidth;
    fmt::print(stderr, "\r[{}{}] {}\033[K", std::string(static_cast<size_t>(filled), '#'),
               std::string(static_cast<size_t>(kWidth - filled), '.'), counts);
    std::fflush(stderr);
    drawn_ = true;
  } else if (now - last_ > std::chrono::seconds(30) || finished_ == total_) {
    spdlog::info("{}", counts);
    last_ = now;
  }
}

void Progress::finish() {
  if (drawn_) fmt::print(stderr, "\n");
}

}  // namespace cyclo
