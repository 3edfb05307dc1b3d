// The control law of every mode (controller/core/control.hpp): greedy, fixed, the MPC's plan
// streamed between solves, hold-then-greedy without inflow, RL rates, the safety layer last, a
// policy-driven mode, and no heap allocation in the loop (10^4 steps; NLopt's own allocations
// inside a solve are counted apart); mpc-measured (the MPC on the core's own estimate) and
// lut (the table on the filtered wd, its hysteresis, the rate limit).
#define _GNU_SOURCE 1
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

#include "control.hpp"
#include "policy_random.h"
#include "test_check.h"

#include "alloc_counter.h"

namespace {

struct Farm3 {
  double ws[3] = {10, 7, 6}, wd[3] = {270, 270, 270}, yaw[3] = {0, 0, 0};
  // For the plausibility checks: nacelle heading, power (DTU 10 MW curve), status bits.
  double heading[3] = {270, 270, 270}, power[3] = {0, 0, 0};
  int32_t status[3] = {0, 0, 0};
  double rate_factor[3] = {1, 1, 1};  // an actuator's rate as a fraction of 0.5 deg/s
  lw_turbine turbine{};
  Farm3() { lw_turbine_dtu10mw(&turbine); }
  ctrl::ControlInput input(double t) {
    ctrl::ControlInput in;
    in.t_s = t;
    in.ws_mps = ws;
    in.wd_deg = wd;
    in.yaw_deg = yaw;
    return in;
  }
  // A turbulent step k (the checks read a steady flow as a silent farm) with every sensor wired.
  ctrl::ControlInput measured(int k) {
    const double mean[3] = {10, 7, 6};
    for (int i = 0; i < 3; ++i) {
      ws[i] = mean[i] + 0.5 * std::sin(0.37 * k + 2.1 * i);
      wd[i] = 270.0 + 0.8 * std::sin(0.23 * k + 1.7 * i);
      heading[i] = 270.0 + yaw[i];
      double ct = 0.0;
      lw_turbine_power_ct(&turbine, ws[i], yaw[i], &power[i], &ct);
    }
    ctrl::ControlInput in = input(5.0 * k);
    in.heading_deg = heading;
    in.power_w = power;
    in.status = status;
    return in;
  }
  // The actuator follows the command at 0.5 deg/s over a 5 s step.
  void follow(const double *cmd) {
    for (int i = 0; i < 3; ++i) {
      const double step = 2.5 * rate_factor[i];
      yaw[i] += std::fmax(-step, std::fmin(step, cmd[i] - yaw[i]));
    }
  }
};

void test_greedy_fixed_and_safety() {
  ctrl::ControlConfig c;
  c.mode = ctrl::Mode::kFixed;
  c.fixed_yaw_deg = {25, 40, -5};  // 40 is beyond the 33 deg limit
  c.start_after_s = 10;
  ctrl::ControlCore core(c);
  Farm3 f;
  core.reset(f.yaw);
  ctrl::ControlOutput out;
  const double *cmd = core.step(f.input(0), &out);
  CHECK(out.mode == ctrl::kCmdGreedy && cmd[0] == 0.0);  // burn-in: greedy
  cmd = core.step(f.input(10), &out);
  CHECK(out.mode == ctrl::kCmdFixed);
  CHECK_NEAR(cmd[0], 2.5, 1e-12);  // rate-limited: 0.5 deg/s x 5 s
  CHECK(out.fallback_flags & ctrl::kFallbackRateClipped);
  for (int k = 0; k < 30; ++k) {
    f.follow(cmd);
    cmd = core.step(f.input(15 + 5 * k), &out);
  }
  CHECK_NEAR(cmd[0], 25.0, 1e-12);
  CHECK_NEAR(cmd[1], 33.0, 1e-12);  // clipped to the limit
  CHECK(out.fallback_flags & ctrl::kFallbackYawClipped);
  CHECK_NEAR(cmd[2], -5.0, 1e-12);
}

void test_mpc_streams_its_plan_and_falls_back() {
  ctrl::ControlConfig c;
  c.mode = ctrl::Mode::kMpcIdeal;
  ctrl::ControlCore core(c);
  Farm3 f;
  core.reset(f.yaw);
  ctrl::ControlOutput out;
  ctrl::ControlInput in = f.input(0);
  in.inflow_valid = true;
  in.inflow = {10, 265, 0.07};
  CHECK(core.solve_due(0));
  const double *cmd = core.step(in, &out);
  CHECK(out.solved && out.solve.ok && out.mode == ctrl::kCmdMpc);
  CHECK(!core.solve_due(5) && core.solve_due(60));
  // Between solves the plan is streamed; no inflow is needed.
  for (int k = 1; k < 12; ++k) {
    f.follow(cmd);
    cmd = core.step(f.input(5.0 * k), &out);
    CHECK(!out.solved && out.mode == ctrl::kCmdMpc && out.fallback_flags == 0);
  }
  CHECK(f.yaw[0] < -10.0 && f.yaw[1] < -10.0);  // steering as the paper's optimum (-13/-17/0)
  // The truth stops: the due solve cannot run; the plan is kept for one more period, then greedy.
  f.follow(cmd);
  cmd = core.step(f.input(60), &out);
  CHECK((out.fallback_flags & ctrl::kFallbackInflowStale) && out.mode == ctrl::kCmdMpc);
  for (int k = 13; k < 24; ++k) {
    f.follow(cmd);
    cmd = core.step(f.input(5.0 * k), &out);
  }
  CHECK(out.mode == ctrl::kCmdMpc);
  f.follow(cmd);
  cmd = core.step(f.input(120), &out);
  CHECK(out.mode == ctrl::kCmdGreedy && (out.fallback_flags & ctrl::kFallbackGreedy));
  CHECK(std::fabs(cmd[0] - f.yaw[0]) <= 2.5 + 1e-12 && std::fabs(cmd[0]) < std::fabs(f.yaw[0]));  // back to 0 at the rate
}

void test_overrun_keeps_the_previous_plan() {
  // Two cores see the same run; at t = 60 one solves with a new inflow and then discards that solve
  // (as after an overrun), the other gets no inflow (keeps its plan): same command.
  ctrl::ControlConfig c;
  c.mode = ctrl::Mode::kMpcIdeal;
  ctrl::ControlCore a(c), b(c);
  Farm3 fa, fb;
  a.reset(fa.yaw);
  b.reset(fb.yaw);
  ctrl::ControlOutput out;
  for (int k = 0; k < 12; ++k) {
    ctrl::ControlInput ia = fa.input(5.0 * k), ib = fb.input(5.0 * k);
    ia.inflow_valid = ib.inflow_valid = (k == 0);
    ia.inflow = ib.inflow = {10, 265, 0.07};
    fa.follow(a.step(ia, &out));
    fb.follow(b.step(ib, &out));
  }
  ctrl::ControlInput ia = fa.input(60), ib = fb.input(60);
  ia.inflow_valid = true;
  ia.inflow = {10, 275, 0.07};  // would steer the other way
  a.step(ia, &out);
  CHECK(out.solved);
  const double *redo = a.redo_with_previous_plan(ia, &out);
  CHECK(redo != nullptr && (out.fallback_flags & ctrl::kFallbackSolver));
  const double *kept = b.step(ib, &out);
  for (int i = 0; i < 3; ++i) CHECK_NEAR(redo[i], kept[i], 1e-12);
  CHECK(redo[0] < -5.0);  // still the wd 265 plan
}

void test_rl_direct_rates() {
  ctrl::ControlConfig c;
  c.mode = ctrl::Mode::kRlDirect;
  c.yaw_limit_deg = 45;
  ctrl::ControlCore core(c);
  Farm3 f;
  core.reset(f.yaw);
  const double rates[3] = {0.5, -0.25, 3.0};  // deg/s; 3 is beyond r_max
  ctrl::ControlInput in = f.input(0);
  in.rates_valid = true;
  in.yaw_rate_deg_s = rates;
  ctrl::ControlOutput out;
  CHECK(core.rl_decision_due(0));
  const double *cmd = core.step(in, &out);
  CHECK(out.mode == ctrl::kCmdRl);
  CHECK_NEAR(cmd[0], 2.5, 1e-12);   // towards +5 deg (0.5 deg/s x 10 s), rate-limited per step
  CHECK_NEAR(cmd[1], -2.5, 1e-12);  // towards -2.5
  f.follow(cmd);
  cmd = core.step(f.input(5), &out);  // no new decision: the target holds
  CHECK(!core.rl_decision_due(5) && core.rl_decision_due(10));
  CHECK_NEAR(cmd[0], 5.0, 1e-12);
  CHECK_NEAR(cmd[1], -2.5, 1e-12);
  CHECK_NEAR(cmd[2], 5.0, 1e-12);  // 3 deg/s clipped to r_max: 0.5 x 10 s
}

void test_policy_mode() {
  // A random raw-observation policy drives mpc-policy: it must produce an inflow and a solve.
  static policy_storage_t storage;
  const uint32_t hidden[2] = {16, 16};
  char err[128];
  CHECK(policy_init_random(&storage, 9, 2, hidden, 3, 7, err, sizeof err) == POLICY_OK);
  storage.policy.obs_input = POLICY_OBS_RAW;
  storage.policy.wd_deg_min = 255;
  storage.policy.wd_deg_max = 285;
  storage.policy.ws_mps_min = 8;
  storage.policy.ws_mps_max = 12;
  storage.policy.ti_min = 0.04;
  storage.policy.ti_max = 0.12;
  ctrl::ControlConfig c;
  c.mode = ctrl::Mode::kMpcPolicy;
  c.policy = &storage.policy;
  ctrl::ControlCore core(c);
  Farm3 f;
  core.reset(f.yaw);
  ctrl::ControlOutput out;
  core.step(f.input(0), &out);
  CHECK(out.solved && out.solve.ok && out.fallback_flags == 0);
  // A NaN measurement reaching the policy: no estimate, flagged, no crash.
  ctrl::ControlCore core2(c);
  Farm3 g;
  g.ws[1] = NAN;
  core2.reset(g.yaw);
  core2.step(g.input(0), &out);
  CHECK(!out.solved && (out.fallback_flags & ctrl::kFallbackInflowStale));
}

// A 3 x 3 table over 260-280 deg: T0 +10 .. -10, T1 +5 .. -5, T2 0 (linear in between).
const char *kTable = R"({"format":"wakesteer-yaw-table","version":1,"layout":{"x_m":[0,891.5,1783],"y_m":[0,0,0]},
  "wd_deg":[260,270,280],"ws_mps":[10],"yaw_deg":[[[10,5,0],[0,0,0],[-10,-5,0]]]})";

