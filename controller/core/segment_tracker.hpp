// The level (and trend) of one noisy scalar since its last change: the adaptive-bandwidth part of
// the inflow estimator. A steady wind is best estimated by a long mean, a turning one by a short
// one, and a vane cannot say which it sees from one window: so the tracker keeps the samples since
// the last detected change (a segment, up to capacity steps) and, at each decision,
//   detects  the mean of the newest fast_steps samples against what the older part of the segment
//            predicts for them (its mean, or its line when it has a significant trend); a
//            difference over `threshold` starts a new segment of the newest fast_steps samples
//            (a change-point test on a two-window statistic, as CUSUM-type detectors do)
//   fits     the segment: its mean, or with `trend` its least-squares line when the slope is
//            significant (|slope| over trend_t of its standard error, inflated for the samples'
//            correlation), read lead_steps ahead of the newest sample (the plan it feeds holds
//            for a period: half a period ahead is its mean wind)
// In steady wind the segment grows to the capacity and the estimate's noise falls with its length;
// after a step or during a wander it stays a few fast windows long; on a ramp the line follows
// without the lag of a mean. Values are unwrapped by the caller (a direction: a continuous angle).
// Pure C++: memory at construction, push() and update() allocate nothing, every loop is bounded
// by the capacity.
#ifndef WAKESTEER_CTRL_SEGMENT_TRACKER_HPP
#define WAKESTEER_CTRL_SEGMENT_TRACKER_HPP

#include <vector>

namespace ctrl {

struct SegmentTrackerConfig {
  int capacity_steps = 120;            // the longest segment (600 s of 5 s samples)
  int fast_steps = 12;                 // the detection window and a new segment's length (60 s)
  double threshold = 2.0;              // a change: |fast mean - prediction| above this (the value's unit)
  bool trend = false;                  // fit a line when its slope is significant
  int trend_min_steps = 24;            // a line needs a segment this long (120 s)
  double trend_t = 3.0;                // |slope| / its standard error above this
  double correlation_inflation = 2.0;  // the standard error's factor: 5 s samples are correlated
  double lead_steps = 0.0;             // the line read this many steps after the newest sample
};

class SegmentTracker {
 public:
  explicit SegmentTracker(const SegmentTrackerConfig &config);
  void clear();
  void push(double value, bool valid);
  // A decision: detect a change, then the segment's estimate. False while no valid sample is held.
  bool update(double *estimate);
  int segment_steps() const { return segment_; }
  int changes() const { return changes_; }     // detected since clear()
  bool trending() const { return trending_; }  // the last estimate used a line
  double slope_per_step() const { return slope_; }
  const SegmentTrackerConfig &config() const { return cfg_; }

 private:
  struct Fit {
    int n = 0;
    double mean = 0.0, slope = 0.0;  // slope per step; the line passes the mean at age mean_age
    double mean_age = 0.0;
    bool trend = false;
  };
  SegmentTrackerConfig cfg_;
  std::vector<double> value_;
  std::vector<unsigned char> valid_;
  int head_ = 0, count_ = 0, segment_ = 0, changes_ = 0;
  bool trending_ = false;
  double slope_ = 0.0;
  int slot(int age) const;
  Fit fit(int age_from, int age_to) const;         // samples of age in [age_from, age_to)
  static double at_age(const Fit &f, double age);  // the fit's value at an age (negative: ahead)
};

}  // namespace ctrl

#endif
