// Progress of a study on stderr: a bar redrawn in place when stderr is a terminal, plain
// log lines every half minute otherwise.
#pragma once

#include <chrono>

namespace cyclo {

class Progress {
 public:
  explicit Progress(long long total);
  void update(long long done, long long diverged, long long failed);
  void set_total(long long total) { total_ = total; }
  void finish();

 private:
  long long total_;
  bool tty_;
  std::chrono::steady_clock::time_point start_, last_;
  long long finished_ = 0;
  bool drawn_ = false;
};

}  // namespace cyclo
