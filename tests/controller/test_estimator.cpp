// The classical inflow estimate (controller/core/inflow_estimator.hpp) and the yaw table
// (yaw_table.hpp): window means, TI, the EMA over decisions, free-stream turbines, faulted sensors
// left out, the wd wrap; the table's parser (good and bad files) and its interpolation.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "inflow_estimator.hpp"
#include "test_check.h"
#include "yaw_table.hpp"

namespace {

const std::vector<double> kRowX{0.0, 891.5, 1783.0}, kRowY{0.0, 0.0, 0.0};

// T0's anemometer: 10 m/s + a known wave; the waked turbines read the deficit (ignored).
double ws0(int k) { return 10.0 + 0.7 * std::sin(0.9 * k); }
double wd0(int k) { return 268.0 + (k % 2 ? 1.0 : -1.0); }

void push_row(ctrl::InflowEstimator &e, int k, double dwd = 0.0, const unsigned char *ws_ok = nullptr) {
  const double ws[3] = {ws0(k), 7.0, 6.0}, wd[3] = {wd0(k) + dwd, 280.0, 281.0};
  e.push(ws, wd, ws_ok, nullptr);
}

double s_last_minute() {
  double s = 0;
  for (int k = 188; k < 200; ++k) s += ws0(k);
  return s / 12.0;
}

void test_window_means_ti_and_free_stream() {
  ctrl::InflowEstimatorConfig c;  // 60 s window, 600 s for TI, dt 5 s
  ctrl::InflowEstimator e(c, kRowX, kRowY);
  CHECK(e.window_steps() == 12 && e.ti_window_steps() == 120);
  for (int k = 0; k < 200; ++k) push_row(e, k);
  ctrl::Inflow est{};
  CHECK(e.update(nullptr, &est));
  CHECK(e.free_stream(0) && !e.free_stream(1) && !e.free_stream(2));
  double s = 0, s2 = 0;
  for (int k = 188; k < 200; ++k) s += ws0(k);
  CHECK_NEAR(est.ws_mps, s / 12.0, 1e-12);  // T0 alone over the last minute
  s = 0;
  for (int k = 80; k < 200; ++k) s += ws0(k), s2 += ws0(k) * ws0(k);
  const double mean = s / 120.0, sd = std::sqrt((s2 - 120.0 * mean * mean) / 119.0);
  CHECK_NEAR(est.ti, sd / mean, 1e-12);      // std / mean over ten minutes
  CHECK(est.ti > 0.04 && est.ti < 0.06);     // the wave's 0.7 / sqrt(2) / 10
  CHECK_NEAR(est.wd_deg, 268.0, 1e-9);       // the waked vanes (280, 281) are not read
  ctrl::InflowEstimatorConfig all = c;  // --estimate-wd all: every usable vane
  all.wd_from_all_vanes = true;
  ctrl::InflowEstimator a(all, kRowX, kRowY);
  for (int k = 0; k < 200; ++k) push_row(a, k);
  CHECK(a.update(nullptr, &est));
  CHECK_NEAR(est.wd_deg, (268.0 + 280.0 + 281.0) / 3.0, 1e-9);
  CHECK_NEAR(est.ws_mps, s_last_minute(), 1e-12);  // the ws still from the free stream alone
}

void test_ema_over_decisions_and_wrap() {
  ctrl::InflowEstimatorConfig c;
  ctrl::InflowEstimator e(c, kRowX, kRowY);
  for (int k = 0; k < 12; ++k) push_row(e, k);
  ctrl::Inflow est{};
  CHECK(e.update(nullptr, &est) && std::fabs(est.wd_deg - 268.0) < 1e-9);
  for (int k = 12; k < 24; ++k) push_row(e, k, 10.0);  // the wind turns 10 deg within a minute
  CHECK(e.update(nullptr, &est));
  CHECK_NEAR(e.window_mean().wd_deg, 278.0, 1e-9);
  CHECK_NEAR(est.wd_deg, 268.0 + 0.3 * 10.0, 1e-9);  // the EMA: a third of the way
  // Across north: samples at 358/2 deg mean 0, not 180.
  const std::vector<double> x{0.0}, y{0.0};
  ctrl::InflowEstimator n(c, x, y);
  for (int k = 0; k < 12; ++k) {
    const double ws = 10.0 + 0.1 * (k % 3), wd = k % 2 ? 2.0 : 358.0;
    n.push(&ws, &wd, nullptr, nullptr);
  }
  CHECK(n.update(nullptr, &est));
  CHECK(std::fabs(est.wd_deg) < 1e-9 || std::fabs(est.wd_deg - 360.0) < 1e-9);
}

void test_free_stream_geometry() {
  ctrl::InflowEstimatorConfig c;
  // Side by side at 270: both free; at 0 deg (from the north) the northern one wakes the other.
  const std::vector<double> x{0.0, 0.0}, y{0.0, 5 * 178.3};
  ctrl::InflowEstimator e(c, x, y);
  for (int k = 0; k < 12; ++k) {
    const double ws[2] = {10.0 + 0.2 * (k % 2), 9.0 + 0.2 * (k % 2)}, wd[2] = {270.0, 270.0};
    e.push(ws, wd, nullptr, nullptr);
  }
  ctrl::Inflow est{};
  CHECK(e.update(nullptr, &est) && e.free_stream(0) && e.free_stream(1));
  CHECK_NEAR(est.ws_mps, 9.6, 1e-12);  // both anemometers' means, averaged
  ctrl::InflowEstimator f(c, x, y);
  for (int k = 0; k < 12; ++k) {
    const double ws[2] = {7.0 + 0.2 * (k % 2), 10.0 + 0.2 * (k % 2)}, wd[2] = {0.5, 359.5};
    f.push(ws, wd, nullptr, nullptr);
  }
  CHECK(f.update(nullptr, &est) && !f.free_stream(0) && f.free_stream(1));
  CHECK_NEAR(est.ws_mps, 10.1, 1e-12);
  // A tripped T0 sheds no wake: T1 is free stream too; T2 stays in T1's wake.
  ctrl::InflowEstimator r(c, kRowX, kRowY);
  for (int k = 0; k < 12; ++k) push_row(r, k);
  const unsigned char out[3] = {1, 0, 0};
  CHECK(r.update(out, &est) && r.free_stream(0) && r.free_stream(1) && !r.free_stream(2));
  // At 265 deg T1 sits 0.44 D off T0's axis: still waked (the cone is 1 D + 0.1 x wide).
  ctrl::InflowEstimator w(c, kRowX, kRowY);
  for (int k = 0; k < 12; ++k) {
    const double ws[3] = {10.0 + 0.1 * (k % 2), 8, 7}, wd[3] = {265, 265, 265};
    w.push(ws, wd, nullptr, nullptr);
  }
  CHECK(w.update(nullptr, &est) && w.free_stream(0) && !w.free_stream(1) && !w.free_stream(2));
}

void test_faulted_sensors_left_out() {
  ctrl::InflowEstimatorConfig c;
  ctrl::InflowEstimator e(c, kRowX, kRowY);
  const unsigned char bad0[3] = {0, 1, 1};
  for (int k = 0; k < 120; ++k) push_row(e, k);
  for (int k = 120; k < 126; ++k) {  // T0's anemometer garbage, flagged, for half the window
    const double ws[3] = {40.0, 7.0, 6.0}, wd[3] = {wd0(k), 280.0, 281.0};
    e.push(ws, wd, bad0, nullptr);
  }
  ctrl::Inflow est{};
  CHECK(e.update(nullptr, &est));
  double s = 0;
  for (int k = 114; k < 120; ++k) s += ws0(k);
  CHECK_NEAR(est.ws_mps, s / 6.0, 1e-12);  // the six good samples of the window
  // Nothing usable at all: no estimate.
  ctrl::InflowEstimator none(c, kRowX, kRowY);
  const unsigned char no[3] = {0, 0, 0};
  const double ws[3] = {10, 7, 6}, wd[3] = {270, 270, 270};
  for (int k = 0; k < 12; ++k) none.push(ws, wd, no, no);
  CHECK(!none.update(nullptr, &est) && !none.has_estimate());
  // A NaN reading is never used, flagged or not.
  ctrl::InflowEstimator nan(c, kRowX, kRowY);
  const double ws_nan[3] = {std::nan(""), 7, 6};
  for (int k = 0; k < 12; ++k) nan.push(ws_nan, wd, nullptr, nullptr);
  CHECK(!nan.update(nullptr, &est));
}

const char *kGoodTable = R"({"format": "wakesteer-yaw-table", "version": 1,
  "layout": {"x_m": [0, 891.5, 1783], "y_m": [0, 0, 0]}, "model": "niayifar-jimenez",
  "wd_deg": [0, 90, 180, 270], "ws_mps": [8, 12],
  "yaw_deg": [[[0, 0, 0], [10, 0, 0], [20, 0, 0], [30, 0, 0]],
              [[0, 0, 0], [ 0, 4, 0], [ 0, 8, 0], [ 0,12, 0]]],
  "command": "test", "git_revision": "x"})";