void test_mpc_measured_solves_on_its_estimate() {
  ctrl::ControlConfig c;
  c.mode = ctrl::Mode::kMpcMeasured;
  c.start_after_s = 60;
  ctrl::ControlCore core(c);
  Farm3 f;
  core.reset(f.yaw);
  ctrl::ControlOutput out, first;
  const double *cmd = nullptr;
  double wd_sum = 0.0, ws_sum = 0.0;
  for (int k = 0; k < 30; ++k) {  // one minute of burn-in, the first solve at k = 12
    ctrl::ControlInput in = f.measured(k);
    for (int i = 0; i < 3; ++i) f.wd[i] = 265.0 + 0.8 * std::sin(0.23 * k + 1.7 * i);
    in.inflow_valid = true;  // a truth it must not read
    in.inflow = {10, 275, 0.07};
    if (k >= 1 && k <= 12) wd_sum += f.wd[0], ws_sum += f.ws[0];
    cmd = core.step(in, &out);
    if (k == 12) first = out;
    f.follow(cmd);
  }
  CHECK(first.solved && first.solve.ok && first.mode == ctrl::kCmdMpc);
  CHECK_NEAR(first.inflow.wd_deg, wd_sum / 12.0, 1e-9);  // T0's vane over the last minute
  CHECK_NEAR(first.inflow.ws_mps, ws_sum / 12.0, 1e-9);
  CHECK(first.inflow.ti >= c.estimator.ti_min && first.inflow.ti <= c.estimator.ti_max);
  CHECK(core.estimator()->free_stream(0) && !core.estimator()->free_stream(1));
  CHECK(cmd[0] < -5.0);  // wd 265: T0 steers to negative offsets (the truth's 275 would be positive)
}

