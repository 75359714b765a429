// Deterministic elementary functions (MODEL.md §9).
//
// glibc picks code paths for sin, cos, atan2, exp, log and pow by CPU features, so two
// x86-64 machines may differ in the last bit, and this model turns one ulp into a different
// torque ripple within a fraction of a second. Everything that computes a stored or hashed
// number therefore uses only IEEE-754 basic operations and sqrt (exactly rounded
// everywhere) plus the functions here, which are built from them alone and are accurate to
// about 1 ulp. Same idea as Box2D v3's b2ComputeCosSin / b2Atan2, at double precision.
#pragma once

namespace cyclo::dm {

double sin(double x);
double cos(double x);
void sincos(double x, double* s, double* c);
double atan(double x);
double atan2(double y, double x);
double exp(double x);
double log(double x);
// x^y for x >= 0; exact special cases (y = 0, 1, 0.5, 1.5, 2, integers) go through basic
// operations and sqrt; otherwise exp(y log x).
// The fast paths, exactly: y = 0 -> 1, 1 -> x, 0.5 -> sqrt(x), 1.5 -> x*sqrt(x), 2 -> x*x,
// 2.5 -> x*x*sqrt(x), 3 -> x*x*x, 4 -> (x*x)*(x*x), -1 -> 1/x, -2 -> 1/(x*x). Other
// integers (|y| < 2^31) by binary powering in double-double, rounded once (exact whenever
// x^y is a double, e.g. 10^5); any other y by exp(y log x) in double-double (~0.5 ulp).
double pow(double x, double y);

inline constexpr double pi = 3.141592653589793238462643383279502884;

}  // namespace cyclo::dm
