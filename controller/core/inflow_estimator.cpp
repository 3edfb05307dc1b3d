#include "inflow_estimator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "observation.hpp"

namespace ctrl {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
constexpr int kMinTiSamples = 2;  // a standard deviation needs two


int steps_of(double window_s, double dt_s) {
  const double k = std::round(window_s / dt_s);
  if (!(dt_s > 0.0) || !(k >= 1.0) || k > kMaxObsWindowSteps)
    throw std::invalid_argument("inflow estimator: a window of 1 to " + std::to_string(kMaxObsWindowSteps) + " steps");
  return static_cast<int>(k);
}

}  // namespace

InflowEstimator::InflowEstimator(const InflowEstimatorConfig &config, const std::vector<double> &x_m,
                                 const std::vector<double> &y_m)
    : cfg_(config), n_(static_cast<int>(x_m.size())), k_(steps_of(config.window_s, config.dt_s)),
      k_ti_(steps_of(config.ti_window_s, config.dt_s)), cap_(std::max(k_, k_ti_)), x_m_(x_m), y_m_(y_m) {
  if (n_ < 1 || y_m.size() != x_m.size()) throw std::invalid_argument("inflow estimator: bad layout");
  if (!(cfg_.ema_weight > 0.0 && cfg_.ema_weight <= 1.0)) throw std::invalid_argument("inflow estimator: EMA weight in (0, 1]");
  if (!(cfg_.ti_min > 0.0 && cfg_.ti_min <= cfg_.ti_max)) throw std::invalid_argument("inflow estimator: bad TI range");
  const size_t cells = static_cast<size_t>(cap_) * static_cast<size_t>(n_);
  ws_.assign(cells, 0.0);
  wd_.assign(cells, 0.0);
  ws_ok_.assign(cells, 0);
  wd_ok_.assign(cells, 0);
  free_.assign(static_cast<size_t>(n_), 1);
  if (cfg_.filter == InflowEstimatorConfig::Filter::kAdaptive) {
    SegmentTrackerConfig t;
    t.capacity_steps = steps_of(cfg_.segment_max_s, cfg_.dt_s);
    t.fast_steps = steps_of(cfg_.fast_window_s, cfg_.dt_s);
    if (t.fast_steps >= t.capacity_steps) throw std::invalid_argument("inflow estimator: fast window >= segment");
    if (!(cfg_.wd_change_deg > 0.0 && cfg_.ws_change_mps > 0.0 && cfg_.wd_lead_s >= 0.0))
      throw std::invalid_argument("inflow estimator: change thresholds > 0, lead >= 0");
    t.threshold = cfg_.ws_change_mps;
    ws_track_ = std::make_unique<SegmentTracker>(t);
    t.threshold = cfg_.wd_change_deg;
    t.trend = true;
    t.trend_t = cfg_.wd_trend_t;
    t.lead_steps = cfg_.wd_lead_s / cfg_.dt_s;
    wd_track_ = std::make_unique<SegmentTracker>(t);
  }
}

void InflowEstimator::clear() {
  count_ = head_ = 0;
  have_ema_ = false;
  ema_ = window_ = Inflow{0.0, 0.0, 0.0};
  std::fill(free_.begin(), free_.end(), 1);
  if (wd_track_) wd_track_->clear(), ws_track_->clear();
  have_wd_unwrapped_ = false;
  wd_unwrapped_deg_ = 0.0;
}

int InflowEstimator::slot(int age) const { return ((head_ - 1 - age) % cap_ + cap_) % cap_; }

void InflowEstimator::push(const double *ws_mps, const double *wd_deg, const unsigned char *ws_ok,
                           const unsigned char *wd_ok) {
  const size_t base = static_cast<size_t>(head_) * static_cast<size_t>(n_);
  for (int i = 0; i < n_; ++i) {
    ws_[base + i] = ws_mps[i];
    wd_[base + i] = wd_deg[i];
    ws_ok_[base + i] = (!ws_ok || ws_ok[i]) && std::isfinite(ws_mps[i]) && ws_mps[i] >= 0.0;
    wd_ok_[base + i] = (!wd_ok || wd_ok[i]) && std::isfinite(wd_deg[i]);
  }
  head_ = (head_ + 1) % cap_;
  count_ = std::min(count_ + 1, cap_);
  if (wd_track_) push_farm_means(ws_mps, wd_deg, base);
}

