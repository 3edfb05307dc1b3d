/* common/include/wakesteer/angles.h: the ranges at their boundaries (the +-180 and 0/360 seams),
 * exactness for angles already in range, periodicity, NaN; and agreement with the two forms it
 * replaced (x - 360 floor((x + 180) / 360), and fmod(x + 180, 360) - 180) on a dense sweep, to one
 * rounding of 360, with the boundary cases where they left the range. */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "test_check.h"
#include "wakesteer/angles.h"

static int same_bits(double a, double b) { return memcmp(&a, &b, sizeof a) == 0; }

/* The forms the controller's observation and estimator (floor) and its plausibility checks and the
 * simulator (fmod of x + 180) used. */
static double floor_wrap180(double x) { return x - 360.0 * floor((x + 180.0) / 360.0); }
static double floor_wrap360(double x) { return x - 360.0 * floor(x / 360.0); }
static double shifted_fmod_wrap180(double x) {
  double w = fmod(x + 180.0, 360.0);
  if (w < 0) w += 360.0;
  return w - 180.0;
}

/* |a - b| modulo 360, in [0, 180]. */
static double circular_gap(double a, double b) {
  const double d = fmod(fabs(a - b), 360.0);
  return d > 180.0 ? 360.0 - d : d;
}

static void test_boundaries(void) {
  const double below_180 = nextafter(180.0, 0.0), above_m180 = nextafter(-180.0, 0.0);
  CHECK(wakesteer_wrap180_deg(180.0) == -180.0);
  CHECK(wakesteer_wrap180_deg(-180.0) == -180.0);
  CHECK(wakesteer_wrap180_deg(540.0) == -180.0);
  CHECK(wakesteer_wrap180_deg(-540.0) == -180.0);
  CHECK(wakesteer_wrap180_deg(360.0) == 0.0);
  CHECK(same_bits(wakesteer_wrap180_deg(below_180), below_180));
  CHECK(same_bits(wakesteer_wrap180_deg(above_m180), above_m180));
  CHECK(wakesteer_wrap180_deg(nextafter(-180.0, -1e9)) < 180.0); /* just past -180: just below +180 */
  CHECK(wakesteer_wrap180_deg(nextafter(-180.0, -1e9)) > 179.9);
  CHECK(wakesteer_wrap180_deg(-190.0) == 170.0);
  CHECK(wakesteer_wrap180_deg(190.0) == -170.0);

  CHECK(wakesteer_wrap360_deg(360.0) == 0.0);
  CHECK(wakesteer_wrap360_deg(720.0) == 0.0);
  CHECK(wakesteer_wrap360_deg(-360.0) == 0.0);
  CHECK(wakesteer_wrap360_deg(-90.0) == 270.0);
  CHECK(wakesteer_wrap360_deg(-1e-20) == 0.0); /* -tiny + 360 rounds to 360: 0, in range */
  CHECK(wakesteer_wrap360_deg(-0.0) == 0.0 && !signbit(wakesteer_wrap360_deg(-0.0)));
  CHECK(same_bits(wakesteer_wrap360_deg(nextafter(360.0, 0.0)), nextafter(360.0, 0.0)));

  CHECK(isnan(wakesteer_wrap180_deg(NAN)) && isnan(wakesteer_wrap360_deg(NAN)));
  CHECK(isnan(wakesteer_wrap180_deg(INFINITY)) && isnan(wakesteer_wrap360_deg(-INFINITY)));
}

/* The old forms at the seams: where they left the range the helper stays in it. */
static void test_old_forms_at_the_seams(void) {
  CHECK(floor_wrap360(-1e-20) == 360.0);                         /* out of [0, 360) */
  CHECK(floor_wrap180(nextafter(180.0, 0.0)) < -180.0);          /* out of [-180, 180) */
  CHECK(shifted_fmod_wrap180(nextafter(-180.0, -1e9)) == 180.0); /* out of [-180, 180) */
  CHECK(wakesteer_wrap360_deg(-1e-20) == 0.0);
  CHECK(wakesteer_wrap180_deg(nextafter(180.0, 0.0)) < 180.0);
  CHECK(wakesteer_wrap180_deg(nextafter(-180.0, -1e9)) < 180.0);
  /* at exactly +-180 all three agree: -180 */
  CHECK(floor_wrap180(180.0) == -180.0 && shifted_fmod_wrap180(180.0) == -180.0);
  CHECK(floor_wrap180(-180.0) == -180.0 && shifted_fmod_wrap180(-180.0) == -180.0);
}

static void test_sweep(void) {
  /* x from -1000 to 1000 deg in steps that are not binary fractions, plus the seams' neighbours. */
  int i, in_range = 1, exact = 1, agree = 1, periodic = 1;
  for (i = -200000; i <= 200000; ++i) {
    const double x = i * 0.005 + (i % 7) * 1e-7;
    const double w180 = wakesteer_wrap180_deg(x), w360 = wakesteer_wrap360_deg(x);
    if (!(w180 >= -180.0 && w180 < 180.0 && w360 >= 0.0 && w360 < 360.0)) in_range = 0;
    if (x >= -180.0 && x < 180.0 && !same_bits(w180, x)) exact = 0;
    if (x >= 0.0 && x < 360.0 && !same_bits(w360, x)) exact = 0;
    /* one rounding of 360 (ulp 5.7e-14), what the old forms lose */
    if (circular_gap(w180, floor_wrap180(x)) > 1e-12 || circular_gap(w180, shifted_fmod_wrap180(x)) > 1e-12 ||
        circular_gap(w360, floor_wrap360(x)) > 1e-12 || circular_gap(w180, w360) > 1e-12)
      agree = 0;
  }
  for (i = -5; i <= 5; ++i) { /* x + 360 k is exact for these x: the same result */
    const double xs[] = {0.5, -0.25, 179.75, -180.0, 12.125, 359.5};
    size_t k;
    for (k = 0; k < sizeof xs / sizeof xs[0]; ++k) {
      const double x = xs[k], xk = x + 360.0 * i;
      if (!same_bits(wakesteer_wrap180_deg(xk), wakesteer_wrap180_deg(x)) ||
          !same_bits(wakesteer_wrap360_deg(xk), wakesteer_wrap360_deg(x)))
        periodic = 0;
    }
  }
  CHECK(in_range);
  CHECK(exact);
  CHECK(agree);
  CHECK(periodic);
  CHECK(wakesteer_wrap180_deg(1e6 + 0.5) == 280.5 - 360.0); /* 1e6 = 2777 * 360 + 280 */
}

int main(void) {
  test_boundaries();
  test_old_forms_at_the_seams();
  test_sweep();
  return TEST_RESULT();
}
