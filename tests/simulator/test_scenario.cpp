// Unit tests of the inflow scenarios (simulator/core/scenario.hpp): each schedule kind at chosen times,
// circular wind direction, the seeded wander (bounds, determinism, independence of the caller's step),
// CSV series, and rejection of every impossible spec with a one-line message.
#include "scenario.hpp"
#include "test_check.h"
#include "wakesteer/angles.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace {

const sim::InflowState kBase{10.0, 270.0, 0.07};  // the paper's case

sim::Scenario must_parse(const std::string &spec, const sim::InflowState &base = kBase) {
  sim::Scenario sc;
  std::string err;
  if (!sim::parse_scenario(spec, base, &sc, &err)) {
    std::fprintf(stderr, "parse_scenario(\"%s\") failed unexpectedly: %s\n", spec.c_str(), err.c_str());
    ++g_failures;
  }
  return sc;
}

sim::InflowState at(const sim::Scenario &sc, double t_s, uint64_t seed = 1) {
  sim::ScenarioClock clock(sc, seed);
  CHECK(clock.advance_to(t_s));
  return clock.current();
}

// The spec must be rejected with a non-empty one-line message, which is printed.
void expect_rejected(const std::string &spec, const sim::InflowState &base = kBase) {
  sim::Scenario sc;
  sc.ws.value = -12345.0;  // sentinel: a failed parse leaves *out alone
  std::string err;
  const bool ok = sim::parse_scenario(spec, base, &sc, &err);
  if (ok) {
    std::fprintf(stderr, "spec \"%s\" was accepted but must be rejected\n", spec.c_str());
    ++g_failures;
    return;
  }
  if (err.empty() || err.find('\n') != std::string::npos) {
    std::fprintf(stderr, "spec \"%s\": error is not one non-empty line: \"%s\"\n", spec.c_str(), err.c_str());
    ++g_failures;
  }
  CHECK(sc.ws.value == -12345.0);
  std::printf("  rejected %-40s -> %s\n", ("\"" + spec + "\"").c_str(), err.c_str());
}

// Angular distance in degrees, for checks on wrapped wd.
double ang_dist(double a, double b) { return std::fabs(wakesteer::wrap180_deg(a - b)); }

void test_constant() {
  const sim::Scenario sc = must_parse("constant");
  CHECK(sc.ws.kind == sim::Schedule::Kind::Constant);
  for (double t : {0.0, 1.5, 1000.0, 1e6}) {
    const sim::InflowState s = at(sc, t);
    CHECK(s.ws_mps == 10.0);
    CHECK(s.wd_deg == 270.0);
    CHECK(s.ti == 0.07);
  }
  // The clock's state at construction is the state at t = 0.
  sim::ScenarioClock clock(sc, 3);
  CHECK(clock.time_s() == 0.0);
  CHECK(clock.current().wd_deg == 270.0);
  // wd of the base is wrapped on output.
  const sim::Scenario wrapped = must_parse("constant", sim::InflowState{8.0, 370.0, 0.1});
  CHECK_NEAR(at(wrapped, 5.0).wd_deg, 10.0, 1e-12);
  const sim::Scenario negative = must_parse("constant", sim::InflowState{8.0, -90.0, 0.1});
  CHECK_NEAR(at(negative, 5.0).wd_deg, 270.0, 1e-12);
  // Whitespace is tolerated.
  CHECK(must_parse("  constant ").wd.kind == sim::Schedule::Kind::Constant);
}

void test_step() {
  const sim::Scenario sc = must_parse("ws-step:10:8:500");
  CHECK(sc.ws.kind == sim::Schedule::Kind::Step);
  CHECK(sc.wd.kind == sim::Schedule::Kind::Constant);
  CHECK(at(sc, 0.0).ws_mps == 10.0);
  CHECK(at(sc, 499.999).ws_mps == 10.0);
  CHECK(at(sc, 500.0).ws_mps == 8.0);
  CHECK(at(sc, 2000.0).ws_mps == 8.0);
  CHECK(at(sc, 2000.0).wd_deg == 270.0);  // unmentioned quantities stay at the base
  CHECK(at(sc, 2000.0).ti == 0.07);

  const sim::Scenario wd = must_parse("wd-step:270:280:300");
  CHECK(at(wd, 299.0).wd_deg == 270.0);
  CHECK(at(wd, 300.0).wd_deg == 280.0);
  const sim::Scenario ti = must_parse("ti-step:0.07:0.12:60");
  CHECK(at(ti, 59.9).ti == 0.07);
  CHECK(at(ti, 60.0).ti == 0.12);
  // wd step across north, values given outside [0, 360): wrapped.
  const sim::Scenario north = must_parse("wd-step:355:365:10");
  CHECK_NEAR(at(north, 0.0).wd_deg, 355.0, 1e-12);
  CHECK_NEAR(at(north, 10.0).wd_deg, 5.0, 1e-12);
}

