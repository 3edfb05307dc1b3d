// Standalone mode: one farm, no LCM; holds yaw offsets, prints statistics as one JSON line.
#include "standalone.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace sim {
namespace {

std::string json_list(const std::vector<double> &v) {
  std::ostringstream out;
  out.precision(10);
  out << "[";
  for (size_t i = 0; i < v.size(); ++i) out << (i ? "," : "") << v[i];
  out << "]";
  return out.str();
}

struct YawStep {
  bool active = false;
  double t_s = 0.0;
  int turbine = 0;
  double yaw_deg = 0.0;
};

bool parse_yaw_step(const std::string &spec, int n, YawStep *out, std::string *error) {
  if (spec.empty()) return true;
  double t = 0, turbine = 0, yaw = 0;
  char c1 = 0, c2 = 0;
  std::istringstream in(spec);
  if (!(in >> t >> c1 >> turbine >> c2 >> yaw) || c1 != ':' || c2 != ':' || turbine < 0 || turbine >= n ||
      std::fabs(yaw) > 90.0 || t < 0) {
    *error = "--yaw-step: '" + spec + "' is not T:TURBINE:DEG with a valid turbine and |DEG| <= 90";
    return false;
  }
  *out = {true, t, static_cast<int>(turbine), yaw};
  return true;
}

}  // namespace

int run_standalone(const SimOptions &o) {
  std::string error;
  Scenario scenario;
  const InflowState base{o.ws_mps, o.wd_deg, o.ti};
  if (!parse_scenario(o.scenario, base, &scenario, &error)) {
    std::fprintf(stderr, "wakesteer-sim: %s\n", error.c_str());
    return 2;
  }
  Farm farm(o.farm);
  for (const Failure &f : o.failures) {  // validated with the options
    farm.add_failure(f, nullptr);
    std::fprintf(stderr, "wakesteer-sim: failure %s\n", describe_failure(f).c_str());
  }
  const int n = farm.n_turbines();
  YawStep yaw_step;
  if (!parse_yaw_step(o.yaw_step, n, &yaw_step, &error)) {
    std::fprintf(stderr, "wakesteer-sim: %s\n", error.c_str());
    return 2;
  }
  std::vector<double> yaw(o.hold_yaw_deg);
  yaw.resize(n, 0.0);
  const auto wall0 = std::chrono::steady_clock::now();
  const uint64_t field = o.field < 0 ? o.seed : static_cast<uint64_t>(o.field);
  if (!farm.reset(o.seed, field, scenario, yaw.data(), &error)) {
    std::fprintf(stderr, "wakesteer-sim: %s\n", error.c_str());
    return 2;
  }
  std::ofstream trace;
  if (!o.trace_csv.empty()) {
    trace.open(o.trace_csv);
    if (!trace) {
      std::fprintf(stderr, "wakesteer-sim: cannot write %s\n", o.trace_csv.c_str());
      return 2;
    }
    trace << "t_s,ws_mps_inflow,wd_deg_inflow";
    for (int i = 0; i < n; ++i) trace << ",power_w_" << i << ",ws_mps_" << i << ",yaw_deg_" << i;
    trace << "\n";
  }
  std::vector<double> power_sum(n, 0.0), ws_sum(n, 0.0);
  std::vector<TurbineTruth> truth(n);
  long samples = 0;
  const double t_end = o.burn_in_s + o.duration_s;
  const long n_steps = static_cast<long>(std::llround(t_end / o.farm.dt_s));
  for (long k = 0; k < n_steps; ++k) {
    if (yaw_step.active && farm.t_s() + 1e-9 >= yaw_step.t_s) {
      yaw[yaw_step.turbine] = yaw_step.yaw_deg;
      yaw_step.active = false;
    }
    if (!farm.set_yaw_command(yaw.data(), nullptr, &error) || !farm.step(&error)) {
      std::fprintf(stderr, "wakesteer-sim: %s\n", error.c_str());
      return 1;
    }
    farm.turbine_truth(truth.data());
    if (trace.is_open()) {
      const InflowState in = farm.truth();
      trace << farm.t_s() << "," << in.ws_mps << "," << in.wd_deg;
      for (int i = 0; i < n; ++i)
        trace << "," << truth[i].power_w << "," << truth[i].rotor_ws_mps << "," << truth[i].yaw_offset_deg;
      trace << "\n";
    }
    if (farm.t_s() > o.burn_in_s + 1e-9) {
      for (int i = 0; i < n; ++i) {
        power_sum[i] += truth[i].power_w;
        ws_sum[i] += truth[i].rotor_ws_mps;
      }
      ++samples;
    }
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (!o.flow_csv.empty()) {
    std::ofstream flow(o.flow_csv);
    const double d = o.farm.turbine.diameter_m > 0 ? o.farm.turbine.diameter_m : 178.3;
    double x_lo = 1e300, x_hi = -1e300, y_lo = 1e300, y_hi = -1e300;
    for (int i = 0; i < n; ++i) {
      x_lo = std::min(x_lo, o.farm.x_m[i]);
      x_hi = std::max(x_hi, o.farm.x_m[i]);
      y_lo = std::min(y_lo, o.farm.y_m[i]);
      y_hi = std::max(y_hi, o.farm.y_m[i]);
    }
    std::vector<double> px, py, ws;
    for (double x = x_lo - 2 * d; x <= x_hi + 6 * d; x += d / 8)
      for (double y = y_lo - 2.5 * d; y <= y_hi + 2.5 * d; y += d / 16) {
        px.push_back(x);
        py.push_back(y);
      }
    ws.resize(px.size());
    farm.flow_field(static_cast<int>(px.size()), px.data(), py.data(), ws.data());
    flow << "x_m,y_m,ws_mps\n";
    for (size_t k = 0; k < px.size(); ++k) flow << px[k] << "," << py[k] << "," << ws[k] << "\n";
  }
  std::vector<double> mean_power(n), mean_ws(n);
  double farm_power = 0.0;
  for (int i = 0; i < n; ++i) {
    mean_power[i] = samples ? power_sum[i] / static_cast<double>(samples) : 0.0;
    mean_ws[i] = samples ? ws_sum[i] / static_cast<double>(samples) : 0.0;
    farm_power += mean_power[i];
  }
  const double sim_s = farm.t_s();
  std::printf("{\"mean_turbine_power_w\":%s,\"mean_farm_power_w\":%.3f,\"mean_turbine_ws_mps\":%s,"
              "\"samples\":%ld,\"sim_s\":%.3f,\"wall_s\":%.6f,\"rtf\":%.1f,\"seed\":%llu,\"field\":%llu,\"dt_s\":%g}\n",
              json_list(mean_power).c_str(), farm_power, json_list(mean_ws).c_str(), samples, sim_s, wall_s,
              wall_s > 0 ? sim_s / wall_s : 0.0, static_cast<unsigned long long>(o.seed),
              static_cast<unsigned long long>(field), o.farm.dt_s);
  return 0;
}

}  // namespace sim