// kAdaptive: this step's farm means into the trackers: the usable vanes' circular mean (every
// vane's, or the free-stream ones' as of the last update), unwrapped against the series so far,
// and the usable free-stream anemometers' mean.
void InflowEstimator::push_farm_means(const double *ws_mps, const double *wd_deg, size_t base) {
  double ref = 0.0, wd_sum = 0.0, ws_sum = 0.0;
  int n_wd = 0, n_ws = 0;
  double wd_now = 0.0;  // before the first update: which turbines are free from this step's vanes
  if (!have_ema_ && mean_wd_deg(false, &wd_now)) find_free_stream(wd_now, nullptr);
  for (int i = 0; i < n_; ++i) {
    if (wd_ok_[base + i] && (cfg_.wd_from_all_vanes || free_[i])) {
      if (n_wd == 0) ref = wd_deg[i];
      wd_sum += wrap180_deg(wd_deg[i] - ref);
      ++n_wd;
    }
    if (ws_ok_[base + i] && free_[i]) ws_sum += ws_mps[i], ++n_ws;
  }
  if (n_wd > 0) {
    const double mean = ref + wd_sum / n_wd;
    wd_unwrapped_deg_ = have_wd_unwrapped_ ? wd_unwrapped_deg_ + wrap180_deg(mean - wd_unwrapped_deg_) : wrap360_deg(mean);
    have_wd_unwrapped_ = true;
  }
  wd_track_->push(wd_unwrapped_deg_, n_wd > 0);
  ws_track_->push(n_ws > 0 ? ws_sum / n_ws : 0.0, n_ws > 0);
}

// Circular mean over the ws/wd window: the mean of the differences to the newest usable sample.
bool InflowEstimator::mean_wd_deg(bool free_only, double *out) const {
  const int held = std::min(count_, k_);
  double ref = 0.0, sum = 0.0;
  int used = 0;
  for (int a = 0; a < held; ++a) {
    const size_t base = static_cast<size_t>(slot(a)) * static_cast<size_t>(n_);
    for (int i = 0; i < n_; ++i) {
      if (!wd_ok_[base + i] || (free_only && !free_[i])) continue;
      if (used == 0) ref = wd_[base + i];
      sum += wrap180_deg(wd_[base + i] - ref);
      ++used;
    }
  }
  if (used == 0) return false;
  *out = wrap360_deg(ref + sum / used);
  return true;
}

// i is waked when an in-service j lies upstream within the wake cone; at least the most upstream
// turbine stays free.
void InflowEstimator::find_free_stream(double wd_deg, const unsigned char *out_of_service) {
  const double ex = -std::sin(wd_deg * kDegToRad), ey = -std::cos(wd_deg * kDegToRad);  // the flow's direction
  int upstream = 0, n_free = 0;
  double along_min = 0.0;
  for (int i = 0; i < n_; ++i) {
    const double along_i = x_m_[i] * ex + y_m_[i] * ey;
    if (i == 0 || along_i < along_min) along_min = along_i, upstream = i;
    bool waked = false;
    for (int j = 0; j < n_ && !waked; ++j) {
      if (j == i || (out_of_service && out_of_service[j])) continue;
      const double dx = x_m_[i] - x_m_[j], dy = y_m_[i] - y_m_[j];
      const double along = dx * ex + dy * ey, lateral = -dx * ey + dy * ex;
      waked = along > 0.0 && std::fabs(lateral) < cfg_.wake_half_width_D * cfg_.diameter_m + cfg_.wake_spread * along;
    }
    free_[i] = waked ? 0 : 1;
    n_free += free_[i];
  }
  if (n_free == 0) free_[upstream] = 1;
}

