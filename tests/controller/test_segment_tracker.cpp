// The adaptive estimator's level tracker (controller/core/segment_tracker.hpp) and the inflow
// estimator's adaptive filter: a long mean in steady noise, a new segment after a step, a line
// without lag on a ramp (read ahead), no line on noise, the bound on the segment, bad settings
// refused, and the estimator's wd through north.
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "inflow_estimator.hpp"
#include "segment_tracker.hpp"
#include "test_check.h"

namespace {

ctrl::SegmentTrackerConfig config(bool trend) {
  ctrl::SegmentTrackerConfig c;  // 120-step segments, 12-step windows, threshold 2
  c.trend = trend;
  return c;
}

void test_steady_noise_gives_the_long_mean() {
  ctrl::SegmentTracker t(config(true));
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 1.0);
  double sum = 0.0, est = 0.0;
  for (int k = 0; k < 400; ++k) {
    const double x = 270.0 + noise(rng);
    t.push(x, true);
    if (k >= 400 - 120) sum += x;
    if (k % 12 == 11) CHECK(t.update(&est));
  }
  CHECK(t.update(&est));
  CHECK(t.changes() == 0);                     // a 12-sample mean of N(0, 1) is never 2 off (6.9 sigma)
  CHECK(t.segment_steps() == 120);             // bounded by the capacity
  CHECK(!t.trending());                        // no line on noise
  CHECK(std::fabs(est - sum / 120.0) < 1e-9);  // the mean of the segment, exactly
}

void test_a_step_starts_a_new_segment() {
  ctrl::SegmentTracker t(config(false));
  double est = 0.0;
  for (int k = 0; k < 120; ++k) t.push(10.0 + (k % 2 ? 0.1 : -0.1), true);
  CHECK(t.update(&est) && std::fabs(est - 10.0) < 1e-9);
  for (int k = 0; k < 12; ++k) t.push(13.0, true);  // a 3 m/s step, one window ago
  CHECK(t.update(&est));
  CHECK(t.changes() == 1 && t.segment_steps() == 12);
  CHECK(std::fabs(est - 13.0) < 1e-12);  // the new level alone, not a blend
}

void test_a_ramp_is_followed_without_lag_and_read_ahead() {
  ctrl::SegmentTrackerConfig c = config(true);
  c.lead_steps = 6.0;
  ctrl::SegmentTracker t(c);
  double est = 0.0;
  for (int k = 0; k < 240; ++k) t.push(260.0 + 0.1 * k + (k % 2 ? 0.3 : -0.3), true);  // 0.1 per step
  CHECK(t.update(&est));
  CHECK(t.trending());
  CHECK(t.changes() == 0);  // a line predicts its own next window
  // the newest sample's level is 260 + 23.9 (noise-free), 6 steps ahead 0.6 more
  CHECK(std::fabs(est - (260.0 + 0.1 * 239 + 0.6)) < 0.05);
  CHECK(std::fabs(t.slope_per_step() - 0.1) < 0.005);
}

void test_invalid_samples_are_left_out() {
  ctrl::SegmentTracker t(config(false));
  double est = 0.0;
  CHECK(!t.update(&est));  // nothing held
  for (int k = 0; k < 20; ++k) t.push(k % 2 ? 5.0 : std::nan(""), k % 2 == 1);
  CHECK(t.update(&est) && est == 5.0);
  t.clear();
  CHECK(!t.update(&est) && t.segment_steps() == 0);
}

void test_bad_settings_are_refused() {
  bool threw = false;
  ctrl::SegmentTrackerConfig c = config(false);
  c.fast_steps = c.capacity_steps;
  try {
    ctrl::SegmentTracker t(c);
  } catch (const std::invalid_argument &) { threw = true; }
  CHECK(threw);
  threw = false;
  c = config(false);
  c.threshold = 0.0;
  try {
    ctrl::SegmentTracker t(c);
  } catch (const std::invalid_argument &) { threw = true; }
  CHECK(threw);
}

// The estimator's adaptive filter: every vane's mean (all), a wd that crosses north without a
// 360 deg jump, and ws from the free-stream anemometer.
void test_estimator_adaptive_wd_through_north() {
  ctrl::InflowEstimatorConfig c;
  c.filter = ctrl::InflowEstimatorConfig::Filter::kAdaptive;
  c.wd_from_all_vanes = true;
  c.wd_lead_s = 0.0;
  const std::vector<double> x{0.0, 891.5}, y{0.0, 0.0};
  ctrl::InflowEstimator e(c, x, y);
  ctrl::Inflow est{};
  for (int k = 0; k < 120; ++k) {  // 358 -> 2 deg over 120 steps, read by two vanes 1 deg apart
    const double wd = std::fmod(358.0 + 4.0 * k / 119.0 + 360.0, 360.0);
    const double ws[2] = {10.0, 10.0}, vanes[2] = {std::fmod(wd + 359.5, 360.0), std::fmod(wd + 0.5, 360.0)};
    e.push(ws, vanes, nullptr, nullptr);
    if (k % 12 == 11) CHECK(e.update(nullptr, &est));
  }
  CHECK(e.wd_tracker()->changes() == 0);
  const double err = std::fabs(std::remainder(est.wd_deg - 2.0, 360.0));
  CHECK(err < 0.05);
  CHECK(est.wd_deg >= 0.0 && est.wd_deg < 360.0);
  CHECK(std::fabs(est.ws_mps - 10.0) < 1e-12);  // side by side in a north wind: both free
}

}  // namespace

int main() {
  test_steady_noise_gives_the_long_mean();
  test_a_step_starts_a_new_segment();
  test_a_ramp_is_followed_without_lag_and_read_ahead();
  test_invalid_samples_are_left_out();
  test_bad_settings_are_refused();
  test_estimator_adaptive_wd_through_north();
  return TEST_RESULT();
}