void test_ramp() {
  const sim::Scenario sc = must_parse("wd-ramp:260:280:100:300");
  CHECK(sc.wd.kind == sim::Schedule::Kind::Ramp);
  CHECK_NEAR(at(sc, 0.0).wd_deg, 260.0, 1e-12);
  CHECK_NEAR(at(sc, 100.0).wd_deg, 260.0, 1e-12);
  CHECK_NEAR(at(sc, 150.0).wd_deg, 265.0, 1e-12);
  CHECK_NEAR(at(sc, 200.0).wd_deg, 270.0, 1e-12);
  CHECK_NEAR(at(sc, 300.0).wd_deg, 280.0, 1e-12);
  CHECK_NEAR(at(sc, 1e4).wd_deg, 280.0, 1e-12);

  const sim::Scenario ws = must_parse("ws-ramp:10:6:0:400");
  CHECK_NEAR(at(ws, 100.0).ws_mps, 9.0, 1e-12);
  CHECK_NEAR(at(ws, 400.0).ws_mps, 6.0, 1e-12);
  const sim::Scenario ti = must_parse("ti-ramp:0.05:0.15:0:100");
  CHECK_NEAR(at(ti, 25.0).ti, 0.075, 1e-12);
  // t1 == t0 is a step at t0.
  const sim::Scenario jump = must_parse("ws-ramp:10:8:50:50");
  CHECK(at(jump, 49.9).ws_mps == 10.0);
  CHECK(at(jump, 50.0).ws_mps == 8.0);

  // Circular: 350 -> 10 goes through 0 (20 deg the short way), never through 180.
  const sim::Scenario circ = must_parse("wd-ramp:350:10:0:200");
  CHECK_NEAR(at(circ, 50.0).wd_deg, 355.0, 1e-9);
  CHECK_NEAR(ang_dist(at(circ, 100.0).wd_deg, 0.0), 0.0, 1e-9);
  CHECK_NEAR(at(circ, 150.0).wd_deg, 5.0, 1e-9);
  CHECK_NEAR(at(circ, 200.0).wd_deg, 10.0, 1e-9);
  {
    sim::ScenarioClock clock(circ, 1);
    bool passed_near_zero = false, went_long_way = false, out_of_range = false;
    for (int i = 0; i <= 400; ++i) {
      clock.advance_to(0.5 * i);
      const double wd = clock.current().wd_deg;
      if (wd < 0.0 || wd >= 360.0) out_of_range = true;
      if (wd > 10.0 + 1e-9 && wd < 350.0 - 1e-9) went_long_way = true;
      if (ang_dist(wd, 0.0) < 0.06) passed_near_zero = true;
    }
    CHECK(passed_near_zero);
    CHECK(!went_long_way);
    CHECK(!out_of_range);
  }
  // And back: 10 -> 350 also through 0 (decreasing).
  const sim::Scenario back = must_parse("wd-ramp:10:350:0:100");
  CHECK_NEAR(at(back, 25.0).wd_deg, 5.0, 1e-9);
  CHECK_NEAR(at(back, 75.0).wd_deg, 355.0, 1e-9);
  // Exactly 180 apart: documented to turn clockwise (increasing wd).
  const sim::Scenario half = must_parse("wd-ramp:0:180:0:100");
  CHECK_NEAR(at(half, 50.0).wd_deg, 90.0, 1e-9);
}

std::vector<double> wd_path(const sim::Scenario &sc, uint64_t seed, double t_end, double dt) {
  std::vector<double> out;
  sim::ScenarioClock clock(sc, seed);
  for (double t = 0.0; t <= t_end; t += dt) {
    clock.advance_to(t);
    out.push_back(clock.current().wd_deg);
  }
  return out;
}

