#include "segment_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ctrl {

SegmentTracker::SegmentTracker(const SegmentTrackerConfig &config) : cfg_(config) {
  if (cfg_.capacity_steps < 2 || cfg_.fast_steps < 1 || cfg_.fast_steps >= cfg_.capacity_steps)
    throw std::invalid_argument("segment tracker: 1 <= fast window < capacity");
  if (!(cfg_.threshold > 0.0) || !(cfg_.trend_t > 0.0) || !(cfg_.correlation_inflation >= 1.0) ||
      !(cfg_.lead_steps >= 0.0) || cfg_.trend_min_steps < 3)
    throw std::invalid_argument(
        "segment tracker: threshold > 0, trend t > 0, inflation >= 1, lead >= 0, "
        "a line of >= 3 steps");
  value_.assign(static_cast<size_t>(cfg_.capacity_steps), 0.0);
  valid_.assign(static_cast<size_t>(cfg_.capacity_steps), 0);
}

void SegmentTracker::clear() {
  head_ = count_ = segment_ = changes_ = 0;
  trending_ = false;
  slope_ = 0.0;
}

int SegmentTracker::slot(int age) const {
  const int cap = cfg_.capacity_steps;
  return ((head_ - 1 - age) % cap + cap) % cap;
}

void SegmentTracker::push(double value, bool valid) {
  value_[static_cast<size_t>(head_)] = value;
  valid_[static_cast<size_t>(head_)] = valid && std::isfinite(value);
  head_ = (head_ + 1) % cfg_.capacity_steps;
  count_ = std::min(count_ + 1, cfg_.capacity_steps);
  segment_ = std::min(segment_ + 1, cfg_.capacity_steps);
}

// Least squares over the valid samples of age [age_from, age_to): the mean, and the slope when
// the trend is on, long enough and significant.
SegmentTracker::Fit SegmentTracker::fit(int age_from, int age_to) const {
  Fit f;
  double sum = 0.0, sum_age = 0.0;
  for (int a = age_from; a < age_to; ++a) {
    if (!valid_[static_cast<size_t>(slot(a))]) continue;
    sum += value_[static_cast<size_t>(slot(a))];
    sum_age += a;
    ++f.n;
  }
  if (f.n == 0) return f;
  f.mean = sum / f.n;
  f.mean_age = sum_age / f.n;
  if (!cfg_.trend || age_to - age_from < cfg_.trend_min_steps || f.n < 3) return f;
  double sxx = 0.0, sxy = 0.0;
  for (int a = age_from; a < age_to; ++a) {
    if (!valid_[static_cast<size_t>(slot(a))]) continue;
    const double dx = a - f.mean_age, dy = value_[static_cast<size_t>(slot(a))] - f.mean;
    sxx += dx * dx;
    sxy += dx * dy;
  }
  if (!(sxx > 0.0)) return f;
  const double slope_per_age = sxy / sxx;
  double rss = 0.0;
  for (int a = age_from; a < age_to; ++a) {
    if (!valid_[static_cast<size_t>(slot(a))]) continue;
    const double r = value_[static_cast<size_t>(slot(a))] - f.mean - slope_per_age * (a - f.mean_age);
    rss += r * r;
  }
  const double se = cfg_.correlation_inflation * std::sqrt(rss / (f.n - 2) / sxx);
  if (std::fabs(slope_per_age) > cfg_.trend_t * se) {
    f.trend = true;
    f.slope = -slope_per_age;  // per step forward in time (age runs backwards)
  }
  return f;
}

double SegmentTracker::at_age(const Fit &f, double age) {
  return f.trend ? f.mean + f.slope * (f.mean_age - age) : f.mean;
}

bool SegmentTracker::update(double *estimate) {
  const int fast = cfg_.fast_steps;
  // Detection: the older part of the segment (at least a fast window of it) predicts the newest
  // fast window's mean; too far off, and the segment restarts with that window.
  if (segment_ >= 2 * fast) {
    const Fit older = fit(fast, segment_);
    const Fit newest = fit(0, fast);
    if (older.n > 0 && newest.n > 0 && std::fabs(newest.mean - at_age(older, newest.mean_age)) > cfg_.threshold) {
      segment_ = fast;
      ++changes_;
    }
  }
  const Fit f = fit(0, segment_);
  if (f.n == 0) return false;
  trending_ = f.trend;
  slope_ = f.trend ? f.slope : 0.0;
  *estimate = at_age(f, -cfg_.lead_steps);
  return true;
}

}  // namespace ctrl
