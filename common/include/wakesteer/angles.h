/* Angle wrapping in degrees, for C99 and C++: the one definition the simulator, the controller and
 * the tests share (python/wakesteer/common/angles.py is its Python twin, the same operations).
 *
 *   wakesteer_wrap180_deg(x)  in [-180, 180): a difference of two directions (180 maps to -180)
 *   wakesteer_wrap360_deg(x)  in [0, 360):    a compass direction (-0 maps to +0)
 *
 * Both start from fmod(x, 360), which is exact (IEEE-754), and add or subtract 360 once:
 * wrap180 is then exact for every finite x (r - 360 for r in [180, 360) and r + 360 for r in
 * (-360, -180) are exact by Sterbenz's lemma), so an angle already in [-180, 180) comes back
 * bit for bit. wrap360 rounds only for x in (-180, 0) mod 360 (r + 360); where that rounds to 360
 * (x = -tiny) it returns 0, so the range holds. NaN and +-Inf give NaN. No allocation, no state. */
#ifndef WAKESTEER_ANGLES_H
#define WAKESTEER_ANGLES_H

#include <math.h>

static inline double wakesteer_wrap180_deg(double x) {
  double r = fmod(x, 360.0); /* (-360, 360), exact */
  if (r >= 180.0) r -= 360.0;
  else if (r < -180.0) r += 360.0;
  return r;
}

static inline double wakesteer_wrap360_deg(double x) {
  double r = fmod(x, 360.0); /* (-360, 360), exact */
  if (r < 0.0) {
    r += 360.0;
    if (r >= 360.0) r = 0.0; /* -tiny + 360 rounds to 360 */
  }
  return r + 0.0; /* -0 + 0 is +0 */
}

#ifdef __cplusplus
namespace wakesteer {
inline double wrap180_deg(double x) { return wakesteer_wrap180_deg(x); }
inline double wrap360_deg(double x) { return wakesteer_wrap360_deg(x); }
}  // namespace wakesteer
#endif

#endif