// SAC-MPC's correction action: the trainer's (dws, dwd, dti) in mpc-estimate with
// estimate_correction, and a POLICY_TAG_MPC_CORRECTION policy in mpc-policy, are added to the very
// estimate mpc-measured makes from the same measurements (then clamped to its plausible ranges).
void test_correction_adds_to_the_classical_estimate() {
  ctrl::ControlConfig measured;
  measured.mode = ctrl::Mode::kMpcMeasured;
  measured.start_after_s = 60;
  ctrl::ControlConfig corr = measured;
  corr.mode = ctrl::Mode::kMpcEstimate;
  corr.estimate_correction = true;
  static policy_storage_t storage;
  const uint32_t hidden[2] = {16, 16};
  char err[128];
  CHECK(policy_init_random(&storage, 9, 2, hidden, 3, 5, err, sizeof err) == POLICY_OK);
  storage.policy.obs_input = POLICY_OBS_RAW;
  std::snprintf(storage.policy.action_tag, sizeof storage.policy.action_tag, "%s", POLICY_TAG_MPC_CORRECTION);
  storage.policy.wd_deg_min = -3, storage.policy.wd_deg_max = 3;
  storage.policy.ws_mps_min = -4, storage.policy.ws_mps_max = 4;
  storage.policy.ti_min = -0.04, storage.policy.ti_max = 0.04;
  ctrl::ControlConfig pol = measured;
  pol.mode = ctrl::Mode::kMpcPolicy;
  pol.policy = &storage.policy;
  ctrl::ControlCore m(measured), c(corr), q(pol);
  Farm3 fm, fc, fq;  // each core's own farm (their commands differ)
  m.reset(fm.yaw), c.reset(fc.yaw), q.reset(fq.yaw);
  const ctrl::Inflow dx{1.5, -2.0, 0.02};
  int compared = 0;
  for (int k = 0; k < 40; ++k) {
    for (Farm3 *f : {&fc, &fq}) std::copy(fm.yaw, fm.yaw + 3, f->yaw);  // the same measurements
    ctrl::ControlInput im = fm.measured(k), ic = fc.measured(k), iq = fq.measured(k);
    ic.inflow_valid = true;
    ic.inflow = dx;
    ctrl::ControlOutput om, oc, oq;
    const double *cmd = m.step(im, &om);
    c.step(ic, &oc);
    q.step(iq, &oq);
    CHECK(om.solved == oc.solved && om.solved == oq.solved);
    if (om.solved) {
      ++compared;
      // Solved on an inflow (the safety layer's clipping flags depend on each core's own farm)
      CHECK(oc.solve.ok && oq.solve.ok);
      CHECK(!(oc.fallback_flags & (ctrl::kFallbackInflowStale | ctrl::kFallbackSolver)));
      CHECK(!(oq.fallback_flags & (ctrl::kFallbackInflowStale | ctrl::kFallbackSolver)));
      CHECK_NEAR(oc.inflow.ws_mps, om.inflow.ws_mps + dx.ws_mps, 1e-12);
      CHECK_NEAR(oc.inflow.wd_deg, om.inflow.wd_deg + dx.wd_deg, 1e-12);
      CHECK_NEAR(oc.inflow.ti, std::clamp(om.inflow.ti + dx.ti, measured.estimator.ti_min, measured.estimator.ti_max), 1e-12);
      float obs[9], act[3];
      q.observation(iq, obs);  // after the step: the window the policy saw
      double dwd, dws, dti;
      CHECK(policy_act(&storage.policy, obs, act) == POLICY_OK);
      CHECK(policy_denormalise_inflow(&storage.policy, act, &dwd, &dws, &dti) == POLICY_OK);
      CHECK(oq.inflow.ws_mps == om.inflow.ws_mps + dws);  // bit for bit: the same operations
      CHECK(oq.inflow.wd_deg == ctrl::wrap360_deg(om.inflow.wd_deg + dwd));
      CHECK(oq.inflow.ti == std::clamp(om.inflow.ti + dti, measured.estimator.ti_min, measured.estimator.ti_max));
    }
    fm.follow(cmd);
  }
  CHECK(compared >= 2);
  // estimate_correction outside mpc-estimate is refused.
  bool refused = false;
  try {
    ctrl::ControlConfig bad = measured;
    bad.estimate_correction = true;  // not mpc-estimate
    ctrl::ControlCore x(bad);
  } catch (const std::invalid_argument &) {
    refused = true;
  }
  CHECK(refused);
}