// The free-stream anemometers: the mean over the ws window and TI over the TI window, each turbine's
// own statistics averaged over those that have samples.
bool InflowEstimator::ws_stats(int ti_steps, double *ws_mean_mps, double *ti) const {
  double ws_sum = 0.0, ti_sum = 0.0;
  int n_ws = 0, n_ti = 0;
  for (int i = 0; i < n_; ++i) {
    if (!free_[i]) continue;
    double s = 0.0, s_ti = 0.0, ss_ti = 0.0;
    int m = 0, m_ti = 0;
    for (int a = 0; a < std::min(count_, cap_); ++a) {
      const size_t c = static_cast<size_t>(slot(a)) * static_cast<size_t>(n_) + static_cast<size_t>(i);
      if (!ws_ok_[c]) continue;
      if (a < k_) s += ws_[c], ++m;
      if (a < ti_steps) s_ti += ws_[c], ss_ti += ws_[c] * ws_[c], ++m_ti;
    }
    if (m > 0) ws_sum += s / m, ++n_ws;
    if (m_ti >= kMinTiSamples) {
      const double mean = s_ti / m_ti;
      const double var = std::max(0.0, (ss_ti - m_ti * mean * mean) / (m_ti - 1));
      if (mean >= cfg_.ws_min_mps) ti_sum += std::sqrt(var) / mean, ++n_ti;
    }
  }
  if (n_ws == 0 || n_ti == 0 || !(ws_sum / n_ws >= cfg_.ws_min_mps)) return false;
  *ws_mean_mps = ws_sum / n_ws;
  *ti = std::clamp(ti_sum / n_ti, cfg_.ti_min, cfg_.ti_max);
  return true;
}

bool InflowEstimator::update(const unsigned char *out_of_service, Inflow *out) {
  double wd_ref = 0.0;  // where the wakes go: the estimate so far, else every vane's mean
  if (have_ema_) wd_ref = ema_.wd_deg;
  else if (!mean_wd_deg(false, &wd_ref)) return false;
  find_free_stream(wd_ref, out_of_service);
  Inflow w{};
  if (wd_track_) {
    if (!update_adaptive(&w)) return false;
    window_ = ema_ = w;
    have_ema_ = true;
    if (out) *out = ema_;
    return true;
  }
  // Faulted free-stream sensors: the wd from every usable vane (waked vanes still point along the
  // flow), the ws and TI kept from the estimate so far (waked anemometers read the deficit).
  if (!mean_wd_deg(!cfg_.wd_from_all_vanes, &w.wd_deg) && !mean_wd_deg(false, &w.wd_deg)) return false;
  if (!ws_stats(k_ti_, &w.ws_mps, &w.ti)) {
    if (!have_ema_) return false;
    w.ws_mps = ema_.ws_mps;
    w.ti = ema_.ti;
  }
  window_ = w;
  if (!have_ema_) {
    ema_ = w;
    have_ema_ = true;
  } else {
    const double a = cfg_.ema_weight;
    ema_.ws_mps += a * (w.ws_mps - ema_.ws_mps);
    ema_.ti += a * (w.ti - ema_.ti);
    ema_.wd_deg = wrap360_deg(ema_.wd_deg + a * wrap180_deg(w.wd_deg - ema_.wd_deg));
  }
  if (out) *out = ema_;
  return true;
}

// kAdaptive: wd and ws from their trackers; TI as the EMA filter's but over the ws segment when
// that is shorter than the TI window (never under two fast windows: a std needs samples).
bool InflowEstimator::update_adaptive(Inflow *w) {
  double wd = 0.0, ws = 0.0, ws_window = 0.0, ti = 0.0;
  if (!wd_track_->update(&wd)) {
    if (!have_ema_) return false;
    wd = ema_.wd_deg;
  }
  const bool have_ws = ws_track_->update(&ws);
  const int ti_steps = std::min(k_ti_, std::max(ws_track_->segment_steps(), 2 * ws_track_->config().fast_steps));
  if (!have_ws || !ws_stats(ti_steps, &ws_window, &ti)) {
    if (!have_ema_) return false;
    ws = ema_.ws_mps;
    ti = ema_.ti;
  }
  *w = Inflow{ws, wrap360_deg(wd), ti};
  return true;
}

}  // namespace ctrl