void test_wander() {
  const sim::Scenario sc = must_parse("wd-wander:260:280");
  CHECK(sc.wd.kind == sim::Schedule::Kind::Wander);
  CHECK(sc.wd.low == 260.0 && sc.wd.high == 280.0);
  CHECK(sc.wd.wander_tau_s == 600.0);
  CHECK_NEAR(sc.wd.wander_sigma_per_sqrt_s, 20.0 / std::sqrt(600.0), 1e-15);
  CHECK(sc.wd.value == 270.0);  // starts at the base
  // Bare "wd-wander" is the paper's range.
  const sim::Scenario bare = must_parse("wd-wander");
  CHECK(bare.wd.low == 260.0 && bare.wd.high == 280.0);
  // Explicit tau and sigma.
  const sim::Scenario explicit_ts = must_parse("wd-wander:250:290:300:0.4");
  CHECK(explicit_ts.wd.wander_tau_s == 300.0 && explicit_ts.wd.wander_sigma_per_sqrt_s == 0.4);
  // A base outside the range starts the wander at the centre.
  CHECK(must_parse("wd-wander:200:220").wd.value == 210.0);

  // Bounds over 1e5 s, sampled every 0.5 s (interpolated points too); statistics in line with the
  // documented defaults (near-uniform over the range).
  {
    sim::ScenarioClock clock(sc, 7);
    double lo = 1e9, hi = -1e9, sum = 0.0, sum2 = 0.0;
    long n = 0;
    bool in_bounds = true;
    for (long i = 0; i <= 200000; ++i) {
      clock.advance_to(0.5 * static_cast<double>(i));
      const sim::InflowState s = clock.current();
      if (!(s.wd_deg >= 260.0 && s.wd_deg <= 280.0)) in_bounds = false;
      if (s.ws_mps != 10.0 || s.ti != 0.07) in_bounds = false;
      lo = std::fmin(lo, s.wd_deg);
      hi = std::fmax(hi, s.wd_deg);
      sum += s.wd_deg;
      sum2 += s.wd_deg * s.wd_deg;
      ++n;
    }
    CHECK(in_bounds);
    CHECK(lo < 260.5);
    CHECK(hi > 279.5);
    const double mean = sum / static_cast<double>(n);
    const double sd = std::sqrt(sum2 / static_cast<double>(n) - mean * mean);
    CHECK_NEAR(mean, 270.0, 1.5);
    CHECK_NEAR(sd, 5.6, 0.8);
  }
  // Deterministic for a seed; different across seeds.
  {
    const std::vector<double> a = wd_path(sc, 42, 2000.0, 1.0), b = wd_path(sc, 42, 2000.0, 1.0);
    const std::vector<double> c = wd_path(sc, 43, 2000.0, 1.0);
    CHECK(a == b);
    CHECK(a != c);
    int differing = 0;
    for (std::size_t i = 0; i < a.size(); ++i) differing += a[i] != c[i];
    CHECK(differing > 1900);  // all but t = 0
    CHECK(a[0] == 270.0 && c[0] == 270.0);
  }
  // Identical whether advanced in 1 s, 5 s or irregular steps (compared at the common times, bit for
  // bit), and interpolated linearly between the internal 1 s steps.
  {
    sim::ScenarioClock one(sc, 11), five(sc, 11), irregular(sc, 11);
    uint64_t lcg = 12345;
    double t_irr = 0.0;
    bool same = true;
    for (int k = 1; k <= 4000; ++k) {  // 20000 s
      const double t = 5.0 * k;
      for (int j = 4; j >= 0; --j) one.advance_to(t - j);
      five.advance_to(t);
      // Irregular steps (0 to 7.3 s, some zero-length) up to t, then exactly t.
      for (;;) {
        lcg = lcg * 6364136223846793005ull + 1442695040888963407ull;
        const double step = static_cast<double>(lcg >> 40) / static_cast<double>(1ull << 24) * 7.3;
        if (t_irr + step >= t) break;
        t_irr += step;
        CHECK(irregular.advance_to(t_irr));
      }
      t_irr = t;
      irregular.advance_to(t);
      if (!(one.current().wd_deg == five.current().wd_deg && five.current().wd_deg == irregular.current().wd_deg))
        same = false;
    }
    CHECK(same);
    // Between internal steps: linear interpolation of the 1 s values.
    sim::ScenarioClock a(sc, 5), b(sc, 5);
    a.advance_to(12.0);
    const double x12 = a.current().wd_deg;
    a.advance_to(13.0);
    const double x13 = a.current().wd_deg;
    b.advance_to(12.25);
    CHECK_NEAR(b.current().wd_deg, x12 + 0.25 * (x13 - x12), 1e-12);
  }
  // Regression values (seed 42, default wd wander, t = 1, 10, 100, 1000 s): guards the RNG, the
  // seeding and the normal transform; the tolerance allows only rounding-level differences.
  {
    sim::ScenarioClock clock(sc, 42);
    const double times[4] = {1.0, 10.0, 100.0, 1000.0};
    const double expected[4] = {271.56139202325892, 275.18457592922584, 266.49846244099172, 277.69607720735496};
    for (int i = 0; i < 4; ++i) {
      clock.advance_to(times[i]);
      CHECK_NEAR(clock.current().wd_deg, expected[i], 1e-9);
    }
  }
  // Independent streams: the wd path does not change when ws and TI wander too, and ws/wd/TI paths
  // with the same normalised range differ from one another.
  {
    const sim::Scenario all = must_parse("wd-wander:260:280,ws-wander:8:12,ti-wander:0.05:0.09");
    CHECK(wd_path(all, 9, 1000.0, 1.0) == wd_path(sc, 9, 1000.0, 1.0));
    sim::ScenarioClock clock(all, 9);
    int same_ws_wd = 0, same_ws_ti = 0;
    bool ok = true;
    for (int t = 1; t <= 1000; ++t) {
      clock.advance_to(t);
      const sim::InflowState s = clock.current();
      const double nws = (s.ws_mps - 8.0) / 4.0, nwd = (s.wd_deg - 260.0) / 20.0, nti = (s.ti - 0.05) / 0.04;
      same_ws_wd += std::fabs(nws - nwd) < 1e-9;
      same_ws_ti += std::fabs(nws - nti) < 1e-9;
      if (s.ws_mps < 8.0 || s.ws_mps > 12.0 || s.ti < 0.05 || s.ti > 0.09) ok = false;
    }
    CHECK(ok);
    CHECK(same_ws_wd < 10);
    CHECK(same_ws_ti < 10);
  }
  // A wd wander straddling north (350..370 = 350..10 deg), results wrapped into [0, 360).
  {
    const sim::Scenario north = must_parse("wd-wander:350:370", sim::InflowState{10.0, 5.0, 0.07});
    CHECK(north.wd.value == 365.0);  // the base, 5 deg, on the unwrapped axis
    sim::ScenarioClock clock(north, 3);
    bool ok = true, saw_both_sides = false, saw_low = false, saw_high = false;
    for (int t = 0; t <= 20000; ++t) {
      clock.advance_to(t);
      const double wd = clock.current().wd_deg;
      if (!(wd >= 0.0 && wd < 360.0) || ang_dist(wd, 0.0) > 10.0 + 1e-9) ok = false;
      if (wd > 180.0) saw_low = true;
      if (wd < 180.0) saw_high = true;
    }
    saw_both_sides = saw_low && saw_high;
    CHECK(ok);
    CHECK(saw_both_sides);
  }
  // sigma 0: decays deterministically to the centre.
  {
    const sim::Scenario calm = must_parse("ws-wander:6:14:100:0");
    sim::ScenarioClock clock(calm, 1);
    clock.advance_to(100.0);
    CHECK_NEAR(clock.current().ws_mps, 10.0, 1e-12);  // base 10 is the centre
    const sim::Scenario off = must_parse("ws-wander:10:14:100:0");  // starts at 10, centre 12
    sim::ScenarioClock c2(off, 1);
    c2.advance_to(100.0);
    CHECK_NEAR(c2.current().ws_mps, 12.0 - 2.0 * std::exp(-1.0), 1e-12);
  }
  // low == high: pinned.
  CHECK(at(must_parse("ti-wander:0.1:0.1"), 50.0).ti == 0.1);
}