void test_lut_hysteresis_and_rate() {
  ctrl::YawTable table;
  std::string why;
  CHECK(ctrl::parse_yaw_table(kTable, &table, &why));
  ctrl::ControlConfig c;
  c.mode = ctrl::Mode::kLut;
  c.yaw_table = &table;
  c.start_after_s = 5;  // the estimate needs two samples (a TI)
  ctrl::ControlCore core(c);
  Farm3 f;
  core.reset(f.yaw);
  ctrl::ControlOutput out;
  const double *cmd = nullptr;
  auto run = [&](int k0, int k1, double wd) {
    for (int k = k0; k < k1; ++k) {
      for (int i = 0; i < 3; ++i) f.wd[i] = wd + (k % 2 ? 0.3 : -0.3), f.ws[i] = 10.0 + 0.2 * (k % 3);
      cmd = core.step(f.input(5.0 * k), &out);
      f.follow(cmd);
    }
  };
  run(0, 2, 266.0);
  CHECK(out.mode == ctrl::kCmdFixed);
  CHECK_NEAR(cmd[0], 2.5, 1e-12);  // towards the table's +4 at the rate limit
  CHECK(out.fallback_flags & ctrl::kFallbackRateClipped);
  run(2, 60, 266.0);
  CHECK_NEAR(core.lut_wd_deg(), 266.0, 1e-9);  // the samples alternate +/-0.3 about 266
  CHECK_NEAR(cmd[0], 4.0, 1e-9);
  CHECK_NEAR(cmd[1], 2.0, 1e-9);
  CHECK(cmd[2] == 0.0);
  const double held = core.lut_wd_deg();
  run(60, 180, 267.0);  // the filtered wd creeps to 267: within the 1 deg band, the input stays
  CHECK(core.lut_wd_deg() == held);
  CHECK_NEAR(cmd[0], 4.0, 1e-9);
  run(180, 240, 268.0);  // beyond the band: the input jumps to the filtered wd
  CHECK(core.lut_wd_deg() > held + 1.0 && core.lut_wd_deg() < 268.0 + 1e-9);
  CHECK_NEAR(cmd[0], 10.0 - core.lut_wd_deg() + 260.0, 1e-9);
  // A table that does not fit the farm, or none: refused at construction.
  bool refused = false;
  try {
    ctrl::ControlConfig d = c;
    d.yaw_table = nullptr;
    ctrl::ControlCore bad(d);
  } catch (const std::invalid_argument &) {
    refused = true;
  }
  CHECK(refused);
  refused = false;
  try {
    ctrl::ControlConfig d = c;
    d.x_m = {0.0, 900.0, 1800.0};
    ctrl::ControlCore bad(d);
  } catch (const std::invalid_argument &e) {
    refused = std::string(e.what()).find("not where") != std::string::npos;
  }
  CHECK(refused);
}

