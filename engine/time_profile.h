// Loads and drive speeds that change with time (case.h TimeProfile, MODEL.md §11): the
// value at t, its rate and its integral from 0, in closed form (the driver is enforced at
// acceleration level and prescribes the angle as well, so a speed profile needs all three).
#pragma once

#include "engine/case.h"

namespace cyclo {

struct ProfileValue {
  double integral = 0.0;  // from 0 to t [value s]
  double value = 0.0;
  double rate = 0.0;      // d value / dt [value/s]; a step of no duration has none
};

// Only basic IEEE-754 operations and cyclo::dm (MODEL.md §9). t >= 0 [s].
ProfileValue evaluate(const TimeProfile& p, double t);

}  // namespace cyclo