void test_clock_rules() {
  const sim::Scenario sc = must_parse("ws-ramp:10:8:0:100");
  sim::ScenarioClock clock(sc, 1);
  CHECK(clock.advance_to(50.0));
  CHECK(clock.advance_to(50.0));  // same time is fine
  CHECK(!clock.advance_to(49.0));  // going back is refused, state kept
  CHECK(!clock.advance_to(std::nan("")));
  CHECK(!clock.advance_to(HUGE_VAL));
  CHECK(clock.time_s() == 50.0);
  CHECK_NEAR(clock.current().ws_mps, 9.0, 1e-12);
}

std::string temp_path(const std::string &name) {
  const auto stamp = std::chrono::steady_clock::now().time_since_epoch().count();
  return (std::filesystem::temp_directory_path() /
          ("wakesteer_test_scenario_" + std::to_string(stamp) + "_" + name))
      .string();
}

std::string write_file(const std::string &name, const std::string &text) {
  const std::string path = temp_path(name);
  std::ofstream f(path);
  f << text;
  return path;
}

void test_csv() {
  std::vector<std::string> created;
  const std::string good = write_file("good.csv",
                                      "# a scenario\n"
                                      "t_s,ws_mps,wd_deg,ti\n"
                                      "\n"
                                      "0, 10, 350, 0.07\n"
                                      "# mid comment\n"
                                      "100,8,10,0.09\r\n"
                                      "300,8,30,0.05\n");
  created.push_back(good);
  const sim::Scenario sc = must_parse("csv:" + good);
  CHECK(sc.ws.kind == sim::Schedule::Kind::Series && sc.wd.kind == sim::Schedule::Kind::Series &&
        sc.ti.kind == sim::Schedule::Kind::Series);
  CHECK(sc.ws.series_t_s.size() == 3);
  {
    sim::ScenarioClock clock(sc, 1);
    CHECK(clock.current().ws_mps == 10.0);  // t = 0
    CHECK(clock.current().wd_deg == 350.0);
    clock.advance_to(50.0);
    CHECK_NEAR(clock.current().ws_mps, 9.0, 1e-12);
    CHECK_NEAR(ang_dist(clock.current().wd_deg, 0.0), 0.0, 1e-9);  // 350 -> 10 via north
    CHECK_NEAR(clock.current().ti, 0.08, 1e-12);
    clock.advance_to(75.0);
    CHECK_NEAR(clock.current().wd_deg, 5.0, 1e-9);
    clock.advance_to(100.0);
    CHECK_NEAR(clock.current().wd_deg, 10.0, 1e-12);
    clock.advance_to(200.0);
    CHECK_NEAR(clock.current().wd_deg, 20.0, 1e-12);
    CHECK_NEAR(clock.current().ti, 0.07, 1e-12);
    clock.advance_to(1e5);  // held at the end
    CHECK(clock.current().ws_mps == 8.0 && clock.current().ti == 0.05);
    CHECK_NEAR(clock.current().wd_deg, 30.0, 1e-12);
  }
  // Held at the start when the series begins after t = 0; columns in another order.
  const std::string late = write_file("late.csv", "wd_deg,t_s,ti,ws_mps\n265,100,0.06,9\n275,200,0.08,11\n");
  created.push_back(late);
  {
    const sim::Scenario s2 = must_parse("csv:" + late);
    sim::ScenarioClock clock(s2, 1);
    CHECK(clock.current().wd_deg == 265.0 && clock.current().ws_mps == 9.0 && clock.current().ti == 0.06);
    clock.advance_to(150.0);
    CHECK_NEAR(clock.current().wd_deg, 270.0, 1e-12);
    CHECK_NEAR(clock.current().ws_mps, 10.0, 1e-12);
  }
  // A single row is a constant.
  const std::string single = write_file("single.csv", "t_s,ws_mps,wd_deg,ti\n0,7,280,0.1\n");
  created.push_back(single);
  CHECK(at(must_parse("csv:" + single), 500.0).ws_mps == 7.0);

  std::printf("bad CSV files:\n");
  const struct {
    const char *name, *text;
  } bad[] = {
      {"empty.csv", ""},
      {"only_comments.csv", "# nothing\n\n"},
      {"header_only.csv", "t_s,ws_mps,wd_deg,ti\n# no rows\n"},
      {"no_header.csv", "0,10,270,0.07\n"},
      {"wrong_header.csv", "time,ws,wd,ti\n0,10,270,0.07\n"},
      {"dup_header.csv", "t_s,t_s,wd_deg,ti\n0,10,270,0.07\n"},
      {"three_fields.csv", "t_s,ws_mps,wd_deg,ti\n0,10,270\n"},
      {"five_fields.csv", "t_s,ws_mps,wd_deg,ti\n0,10,270,0.07,\n"},
      {"not_number.csv", "t_s,ws_mps,wd_deg,ti\n0,ten,270,0.07\n"},
      {"nan.csv", "t_s,ws_mps,wd_deg,ti\n0,10,nan,0.07\n"},
      {"inf.csv", "t_s,ws_mps,wd_deg,ti\ninf,10,270,0.07\n"},
      {"descending.csv", "t_s,ws_mps,wd_deg,ti\n0,10,270,0.07\n10,10,270,0.07\n5,10,270,0.07\n"},
      {"repeated_time.csv", "t_s,ws_mps,wd_deg,ti\n0,10,270,0.07\n0,9,270,0.07\n"},
      {"neg_ws.csv", "t_s,ws_mps,wd_deg,ti\n0,-1,270,0.07\n"},
      {"big_ws.csv", "t_s,ws_mps,wd_deg,ti\n0,150,270,0.07\n"},
      {"ti_percent.csv", "t_s,ws_mps,wd_deg,ti\n0,10,270,7\n"},
  };
  for (const auto &b : bad) {
    const std::string path = write_file(b.name, b.text);
    created.push_back(path);
    expect_rejected("csv:" + path);
  }
  expect_rejected("csv:" + temp_path("does_not_exist.csv"));
  expect_rejected("csv:");
  // load_scenario_csv directly: error mentions the line.
  {
    sim::Scenario s3;
    std::string err;
    const std::string path = write_file("line.csv", "# c\nt_s,ws_mps,wd_deg,ti\n0,10,270,0.07\n1,x,270,0.07\n");
    created.push_back(path);
    CHECK(!sim::load_scenario_csv(path, &s3, &err));
    CHECK(err.find(":4:") != std::string::npos);
    CHECK(err.find("ws_mps") != std::string::npos);
  }
  for (const std::string &p : created) std::remove(p.c_str());
}