void test_no_allocation_in_the_loop() {
  ctrl::ControlConfig fixed;
  fixed.mode = ctrl::Mode::kFixed;
  fixed.fixed_yaw_deg = {20, 15, 0};
  ctrl::ControlConfig rl;
  rl.mode = ctrl::Mode::kRlDirect;
  ctrl::ControlConfig mpc;
  mpc.mode = ctrl::Mode::kMpcIdeal;
  // The embedded policy with the rolling-mean observation and the previous action.
  static policy_storage_t storage;
  const uint32_t hidden[2] = {16, 16};
  char err[128];
  CHECK(policy_init_random(&storage, 12, 2, hidden, 3, 11, err, sizeof err) == POLICY_OK);
  storage.policy.obs_input = POLICY_OBS_RAW;
  std::snprintf(storage.policy.obs_tag, sizeof storage.policy.obs_tag, "%s", "raw ws,wd,yaw per turbine mean 60s +prev action");
  storage.policy.wd_deg_min = -2, storage.policy.wd_deg_max = 2;
  std::snprintf(storage.policy.action_tag, sizeof storage.policy.action_tag, "%s", POLICY_TAG_MPC_ESTIMATE_DWD);
  storage.policy.ws_mps_min = 8, storage.policy.ws_mps_max = 12, storage.policy.ti_min = 0.04, storage.policy.ti_max = 0.12;
  ctrl::ControlConfig pol;
  pol.mode = ctrl::Mode::kMpcPolicy;
  pol.policy = &storage.policy;
  ctrl::ControlConfig measured;
  measured.mode = ctrl::Mode::kMpcMeasured;
  ctrl::YawTable table;
  std::string why;
  CHECK(ctrl::parse_yaw_table(kTable, &table, &why));
  ctrl::ControlConfig lut;
  lut.mode = ctrl::Mode::kLut;
  lut.yaw_table = &table;
  ctrl::ControlCore a(fixed), b(rl), m(mpc), q(pol), e(measured), t(lut);

  CHECK(q.obs_layout().window_steps == 12 && q.obs_layout().prev_action);
  Farm3 f;
  a.reset(f.yaw);
  b.reset(f.yaw);
  m.reset(f.yaw);
  q.reset(f.yaw);
  e.reset(f.yaw);
  t.reset(f.yaw);
  const double rates[3] = {0.1, -0.1, 0.0};
  long loop_allocs = 0, solve_allocs = 0, solves = 0, lut_allocs = 0;
  ctrl::ControlOutput out;
  for (int k = 0; k < 10000; ++k) {
    ctrl::ControlInput in = f.measured(k);  // the plausibility checks run too
    in.rates_valid = true;
    in.yaw_rate_deg_s = rates;
    in.inflow_valid = true;
    in.inflow = {10.0, 265.0 + static_cast<double>((k / 12) % 10), 0.07};
    g_allocations = 0;
    g_counting = 1;
    a.step(in, nullptr);
    b.step(in, nullptr);
    const bool due = m.solve_due(in.t_s);
    m.step(in, &out);
    q.step(in, &out);  // its solves fall on the same steps as m's
    g_counting = 0;
    // mpc-measured's solves lag one step (its first estimate needs two samples): counted apart.
    const long before = g_allocations;
    const bool due_e = e.solve_due(in.t_s);
    g_counting = 1;
    e.step(in, &out);
    g_counting = 0;
    const long e_allocs = g_allocations - before;
    g_allocations = before;
    if (due_e) solve_allocs += e_allocs, ++solves;
    else loop_allocs += e_allocs;
    g_counting = 1;
    t.step(in, &out);  // the table allocates never, decisions included
    g_counting = 0;
    lut_allocs += g_allocations - before;
    if (due) {
      solve_allocs += g_allocations;
      ++solves;
    } else {
      loop_allocs += g_allocations;
    }
  }
  std::printf("10^4 control cycles: %ld allocations outside solves; %ld solves, %.0f allocations a solve (all "
              "inside NLopt's DIRECT)\n",
              loop_allocs, solves, static_cast<double>(solve_allocs) / static_cast<double>(solves));
  CHECK(loop_allocs == 0);
  CHECK(lut_allocs == 0);
  CHECK(solves > 100);
}