void test_table_interpolation() {
  ctrl::YawTable t;
  std::string why;
  CHECK(ctrl::parse_yaw_table(kGoodTable, &t, &why));
  CHECK(t.periodic && t.n_turbines() == 3 && t.model == "niayifar-jimenez");
  double y[3];
  t.lookup(135.0, 8.0, y);
  CHECK_NEAR(y[0], 15.0, 1e-12);
  t.lookup(135.0, 10.0, y);  // bilinear: half of (15, 0, 0) and (0, 6, 0)
  CHECK_NEAR(y[0], 7.5, 1e-12);
  CHECK_NEAR(y[1], 3.0, 1e-12);
  t.lookup(315.0, 4.0, y);  // across 360 (30 -> 0), ws clamped to 8
  CHECK_NEAR(y[0], 15.0, 1e-12);
  t.lookup(-45.0, 30.0, y);  // = 315, ws clamped to 12: (0, 12, 0) -> (0, 0, 0)
  CHECK_NEAR(y[1], 6.0, 1e-12);
  CHECK(ctrl::yaw_table_fits(t, kRowX, kRowY, &why));
  CHECK(!ctrl::yaw_table_fits(t, {0.0, 891.5}, {0.0, 0.0}, &why) && why.find("3 turbines") != std::string::npos);
  CHECK(!ctrl::yaw_table_fits(t, {0.0, 900.0, 1783.0}, kRowY, &why));
  // A sector table (260-280): greedy outside it.
  ctrl::YawTable s;
  CHECK(ctrl::parse_yaw_table(R"({"format":"wakesteer-yaw-table","version":1,"layout":{"x_m":[0],"y_m":[0]},
      "wd_deg":[260,270,280],"ws_mps":[10],"yaw_deg":[[[5],[10],[-5]]]})", &s, &why));
  CHECK(!s.periodic);
  s.lookup(275.0, 10.0, y);
  CHECK_NEAR(y[0], 2.5, 1e-12);
  s.lookup(290.0, 10.0, y);
  CHECK(y[0] == 0.0);
}