void test_bad_specs() {
  std::printf("bad specs:\n");
  const char *const bad[] = {
      "",                              // empty
      " , ",                           // empty items
      "constant,",                     // trailing empty item
      "constant:5",                    // constant takes no values
      "steady",                        // unknown kind
      "wd-jump:270:280:10",            // unknown schedule kind
      "wx-step:1:2:3",                 // unknown quantity
      "wd-step:270:280",               // arity
      "wd-step:270:280:10:20",         // arity
      "wd-ramp:260:280:0",             // arity
      "ws-wander:5",                   // arity
      "ws-wander",                     // arity (only wd has a bare default)
      "wd-wander:1:2:3:4:5",           // arity
      "wd-step:abc:280:10",            // not a number
      "wd-step:270:280:",              // empty number
      "wd-step:270:28O:10",            // not a number (letter O)
      "wd-step:270:280:10s",           // trailing junk
      "ws-step:nan:8:10",              // NaN
      "ws-step:10:NaN:10",             // NaN
      "ws-step:10:inf:10",             // Inf
      "wd-ramp:260:280:0:-inf",        // Inf
      "ws-step:10:1e999:10",           // overflows to Inf
      "ws-step:-1:8:10",               // ws < 0
      "ws-ramp:10:101:0:10",           // ws > 100
      "ws-wander:-2:5",                // ws < 0 in the wander range
      "ws-wander:5:120",               // ws > 100 in the wander range
      "ti-step:0.07:1.5:10",           // TI > 1
      "ti-ramp:-0.1:0.07:0:10",        // TI < 0
      "ti-wander:0.05:7",              // TI given in percent
      "wd-ramp:260:280:600:0",         // t1 < t0
      "wd-wander:280:260",             // low > high
      "ws-wander:12:8",                // low > high
      "wd-wander:0:400",               // wd range wider than 360
      "wd-wander:260:280:0",           // tau 0
      "wd-wander:260:280:-5",          // tau < 0
      "wd-wander:260:280:600:-1",      // sigma < 0
      "wd-step:270:280:10,wd-ramp:260:280:0:10",  // wd twice
      "ws-step:10:8:5,csv:/tmp/x.csv", // csv combined
      "csv:/nonexistent/dir/none.csv", // missing file
  };
  for (const char *spec : bad) expect_rejected(spec);
  // An impossible base state.
  expect_rejected("constant", sim::InflowState{-1.0, 270.0, 0.07});
  expect_rejected("wd-step:270:280:10", sim::InflowState{10.0, 270.0, 1.5});
  expect_rejected("constant", sim::InflowState{10.0, std::nan(""), 0.07});
}

