// The wake models' formulas, each a small inline function (PyWake 2.6.20 names in the comments).
// Internal header: no allocation, no state.
#ifndef LIBWAKE_PHYSICS_HPP
#define LIBWAKE_PHYSICS_HPP

#include <algorithm>
#include <cmath>

#include "libwake/libwake.h"

namespace libwake {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;

// numpy.interp on the table: linear, clamped to the first/last value outside it.
inline double interp_table(const double *xs, const double *ys, int n, double x) {
  if (!(x > xs[0])) return ys[0];  // also catches NaN -> first row
  if (x >= xs[n - 1]) return ys[n - 1];
  int lo = 0, hi = n - 1;  // invariant xs[lo] < x < xs[hi]... bisection, log2(n) steps
  while (hi - lo > 1) {
    const int mid = (lo + hi) >> 1;
    if (xs[mid] <= x) lo = mid;
    else hi = mid;
  }
  const double f = (x - xs[lo]) / (xs[hi] - xs[lo]);
  return ys[lo] + f * (ys[hi] - ys[lo]);
}

// SimpleYawModel: P = P_tab(ws cos yaw), Ct = Ct_tab(ws cos yaw) cos^2 yaw.
inline void turbine_power_ct(const lw_turbine &t, double ws_mps, double cos_yaw, double *power_w,
                             double *ct) {
  const double ws_normal = ws_mps * cos_yaw;
  if (power_w) *power_w = interp_table(t.ws_mps, t.power_w, t.n_rows, ws_normal);
  if (ct) *ct = interp_table(t.ws_mps, t.ct, t.n_rows, ws_normal) * cos_yaw * cos_yaw;
}

// The same interpolation as interp_table for power and Ct at once, with the row found through a
// bucket index built at init instead of bisection (the evaluation's hot path).
struct TableIndex {
  static constexpr int kBuckets = 1024;
  double ws0 = 0.0, inv_width = 0.0;
  int first_row[kBuckets + 1] = {};  // largest row r with ws[r] <= the bucket's left edge

  void build(const lw_turbine &t) {
    const double span = t.ws_mps[t.n_rows - 1] - t.ws_mps[0];
    ws0 = t.ws_mps[0];
    inv_width = span > 0 ? kBuckets / span : 0.0;
    int row = 0;
    for (int b = 0; b <= kBuckets; ++b) {
      const double edge = ws0 + b / inv_width;
      while (row + 1 < t.n_rows - 1 && t.ws_mps[row + 1] <= edge) ++row;
      first_row[b] = row;
    }
  }