// The reactions to what the plausibility checks find (control.hpp): an MPC-ideal core on a
// turbulent row; the failure starts at step 36 (t = 180 s), after the first plan is under way.
struct FaultRun {
  ctrl::ControlCore core;
  Farm3 f;
  ctrl::ControlOutput out;
  const double *cmd = nullptr;
  explicit FaultRun(ctrl::Mode mode) : core(config(mode)) { core.reset(f.yaw); }
  static ctrl::ControlConfig config(ctrl::Mode mode) {
    ctrl::ControlConfig c;
    c.mode = mode;
    return c;
  }
  // One step k: measure, let `corrupt` change the readings, command, follow.
  template <class F>
  void step(int k, F corrupt) {
    ctrl::ControlInput in = f.measured(k);
    corrupt(k, f);
    in.inflow_valid = true;
    in.inflow = {10, 265, 0.07};
    cmd = core.step(in, &out);
    f.follow(cmd);
  }
};
constexpr int kOnset = 36;

void test_reaction_trip_keeps_steering_the_rest() {
  FaultRun r(ctrl::Mode::kMpcIdeal);
  double yaw_at_trip = 0.0;
  for (int k = 0; k < 80; ++k) {
    r.step(k, [&](int kk, Farm3 &f) {
      if (kk == kOnset) yaw_at_trip = f.yaw[0];
      if (kk >= kOnset) f.power[0] = 0.0;
    });
    if (k < kOnset) CHECK(r.out.turbine_fault[0] == 0);
  }
  CHECK(r.out.turbine_fault[0] & ctrl::kFaultTripped);
  CHECK(r.out.turbine_fault[1] == 0 && r.out.turbine_fault[2] == 0);
  CHECK(r.out.mode == ctrl::kCmdMpc);  // not greedy: the row behind it is still steered
  CHECK(r.out.fallback_flags & ctrl::kFallbackTurbineFault);
  CHECK(std::fabs(r.cmd[0] - yaw_at_trip) < 2.5 + 1e-9);  // left out of the plan: it stays
  CHECK(r.cmd[1] < -5.0);                                  // turbine 1 still steers turbine 2's inflow
}