void test_validate() {
  sim::Scenario ok = must_parse("constant");
  std::string err;
  CHECK(sim::validate_scenario(ok, &err));

  sim::Scenario s = ok;
  s.wd.kind = sim::Schedule::Kind::Series;  // empty series
  CHECK(!sim::validate_scenario(s, &err) && !err.empty());
  std::printf("  validate empty series -> %s\n", err.c_str());
  s.wd.series_t_s = {0.0, 10.0, 5.0};
  s.wd.series_value = {270.0, 275.0, 280.0};
  CHECK(!sim::validate_scenario(s, &err) && err.find("ascending") != std::string::npos);
  std::printf("  validate not ascending -> %s\n", err.c_str());
  s.wd.series_t_s = {0.0, 10.0};
  CHECK(!sim::validate_scenario(s, &err));  // length mismatch
  std::printf("  validate length mismatch -> %s\n", err.c_str());
  s.wd.series_value = {270.0, std::nan("")};
  CHECK(!sim::validate_scenario(s, &err));
  s.wd.series_value = {270.0, 275.0};
  CHECK(sim::validate_scenario(s, &err));

  sim::Scenario w = ok;
  w.ws.kind = sim::Schedule::Kind::Wander;
  w.ws.low = 8.0;
  w.ws.high = 12.0;
  w.ws.value = 13.0;  // start outside the range
  w.ws.wander_tau_s = 600.0;
  w.ws.wander_sigma_per_sqrt_s = 0.1;
  CHECK(!sim::validate_scenario(w, &err));
  std::printf("  validate wander start outside -> %s\n", err.c_str());
  w.ws.value = 10.0;
  CHECK(sim::validate_scenario(w, &err));
  sim::Scenario t = ok;
  t.ti.value = 1.01;
  CHECK(!sim::validate_scenario(t, &err));
  CHECK(!sim::validate_scenario(t, nullptr));  // null error is allowed
}