  void power_ct(const lw_turbine &t, double ws_normal, double *power_w, double *ct_tab) const {
    const int last = t.n_rows - 1;
    if (!(ws_normal > t.ws_mps[0])) {
      *power_w = t.power_w[0];
      *ct_tab = t.ct[0];
      return;
    }
    if (ws_normal >= t.ws_mps[last]) {
      *power_w = t.power_w[last];
      *ct_tab = t.ct[last];
      return;
    }
    const int bucket = std::min(kBuckets, static_cast<int>((ws_normal - ws0) * inv_width));
    int lo = first_row[bucket];
    while (lo + 1 < last && t.ws_mps[lo + 1] <= ws_normal) ++lo;  // bounded by the rows in a bucket
    const double f = (ws_normal - t.ws_mps[lo]) / (t.ws_mps[lo + 1] - t.ws_mps[lo]);
    *power_w = t.power_w[lo] + f * (t.power_w[lo + 1] - t.power_w[lo]);
    *ct_tab = t.ct[lo] + f * (t.ct[lo + 1] - t.ct[lo]);
  }
};

// sin and cos of an angle in degrees with |angle| <= 360 (the validated yaw range): quadrant
// reduction with a two-part pi/2 (Cody-Waite), then Taylor polynomials on |r| <= pi/4, degree 17
// and 18 (truncation below 1e-17). Within 2 ulp of libm's, and a third of its cost on the hot path.
inline void sincos_deg(double angle_deg, double *sin_out, double *cos_out) {
  constexpr double kPiOver2Hi = 1.5707963267341256e+00;  // pi/2 in 33 bits: k * hi is exact
  constexpr double kPiOver2Lo = 6.0771005065061922e-11;  // pi/2 - hi
  const double x = angle_deg * kDegToRad;
  const double k = std::nearbyint(angle_deg / 90.0);
  const double r = (x - k * kPiOver2Hi) - k * kPiOver2Lo;
  const double r2 = r * r;
  const double sin_r =
      r * (1.0 + r2 * (-1.0 / 6 + r2 * (1.0 / 120 + r2 * (-1.0 / 5040 + r2 * (1.0 / 362880 +
          r2 * (-1.0 / 39916800 + r2 * (1.0 / 6227020800 + r2 * (-1.0 / 1307674368000.0 +
          r2 * (1.0 / 355687428096000.0)))))))));
  const double cos_r =
      1.0 + r2 * (-0.5 + r2 * (1.0 / 24 + r2 * (-1.0 / 720 + r2 * (1.0 / 40320 + r2 * (-1.0 / 3628800 +
          r2 * (1.0 / 479001600 + r2 * (-1.0 / 87178291200.0 + r2 * (1.0 / 20922789888000.0 +
          r2 * (-1.0 / 6402373705728000.0)))))))));
  // The quadrant; beyond 1e9 turns (or NaN) the angle has no precision left, and converting k to
  // int would be undefined: quadrant 0 (the result is meaningless, never undefined).
  switch (std::fabs(k) < 1e9 ? static_cast<int>(k) & 3 : 0) {
    case 0: *sin_out = sin_r; *cos_out = cos_r; break;
    case 1: *sin_out = cos_r; *cos_out = -sin_r; break;
    case 2: *sin_out = -sin_r; *cos_out = -cos_r; break;
    default: *sin_out = -cos_r; *cos_out = sin_r; break;
  }
}

// ct2a_madsen (Madsen et al. 2020): a = 0.0883 ct^3 + 0.0586 ct^2 + 0.2460 ct, Horner form.
inline double ct2a_madsen(double ct) { return ct * (0.2460 + ct * (0.0586 + ct * 0.0883)); }

// BastankhahGaussianDeficit.epsilon_ilk: ceps * sqrt(beta), beta = (1 + sqrt(1-ct)) / (2 sqrt(1-ct)),
// ct clipped at ct_limit (the model is valid for ct < 0.9 only).
inline double gaussian_epsilon(double ct, double ceps, double ct_limit) {
  const double sqrt1ct = std::sqrt(1.0 - std::min(ct_limit, ct));
  const double beta = 0.5 * (1.0 + sqrt1ct) / sqrt1ct;
  return ceps * std::sqrt(beta);
}

// Centre deficit of the Gaussian wake: WS_ref * min(1, 2 a(ct D^2 / (8 sigma^2))).
inline double gaussian_centre_deficit(double ws_ref, double ct_d2_over_8, double sigma_sqr) {
  return ws_ref * std::min(1.0, 2.0 * ct2a_madsen(ct_d2_over_8 / sigma_sqr));
}

// AreaOverlapAvgModel._cal_overlapping_area_factor: fraction of the receiving rotor (radius
// rotor_r) covered by a top-hat wake (radius wake_r) whose centre is d away. PyWake's quirks are
// kept: the full-wake branch returns 1 whichever circle is larger, and the triangle term uses the
// wake radius.
inline double overlap_area_factor(double wake_r, double rotor_r, double d) {
  const double r_max = wake_r < rotor_r ? rotor_r : wake_r;
  const double r_min = wake_r < rotor_r ? wake_r : rotor_r;
  if (d <= r_max - r_min) return 1.0;
  if (!(d < r_min + r_max)) return 0.0;
  constexpr double eps = 2.0 * 2.220446049250313e-16;
  auto arccos_lim = [](double x) { return std::acos(std::clamp(x, -1.0 + eps, 1.0 - eps)); };
  const double alpha = arccos_lim((r_max * r_max + d * d - r_min * r_min) /
                                  (2.0 * std::max(r_max * d, eps)));
  const double beta = arccos_lim((r_min * r_min + d * d - r_max * r_max) /
                                 (2.0 * std::max(r_min * d, eps)));
  const double a_triangle = std::sin(alpha) * wake_r * d;
  return std::max((alpha * r_max * r_max + beta * r_min * r_min - a_triangle) /
                      (rotor_r * rotor_r * kPi),
                  0.0);
}

// CrespoHernandez.calc_added_turbulence (Crespo & Hernández 1996, Eq. 21), before the overlap factor:
// TI_add = c0 a^c1 TI^c2 (dw/D)^c3, a = max(ct2a(ct), 1e-10), zero for dw <= 0.
inline double crespo_source_scale(const double c[4], double ct, double ti_ambient) {
  const double a = std::max(ct2a_madsen(ct), 1e-10);
  return c[0] * std::pow(a, c[1]) * std::pow(ti_ambient, c[2]);
}

// The same from the source's scale (crespo_source_scale, computed once a source): the same
// products in the same order, so the same value.
inline double crespo_added_ti_scaled(const double c[4], double scale, double dw_m, double diameter_m) {
  if (!(dw_m > 0.0)) return 0.0;
  return scale * std::pow(dw_m / diameter_m, c[3]);
}

inline double crespo_added_ti(const double c[4], double ct, double ti_ambient, double dw_m,
                              double diameter_m) {
  if (!(dw_m > 0.0)) return 0.0;
  return crespo_added_ti_scaled(c, crespo_source_scale(c, ct, ti_ambient), dw_m, diameter_m);
}

// tan(z) for |z| <= kTanSeriesMax by its Taylor series (odd terms z^1 .. z^15): the truncation
// error is below 1e-12 relative there. Coefficients of z^(2n+1).
constexpr int kTanTerms = 8;
constexpr double kTanSeriesMax = 0.3;
constexpr double kTanCoeff[kTanTerms] = {1.0,
                                         1.0 / 3.0,
                                         2.0 / 15.0,
                                         17.0 / 315.0,
                                         62.0 / 2835.0,
                                         1382.0 / 155925.0,
                                         21844.0 / 6081075.0,
                                         929569.0 / 638512875.0};

}  // namespace libwake

#endif  // LIBWAKE_PHYSICS_HPP