void test_bad_tables_refused() {
  const std::string base = kGoodTable;
  auto with = [&](const std::string &from, const std::string &to) {
    std::string s = base;
    const size_t at = s.find(from);
    CHECK(at != std::string::npos);
    return at == std::string::npos ? s : s.replace(at, from.size(), to);
  };
  struct Case { std::string text, expect; } cases[] = {
      {"", "not a JSON object"},
      {"[1, 2]", "not a JSON object"},
      {base.substr(0, base.size() / 2), "not a JSON object"},  // truncated
      {with("\"version\": 1", "\"version\": 2"), "'version'"},
      {with("wakesteer-yaw-table", "other"), "'format'"},
      {with("\"wd_deg\": [0, 90, 180, 270]", "\"wd_deg\": [0, 180, 90, 270]"), "ascending"},
      {with("\"wd_deg\": [0, 90, 180, 270]", "\"wd_deg\": [0, 90, 180, 360]"), "[0, 360)"},
      {with("[20, 0, 0]", "[20, 0]"), "one offset a turbine"},
      {with("[20, 0, 0]", "[200, 0, 0]"), "+/-90"},
      {with("[20, 0, 0]", "[\"20\", 0, 0]"), "+/-90"},
      {with("\"ws_mps\": [8, 12]", "\"ws_mps\": [8]"), "rows of ws"},
      {with("\"command\"", "\"comand\""), "unknown key 'comand'"},
      {with("\"y_m\": [0, 0, 0]", "\"y_m\": [0, 0]"), "differ in length"},
      {with(", \"model\": \"niayifar-jimenez\"", ", \"yaw\": 1"), "unknown key"},
  };
  for (const Case &c : cases) {
    ctrl::YawTable t;
    std::string why;
    const bool ok = ctrl::parse_yaw_table(c.text, &t, &why);
    CHECK(!ok && why.find(c.expect) != std::string::npos);
    if (ok || why.find(c.expect) == std::string::npos) std::fprintf(stderr, "  got '%s', expected '%s'\n", why.c_str(), c.expect.c_str());
  }
  ctrl::YawTable t;
  std::string why;
  CHECK(!ctrl::load_yaw_table("/nonexistent/table.json", &t, &why) && why.find("cannot be read") != std::string::npos);
}

}  // namespace

int main() {
  test_window_means_ti_and_free_stream();
  test_ema_over_decisions_and_wrap();
  test_free_stream_geometry();
  test_faulted_sensors_left_out();
  test_table_interpolation();
  test_bad_tables_refused();
  return TEST_RESULT();
}