void test_reaction_stuck_is_held_slow_is_commanded() {
  FaultRun stuck(ctrl::Mode::kMpcIdeal), slow(ctrl::Mode::kMpcIdeal);
  for (int k = 0; k < 80; ++k) {
    if (k == 2) {  // the first plan asks turbine 0 for about -13 deg: it cannot get there
      stuck.f.rate_factor[0] = 0.0;
      slow.f.rate_factor[0] = 0.2;
    }
    stuck.step(k, [](int, Farm3 &) {});
    slow.step(k, [](int, Farm3 &) {});
  }
  CHECK(stuck.out.turbine_fault[0] == ctrl::kFaultYawActuator && slow.out.turbine_fault[0] == ctrl::kFaultYawActuator);
  CHECK(stuck.out.turbine_fault[1] == 0 && slow.out.turbine_fault[1] == 0);
  CHECK_NEAR(stuck.cmd[0], stuck.f.yaw[0], 1e-12);  // held where it is
  CHECK(slow.f.yaw[0] < -10.0);                      // still commanded: it got there, late
}

void test_reaction_silent_holds_the_last_command() {
  FaultRun r(ctrl::Mode::kMpcIdeal);
  double held[3] = {0, 0, 0}, last_cmd1 = 0.0, cmd1_at_detection = std::nan("");
  for (int k = 0; k < 80; ++k) {
    r.step(k, [&](int kk, Farm3 &f) {
      if (kk == kOnset) {
        held[0] = f.ws[1];
        held[1] = f.wd[1];
        held[2] = f.power[1];
      }
      if (kk >= kOnset) {
        f.ws[1] = held[0];
        f.wd[1] = held[1];
        f.power[1] = held[2];
      }
    });
    if ((r.out.turbine_fault[1] & ctrl::kFaultSilent) && std::isnan(cmd1_at_detection)) cmd1_at_detection = last_cmd1;
    last_cmd1 = r.cmd[1];
  }
  CHECK(r.out.turbine_fault[1] & ctrl::kFaultSilent);
  CHECK(r.out.turbine_fault[0] == 0 && r.out.turbine_fault[2] == 0);
  CHECK_NEAR(r.cmd[1], cmd1_at_detection, 1e-12);  // not moved since
  CHECK(r.cmd[1] < -5.0);
}

void test_reaction_trainer_mode_goes_greedy() {
  // mpc-estimate: the trainer's estimate came from readings the checks now distrust.
  FaultRun r(ctrl::Mode::kMpcEstimate);
  for (int k = 0; k < 60; ++k) r.step(k, [](int kk, Farm3 &f) {
    if (kk >= kOnset) f.ws[1] = 25.0 + (kk % 3);  // garbage: far from the power's wind speed
  });
  CHECK(r.out.turbine_fault[1] & ctrl::kFaultWsImplausible);
  CHECK(r.out.mode == ctrl::kCmdGreedy && (r.out.fallback_flags & ctrl::kFallbackGreedy));
}

}  // namespace

int main() {
  test_greedy_fixed_and_safety();
  test_mpc_streams_its_plan_and_falls_back();
  test_overrun_keeps_the_previous_plan();
  test_rl_direct_rates();
  test_policy_mode();
  test_reaction_trip_keeps_steering_the_rest();
  test_reaction_stuck_is_held_slow_is_commanded();
  test_reaction_silent_holds_the_last_command();
  test_reaction_trainer_mode_goes_greedy();
  test_mpc_measured_solves_on_its_estimate();
  test_lut_hysteresis_and_rate();
  test_correction_adds_to_the_classical_estimate();
  test_no_allocation_in_the_loop();
  return TEST_RESULT();
}
