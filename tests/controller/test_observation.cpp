// The policies' rolling-mean observation (observation.hpp): tag grammar, window means,
// wrap-around, and the core computing it from every stepped measurement.
//   test_ctrl_observation            unit checks
//   test_ctrl_observation K < lines  prints the window mean after each line "ws.. wd.. yaw.." of
//                                    3 turbines (%.9g: every float exactly) and the farm's wd
//                                    reference of it (%.17g), for the Python test that compares
//                                    obs.py's window_mean and farm_wd_reference bit for bit
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>

#include "control.hpp"
#include "observation.hpp"
#include "test_check.h"

static void test_tags() {
  ctrl::ObsLayout l;
  std::string why;
  CHECK(ctrl::parse_obs_tag("raw ws,wd,yaw per turbine", 5.0, &l, &why) && l.window_steps == 1 && !l.prev_action);
  CHECK(ctrl::parse_obs_tag("raw ws,wd,yaw per turbine mean 60s", 5.0, &l, &why) && l.window_steps == 12);
  CHECK(ctrl::parse_obs_tag("raw ws,wd,yaw per turbine mean 10s +prev action", 5.0, &l, &why) && l.window_steps == 2 &&
        l.prev_action);
  CHECK(ctrl::parse_obs_tag("raw ws,wd,yaw per turbine +prev action", 5.0, &l, &why) && l.window_steps == 1 && l.prev_action);
  CHECK(ctrl::parse_obs_tag("random", 5.0, &l, &why) && l.window_steps == 1 && !l.prev_action);  // another tool's file
  CHECK(!ctrl::parse_obs_tag("raw ws,wd,yaw per turbine mean 7s", 5.0, &l, &why) && why.find("whole number") != std::string::npos);
  CHECK(!ctrl::parse_obs_tag("raw ws,wd,yaw per turbine mean 99999s", 5.0, &l, &why));
  CHECK(!ctrl::parse_obs_tag("raw ws,wd,yaw per turbine mean xs", 5.0, &l, &why));
  CHECK(!ctrl::parse_obs_tag("raw ws,wd,yaw per turbine median 60s", 5.0, &l, &why) && why.find("median") != std::string::npos);
}

static void test_window() {
  ctrl::ObsWindow w(1, 3);
  float o[3];
  w.mean(o);
  CHECK(o[0] == 0.0f && w.empty());
  const double ws[4] = {8, 9, 10, 11}, wd[4] = {358, 2, 4, 0}, yaw[4] = {0, 3, 6, 9};
  for (int k = 0; k < 4; ++k) w.push(&ws[k], &wd[k], &yaw[k]);
  w.mean(o);  // the last 3: ws 9, 10, 11; wd 2, 4, 0 around 0; yaw 3, 6, 9
  CHECK(o[0] == 10.0f && o[2] == 6.0f);
  CHECK(std::fabs(o[1] - 2.0f) < 1e-5f);
  const double wrap_ws[2] = {1, 1}, wrap_wd[2] = {359, 1}, wrap_yaw[2] = {0, 0};
  ctrl::ObsWindow v(1, 2);
  for (int k = 0; k < 2; ++k) v.push(&wrap_ws[k], &wrap_wd[k], &wrap_yaw[k]);
  v.mean(o);
  CHECK(o[1] == 0.0f);  // 359 and 1 average to north, not to 180
  w.clear();
  w.push(&ws[0], &wd[0], &yaw[0]);
  w.mean(o);
  CHECK(o[0] == 8.0f && o[1] == 358.0f && o[2] == 0.0f);  // one sample: itself
  const float farm[9] = {10, 358, 0, 10, 4, 0, 10, 1, 0};  // wd 358, 4, 1: the mean is 1 (north + 1)
  CHECK(std::fabs(ctrl::farm_wd_reference(farm, 3) - 1.0) < 1e-12);
  const float row[9] = {10, 265, 0, 10, 266, 0, 10, 267, 0};
  CHECK(std::fabs(ctrl::farm_wd_reference(row, 3) - 266.0) < 1e-12);
}

static int print_means(int k) {
  ctrl::ObsWindow w(3, k);
  std::string line;
  float o[9];
  while (std::getline(std::cin, line)) {
    std::istringstream in(line);
    double v[9];
    for (double &x : v)
      if (!(in >> x)) return 2;
    w.push(v, v + 3, v + 6);
    w.mean(o);
    for (int i = 0; i < 9; ++i) std::printf(i ? " %.9g" : "%.9g", static_cast<double>(o[i]));
    std::printf(" %.17g\n", ctrl::farm_wd_reference(o, 3));
  }
  return 0;
}

int main(int argc, char **argv) {
  if (argc == 2) return print_means(std::atoi(argv[1]));
  test_tags();
  test_window();
  return TEST_RESULT();
}