void test_describe() {
  const std::string d = sim::describe_scenario(must_parse("wd-wander:260:280,ws-step:10:8:500"));
  std::printf("describe: %s\n", d.c_str());
  CHECK(d.find('\n') == std::string::npos);
  CHECK(d.front() == '{' && d.back() == '}');
  CHECK(d.find("\"wd\":{\"kind\":\"wander\",\"low\":260,\"high\":280,\"start\":270,\"tau_s\":600") !=
        std::string::npos);
  CHECK(d.find("\"ws\":{\"kind\":\"step\",\"from\":10,\"to\":8,\"t_s\":500}") != std::string::npos);
  CHECK(d.find("\"ti\":{\"kind\":\"constant\",\"value\":0.07}") != std::string::npos);
  sim::Scenario s = must_parse("constant");
  s.ws.kind = sim::Schedule::Kind::Series;
  s.ws.series_t_s = {0.0, 60.0, 120.0};
  s.ws.series_value = {9.0, 11.0, 10.0};
  const std::string ds = sim::describe_scenario(s);
  CHECK(ds.find("\"n\":3,\"t_first_s\":0,\"t_last_s\":120,\"min\":9,\"max\":11") != std::string::npos);
}

}  // namespace

int main() {
  test_constant();
  test_step();
  test_ramp();
  test_wander();
  test_clock_rules();
  test_csv();
  test_bad_specs();
  test_validate();
  test_describe();
  return TEST_RESULT();
}
