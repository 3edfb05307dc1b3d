// A classical inflow estimate from the turbines' own measurements (mode mpc-measured; the
// lut mode's filtered wind direction): no trainer, no truth.
//   free stream  the turbines no other in-service turbine's wake reaches at the current wd
//                estimate (a cone: half width wake_half_width_D + wake_spread * distance); at least
//                the most upstream one
//   wd           the free-stream vanes' circular mean over window_s, then an EMA over decisions
//   ws           the free-stream anemometers' mean over window_s, then the EMA. The simulator's
//                anemometer reads the rotor-averaged wind along the ambient flow (PyWake's WS_eff,
//                before the cos(yaw) projection), so no cos(yaw) correction is applied
//   TI           std / mean of each free-stream anemometer's samples over ti_window_s, averaged
//                over them, clipped to [ti_min, ti_max], then the EMA
// Faulted sensors (the plausibility monitor's findings, the measurement's own fault bits) are left
// out sample by sample; with no usable free-stream vane the wd comes from every usable vane, with no
// usable free-stream anemometer ws and TI stay where the estimate was.
// filter kAdaptive replaces the window means and the EMA by two SegmentTrackers (segment_tracker.hpp)
// on the per-step farm means: the vanes' (unwrapped; from every usable vane with wd_from_all_vanes)
// with a trend read wd_lead_s ahead, and the free-stream anemometers'; TI over the ws segment when
// it is shorter than ti_window_s (a step in ws is no turbulence). Long means in steady wind, short
// ones after a change: the bandwidth adapts to what the measurements show.
// Pure C++, no LCM: memory at construction, push() and update() allocate nothing; every loop is
// bounded by the turbine count and the window.
#ifndef WAKESTEER_CTRL_INFLOW_ESTIMATOR_HPP
#define WAKESTEER_CTRL_INFLOW_ESTIMATOR_HPP

#include <memory>
#include <vector>

#include "mpc.hpp"
#include "segment_tracker.hpp"

namespace ctrl {

struct InflowEstimatorConfig {
  double dt_s = 5.0;              // measurement period
  double window_s = 60.0;         // rolling means of ws and wd (the observation's window)
  double ti_window_s = 600.0;     // the std of ws: a minute holds too little of the turbulence's energy
  double ema_weight = 0.3;        // per decision: new = old + w (window mean - old); measured: within
                                  // 0.2 % of the idealised MPC where one 5 s sample costs 2.3 %
  double ti_min = 0.02, ti_max = 0.25;  // plausible ambient TI
  double ws_min_mps = 1.0;        // below this no TI (and no estimate) is made
  double diameter_m = 178.3;      // rotor diameter (DTU 10 MW), for the wake cone
  double wake_half_width_D = 1.0; // wake cone half width at the rotor [D]
  double wake_spread = 0.1;       // its growth per unit of downstream distance (about 6 deg)

  bool wd_from_all_vanes = false; // wd from every usable vane, not only the free-stream ones

  enum class Filter { kEma, kAdaptive };
  Filter filter = Filter::kEma;
  // kAdaptive's settings were chosen on validation fields (500-519) by the wd error of the
  // estimate over each plan's period against the truth, steady wind counted twice, ramp and wander
  // once (the offline replica of this filter over greedy runs' vanes); then checked in closed loop.
  double segment_max_s = 600.0;   // kAdaptive: the longest segment (steady wind's averaging time)
  double fast_window_s = 40.0;    //   the change test's window and a new segment's length
  double wd_change_deg = 3.5;     //   a change of wd: the newest window this far from the segment's
                                  //   prediction (a 40 s mean of all vanes scatters ~0.7 deg)
  double ws_change_mps = 0.5;     //   likewise for ws
  double wd_lead_s = 60.0;        //   a trending wd read this far ahead: half a plan period plus
                                  //   part of a wake's travel to the next turbine (5 D: ~110 s); on
                                  //   validation fields 60 s gained 1.7 points on the ramp over 30 s
  double wd_trend_t = 2.5;        //   a line when |slope| > this x its (inflated) standard error
};

class InflowEstimator {
 public:
  InflowEstimator(const InflowEstimatorConfig &config, const std::vector<double> &x_m, const std::vector<double> &y_m);
  int n_turbines() const { return n_; }
  const InflowEstimatorConfig &config() const { return cfg_; }
  void clear();  // a new episode: samples and the EMA forgotten
  // One measurement, n values each; ws_ok / wd_ok: 1 where the sensor is usable (null: all).
  void push(const double *ws_mps, const double *wd_deg, const unsigned char *ws_ok, const unsigned char *wd_ok);
  // A decision: the window statistics of the free-stream turbines folded into the EMA (the first
  // decision takes them as they are). out_of_service: n flags of turbines that shed no wake (null:
  // none). False (estimate unchanged) when no usable free-stream sample is held.
  bool update(const unsigned char *out_of_service, Inflow *out);
  bool has_estimate() const { return have_ema_; }
  const Inflow &estimate() const { return ema_; }
  const Inflow &window_mean() const { return window_; }  // of the latest update, before the EMA
  bool free_stream(int i) const { return free_[i] != 0; }
  int window_steps() const { return k_; }
  const SegmentTracker *wd_tracker() const { return wd_track_.get(); }  // kAdaptive; else null
  const SegmentTracker *ws_tracker() const { return ws_track_.get(); }
  int ti_window_steps() const { return k_ti_; }

 private:
  InflowEstimatorConfig cfg_;
  int n_, k_, k_ti_, cap_;
  int count_ = 0, head_ = 0;  // head_: the slot the next push writes
  std::vector<double> x_m_, y_m_, ws_, wd_;  // [slot * n + turbine]
  std::vector<unsigned char> ws_ok_, wd_ok_, free_;
  bool have_ema_ = false;
  Inflow ema_{0.0, 0.0, 0.0}, window_{0.0, 0.0, 0.0};
  int slot(int age) const;  // age 0: the newest sample
  bool mean_wd_deg(bool free_only, double *out) const;
  void find_free_stream(double wd_deg, const unsigned char *out_of_service);
  bool ws_stats(int ti_steps, double *ws_mean_mps, double *ti) const;
  // kAdaptive
  std::unique_ptr<SegmentTracker> wd_track_, ws_track_;
  bool have_wd_unwrapped_ = false;
  double wd_unwrapped_deg_ = 0.0;
  void push_farm_means(const double *ws_mps, const double *wd_deg, size_t base);
  bool update_adaptive(Inflow *w);
};

}  // namespace ctrl

#endif
