#include "observation.hpp"

#include <cmath>
#include <cstdlib>
#include <stdexcept>

namespace ctrl {
namespace {

bool starts_with(const std::string &s, const std::string &prefix) { return s.compare(0, prefix.size(), prefix) == 0; }

}  // namespace

bool parse_obs_tag(const std::string &tag, double dt_s, ObsLayout *out, std::string *why) {
  ObsLayout layout;
  const std::string base = kObsTagBase;
  if (!starts_with(tag, base)) {  // a file that names no layout of this grammar: one sample, as before
    *out = layout;
    return true;
  }
  std::string rest = tag.substr(base.size());
  if (starts_with(rest, " mean ")) {
    const char *p = rest.c_str() + 6;
    char *end = nullptr;
    const long window_s = std::strtol(p, &end, 10);
    const double steps = static_cast<double>(window_s) / dt_s;
    if (end == p || *end != 's' || window_s <= 0 || std::fabs(steps - std::round(steps)) > 1e-9 ||
        steps > kMaxObsWindowSteps) {
      *why = "observation '" + tag + "': its window is not a whole number of " + std::to_string(dt_s) +
             " s steps up to " + std::to_string(kMaxObsWindowSteps);
      return false;
    }
    layout.window_steps = static_cast<int>(std::lround(steps));
    rest = std::string(end + 1);
  }
  if (rest == " +prev action") {
    layout.prev_action = true;
  } else if (!rest.empty()) {
    *why = "observation '" + tag + "': '" + rest + "' is not one this controller computes";
    return false;
  }
  *out = layout;
  return true;
}

double farm_wd_reference(const float *obs, int n_turbines) {
  const double w0 = static_cast<double>(obs[1]);
  double d = 0.0;
  for (int i = 0; i < n_turbines; ++i) d += wrap180_deg(static_cast<double>(obs[3 * i + 1]) - w0);
  return wrap360_deg(w0 + d / static_cast<double>(n_turbines));
}

ObsWindow::ObsWindow(int n_turbines, int window_steps) : n_(n_turbines), k_(window_steps) {
  if (n_ < 1 || k_ < 1 || k_ > kMaxObsWindowSteps) throw std::invalid_argument("observation window: bad size");
  for (auto *v : {&ws_, &wd_, &yaw_}) v->assign(static_cast<size_t>(n_) * k_, 0.0);
}

void ObsWindow::push(const double *ws_mps, const double *wd_deg, const double *yaw_deg) {
  const size_t at = static_cast<size_t>(head_) * n_;
  for (int i = 0; i < n_; ++i) {
    ws_[at + i] = ws_mps[i];
    wd_[at + i] = wd_deg[i];
    yaw_[at + i] = yaw_deg[i];
  }
  head_ = (head_ + 1) % k_;
  if (count_ < k_) ++count_;
}

void ObsWindow::mean(float *obs_out) const {
  if (count_ == 0) {  // nothing measured yet
    for (int i = 0; i < 3 * n_; ++i) obs_out[i] = 0.0f;
    return;
  }
  const int newest = (head_ + k_ - 1) % k_, oldest = (head_ + k_ - count_) % k_;
  const double n = static_cast<double>(count_);
  for (int i = 0; i < n_; ++i) {
    const double ref = wd_[static_cast<size_t>(newest) * n_ + i];
    double ws = 0.0, dwd = 0.0, yaw = 0.0;  // summed oldest to newest (obs.py: the same order)
    for (int j = 0; j < count_; ++j) {
      const size_t at = static_cast<size_t>((oldest + j) % k_) * n_ + i;
      ws += ws_[at];
      dwd += wrap180_deg(wd_[at] - ref);
      yaw += yaw_[at];
    }
    obs_out[3 * i] = static_cast<float>(ws / n);
    obs_out[3 * i + 1] = static_cast<float>(wrap360_deg(ref + dwd / n));
    obs_out[3 * i + 2] = static_cast<float>(yaw / n);
  }
}

}  // namespace ctrl
