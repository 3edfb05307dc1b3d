/* libwake's C interface used from C99: argument checks, the turbine model, the delay layer, the
 * yaw history, the resumable delayed evaluation, batch and flow-field consistency. Accuracy against
 * PyWake is in tests/python. */
#include <libwake/libwake.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "test_check.h"

static const double kRowX[3] = {0.0, 891.5, 1783.0};
static const double kRowY[3] = {0.0, 0.0, 0.0};

static lw_context *make_context(const char *model, int max_turbines) {
  lw_turbine turbine;
  lw_model_config config;
  lw_status status = LW_ERR_ARGUMENT;
  lw_turbine_dtu10mw(&turbine);
  CHECK(lw_model_config_by_name(model, &config) == LW_OK);
  lw_context *c = lw_context_create(max_turbines, &turbine, &config, &status);
  CHECK(c != NULL && status == LW_OK);
  return c;
}

static void test_arguments(void) {
  lw_turbine turbine;
  lw_model_config config;
  lw_status status = LW_OK;
  lw_turbine_dtu10mw(&turbine);
  CHECK(lw_model_config_by_name("no-such-model", &config) == LW_ERR_UNKNOWN_MODEL);
  CHECK(lw_model_config_by_name("bastankhah-jimenez", &config) == LW_OK);
  CHECK(lw_context_create(0, &turbine, &config, &status) == NULL && status == LW_ERR_ARGUMENT);
  config.deflection_points = 1;
  CHECK(lw_context_create(3, &turbine, &config, &status) == NULL && status == LW_ERR_ARGUMENT);
  CHECK(strlen(lw_status_message(LW_ERR_CAPACITY)) > 0);

  lw_context *c = make_context("bastankhah-jimenez", 3);
  lw_inflow inflow = {10.0, 270.0, 0.07};
  double power[4];
  lw_farm_result result = {NULL, NULL, NULL, power};
  CHECK(lw_evaluate(c, &inflow, NULL, &result) == LW_ERR_NO_LAYOUT);
  double x4[4] = {0, 1, 2, 3}, y4[4] = {0, 0, 0, 0};
  CHECK(lw_set_layout(c, 4, x4, y4) == LW_ERR_CAPACITY);
  x4[1] = NAN;
  CHECK(lw_set_layout(c, 2, x4, y4) == LW_ERR_NONFINITE);
  CHECK(lw_set_layout(c, 3, kRowX, kRowY) == LW_OK);
  inflow.ws_mps = NAN;
  CHECK(lw_evaluate(c, &inflow, NULL, &result) == LW_ERR_NONFINITE);
  inflow.ws_mps = -1.0;
  CHECK(lw_evaluate(c, &inflow, NULL, &result) == LW_ERR_RANGE);
  inflow.ws_mps = 10.0;
  double yaw[3] = {0.0, INFINITY, 0.0};
  CHECK(lw_evaluate(c, &inflow, yaw, &result) == LW_ERR_NONFINITE);
  yaw[1] = 0.0;
  CHECK(lw_evaluate(c, &inflow, yaw, &result) == LW_OK);
  CHECK(lw_evaluate_batch(c, 2, &inflow, 3, yaw, NULL, NULL, NULL, power) == LW_ERR_ARGUMENT);
  lw_context_destroy(c);

  /* Crespo's TI^c2 (c2 < 0) is undefined at TI 0: refused, not infinite. */
  c = make_context("niayifar-jimenez-crespo", 3);
  CHECK(lw_set_layout(c, 3, kRowX, kRowY) == LW_OK);
  inflow.ti = 0.0;
  CHECK(lw_evaluate(c, &inflow, NULL, &result) == LW_ERR_RANGE);
  lw_context_destroy(c);
}

static void test_turbine(void) {
  lw_turbine t;
  double p = 0, ct = 0;
  lw_turbine_dtu10mw(&t);
  CHECK_NEAR(t.diameter_m, 178.3, 0.0);
  lw_turbine_power_ct(&t, 10.0, 0.0, &p, &ct);
  CHECK_NEAR(p, 6849310.0, 1e-6);
  CHECK_NEAR(ct, 0.814, 1e-12);
  /* Yawed: the table at the rotor-normal speed, Ct reduced by cos^2. */
  const double c20 = cos(20.0 * 3.14159265358979323846 / 180.0);
  const double u = 10.0 * c20; /* 9.3969 m/s: between the 9 and 10 m/s rows */
  const double p_expected = 4993092.0 + (u - 9.0) * (6849310.0 - 4993092.0);
  lw_turbine_power_ct(&t, 10.0, 20.0, &p, &ct);
  CHECK_NEAR(p, p_expected, 1e-6);
  CHECK_NEAR(ct, 0.814 * c20 * c20, 1e-12);
  lw_turbine_power_ct(&t, 30.0, 0.0, &p, &ct); /* beyond cut-out */
  CHECK_NEAR(p, 0.0, 0.0);

  /* CSV loading: a good file, a malformed one, a non-ascending one, a missing one. */
  const char *path = "test_turbine_tmp.csv";
  FILE *f = fopen(path, "w");
  CHECK(f != NULL);
  if (!f) return;
  fputs("# comment\nws_m_s,power_W,ct\n3,0,0.8\n10,5000000,0.8\n25,5000000,0.2\n", f);
  fclose(f);
  lw_turbine loaded;
  CHECK(lw_turbine_load_csv(path, 120.0, 90.0, &loaded) == LW_OK);
  CHECK(loaded.n_rows == 3);
  lw_turbine_power_ct(&loaded, 6.5, 0.0, &p, NULL);
  CHECK_NEAR(p, 2500000.0, 1e-6);
  f = fopen(path, "w");
  fputs("ws_m_s,power_W,ct\n3,zero,0.8\n", f);
  fclose(f);
  CHECK(lw_turbine_load_csv(path, 120.0, 90.0, &loaded) == LW_ERR_IO);
  f = fopen(path, "w");
  fputs("ws_m_s,power_W,ct\n3,0,0.8\n2,0,0.8\n", f);
  fclose(f);
  CHECK(lw_turbine_load_csv(path, 120.0, 90.0, &loaded) == LW_ERR_RANGE);
  remove(path);
  CHECK(lw_turbine_load_csv("/nonexistent/turbine.csv", 120.0, 90.0, &loaded) == LW_ERR_IO);
  CHECK(lw_turbine_load_csv(path, -1.0, 90.0, &loaded) == LW_ERR_RANGE);
}

static void test_delay_matrix(void) {
  lw_context *c = make_context("niayifar-jimenez", 3);
  CHECK(lw_set_layout(c, 3, kRowX, kRowY) == LW_OK);
  double delay[9];
  int steps[9];
  CHECK(lw_delay_matrix(c, 10.0, 270.0, 5.0, delay, steps) == LW_OK);
  CHECK_NEAR(delay[0 * 3 + 1], 89.15, 1e-9); /* 5 D at 10 m/s */
  CHECK_NEAR(delay[0 * 3 + 2], 178.3, 1e-9);
  CHECK(steps[0 * 3 + 1] == 18 && steps[0 * 3 + 2] == 36); /* round(17.83), round(35.66) */
  CHECK(delay[1 * 3 + 0] == 0.0 && steps[1 * 3 + 0] == 0); /* downstream -> upstream: none */
  CHECK(delay[1 * 3 + 1] == 0.0);
  /* Wind from the east: the order reverses. */
  CHECK(lw_delay_matrix(c, 10.0, 90.0, 5.0, delay, steps) == LW_OK);
  CHECK_NEAR(delay[2 * 3 + 0], 178.3, 1e-9);
  CHECK(delay[0 * 3 + 2] == 0.0);
  /* Crosswind (wd 0, flow to -y): no turbine is upstream of another. */
  CHECK(lw_delay_matrix(c, 10.0, 0.0, 5.0, delay, steps) == LW_OK);
  for (int k = 0; k < 9; ++k) CHECK(delay[k] == 0.0);
  CHECK(lw_delay_matrix(c, 0.0, 270.0, 5.0, delay, steps) == LW_ERR_RANGE);
  CHECK(lw_delay_matrix(c, 10.0, 270.0, 0.0, delay, steps) == LW_ERR_RANGE);
  lw_context_destroy(c);
}

static void test_yaw_history(void) {
  lw_yaw_history *h = lw_yaw_history_create(2, 3);
  CHECK(h != NULL);
  CHECK(lw_yaw_history_size(h) == 0);
  double out[8];
  CHECK(lw_yaw_history_copy_recent(h, 2, out) == LW_ERR_ARGUMENT);
  for (int k = 0; k < 5; ++k) { /* steps 0..4; capacity 3 keeps 2, 3, 4 */
    const double row[2] = {10.0 * k, -10.0 * k};
    CHECK(lw_yaw_history_push(h, row) == LW_OK);
  }
  CHECK(lw_yaw_history_size(h) == 3);
  CHECK_NEAR(lw_yaw_history_get(h, 0, 0), 40.0, 0.0);
  CHECK_NEAR(lw_yaw_history_get(h, 1, 2), -20.0, 0.0);
  CHECK_NEAR(lw_yaw_history_get(h, 0, 7), 20.0, 0.0); /* beyond the oldest: held */
  CHECK(lw_yaw_history_copy_recent(h, 4, out) == LW_OK);
  CHECK_NEAR(out[0], 20.0, 0.0); /* the row before the oldest holds it */
  CHECK_NEAR(out[2], 20.0, 0.0);
  CHECK_NEAR(out[6], 40.0, 0.0);
  CHECK_NEAR(out[7], -40.0, 0.0);
  const double bad[2] = {NAN, 0.0};
  CHECK(lw_yaw_history_push(h, bad) == LW_ERR_NONFINITE);
  CHECK(lw_yaw_history_size(h) == 3);
  lw_yaw_history_destroy(h);
  CHECK(lw_yaw_history_create(0, 3) == NULL);
}

static void test_delayed_power(void) {
  lw_context *c = make_context("niayifar-jimenez", 3);
  CHECK(lw_set_layout(c, 3, kRowX, kRowY) == LW_OK);
  const lw_inflow inflow = {10.0, 270.0, 0.07};
  int steps[9];
  CHECK(lw_delay_matrix(c, 10.0, 270.0, 5.0, NULL, steps) == LW_OK);
  /* Turbine 0 steps from 0 to 20 deg at step 10; 60 steps of trajectory. */
  enum { N_STEPS = 60 };
  double traj[N_STEPS * 3];
  for (int k = 0; k < N_STEPS; ++k) {
    traj[k * 3 + 0] = k >= 10 ? 20.0 : 0.0;
    traj[k * 3 + 1] = 0.0;
    traj[k * 3 + 2] = 0.0;
  }
  double p_before[3], p_after[3], p_delayed[3], p_now[3];
  const double yaw0[3] = {0, 0, 0}, yaw20[3] = {20, 0, 0};
  lw_farm_result r0 = {NULL, NULL, NULL, p_before}, r20 = {NULL, NULL, NULL, p_after};
  CHECK(lw_evaluate(c, &inflow, yaw0, &r0) == LW_OK);
  CHECK(lw_evaluate(c, &inflow, yaw20, &r20) == LW_OK);
  /* At step 20 the new yaw is 10 steps old: turbine 1 (18 steps away) still sees the old wake. */
  CHECK(lw_evaluate_delayed(c, &inflow, traj, N_STEPS, 20, steps, p_delayed) == LW_OK);
  CHECK_NEAR(p_delayed[0], p_after[0], 1e-6); /* its own yaw acts at once */
  CHECK_NEAR(p_delayed[1], p_before[1], 1e-6);
  CHECK_NEAR(p_delayed[2], p_before[2], 1e-6);
  /* At step 30: turbine 1 sees the steered wake (20 >= 18), turbine 2 (36 steps) not yet. */
  CHECK(lw_evaluate_delayed(c, &inflow, traj, N_STEPS, 30, steps, p_now) == LW_OK);
  CHECK_NEAR(p_now[1], p_after[1], 1e-6);
  CHECK(fabs(p_now[2] - p_after[2]) > 1.0); /* turbine 2 still sees turbine 0's old wake */
  CHECK(lw_evaluate_delayed(c, &inflow, traj, N_STEPS, 59, steps, p_now) == LW_OK);
  for (int i = 0; i < 3; ++i) CHECK_NEAR(p_now[i], p_after[i], 1e-6);
  CHECK(lw_evaluate_delayed(c, &inflow, traj, N_STEPS, N_STEPS, steps, p_now) == LW_ERR_ARGUMENT);
  lw_context_destroy(c);
}

/* Bitwise equality of two doubles (no tolerance: the resumed propagation repeats every operation). */
static int same_bits(double a, double b) { return memcmp(&a, &b, sizeof a) == 0; }

/* Save the first m positions' propagation and resume it: lw_evaluate_delayed_turbine's power bit for
 * bit, also when the yaws of the positions from m on change after the save, and at another step whose
 * prefix yaws are the same; states of another inflow, receiver or layout are refused. */
static void test_delayed_resume(void) {
  enum { N = 9, N_STEPS = 50 };
  double x[N], y[N];
  for (int i = 0; i < N; ++i) { /* a staggered 3 x 3 farm: wakes overlap partly */
    x[i] = (i % 3) * 5.0 * 178.3 + (i / 3) * 150.0;
    y[i] = (i / 3) * 2.5 * 178.3;
  }
  const lw_inflow inflow = {9.0, 268.0, 0.08};
  static double traj[N_STEPS * N], changed[N_STEPS * N];
  for (int k = 0; k < N_STEPS; ++k)
    for (int i = 0; i < N; ++i) traj[k * N + i] = (k >= 5 + 3 * i && k < 30) ? 4.0 * i - 16.0 : 2.0 * i - 8.0;
  double clobber[N], clobber_power[N];
  for (int i = 0; i < N; ++i) clobber[i] = 25.0;
  const lw_farm_result none = {NULL, NULL, NULL, clobber_power};
  const char *const *names = lw_model_config_names();
  for (int mdl = 0; names[mdl]; ++mdl) {
    lw_context *c = make_context(names[mdl], N);
    CHECK(lw_set_layout(c, N, x, y) == LW_OK);
    int steps[N * N], order[N], pos[N];
    CHECK(lw_delay_matrix(c, inflow.ws_mps, inflow.wd_deg, 10.0, NULL, steps) == LW_OK);
    CHECK(lw_downwind_order(c, inflow.wd_deg, order) == LW_OK);
    for (int p = 0; p < N; ++p) pos[order[p]] = p;
    const size_t size = lw_delayed_state_size(c);
    CHECK(size >= 2 * N);
    double *state = malloc(size * sizeof *state);
    CHECK(state != NULL);
    if (!state) return;
    long compared = 0;
    for (int r = 0; r < N; ++r) {
      for (int m = 0; m <= pos[r]; ++m) {
        /* The turbines at positions >= m take other yaws in `changed`. */
        memcpy(changed, traj, sizeof traj);
        for (int k = 0; k < N_STEPS; ++k)
          for (int p = m; p < N; ++p) changed[k * N + order[p]] += 7.0 + 0.1 * k;
        for (int k = 0; k < N_STEPS; k += 7) {
          double direct = 0, resumed = 0;
          CHECK(lw_delayed_save_prefix(c, &inflow, traj, N_STEPS, k, steps, r, m, state) == LW_OK);
          /* Other evaluations in between leave nothing in the context that the resume relies on. */
          CHECK(lw_evaluate(c, &inflow, clobber, &none) == LW_OK);
          CHECK(lw_delayed_resume_turbine(c, &inflow, traj, N_STEPS, k, steps, r, state, &resumed) == LW_OK);
          CHECK(lw_evaluate_delayed_turbine(c, &inflow, traj, N_STEPS, k, steps, r, &direct) == LW_OK);
          CHECK(same_bits(direct, resumed));
          CHECK(lw_evaluate(c, &inflow, clobber, &none) == LW_OK);
          CHECK(lw_delayed_resume_turbine(c, &inflow, changed, N_STEPS, k, steps, r, state, &resumed) == LW_OK);
          CHECK(lw_evaluate_delayed_turbine(c, &inflow, changed, N_STEPS, k, steps, r, &direct) == LW_OK);
          CHECK(same_bits(direct, resumed));
          compared += 2;
        }
      }
    }
    CHECK(compared > 200);

    /* Another step with the same prefix yaws: before step 5 nothing moves, so step 0's state serves
     * step 3 for the turbines upstream of the most downstream one. */
    const int last = order[N - 1];
    double direct = 0, resumed = 0;
    CHECK(lw_delayed_save_prefix(c, &inflow, traj, N_STEPS, 0, steps, last, N - 1, state) == LW_OK);
    CHECK(lw_evaluate_delayed_turbine(c, &inflow, traj, N_STEPS, 3, steps, last, &direct) == LW_OK);
    CHECK(lw_delayed_resume_turbine(c, &inflow, traj, N_STEPS, 3, steps, last, state, &resumed) == LW_OK);
    CHECK(same_bits(direct, resumed));

    /* Refusals: bad split, another receiver, another inflow, a new layout or configuration. */
    CHECK(lw_delayed_save_prefix(c, &inflow, traj, N_STEPS, 0, steps, order[2], 3, state) == LW_ERR_ARGUMENT);
    CHECK(lw_delayed_save_prefix(c, &inflow, traj, N_STEPS, 0, steps, last, -1, state) == LW_ERR_ARGUMENT);
    CHECK(lw_delayed_save_prefix(c, &inflow, traj, N_STEPS, 0, steps, last, 2, NULL) == LW_ERR_ARGUMENT);
    CHECK(lw_delayed_save_prefix(c, &inflow, traj, N_STEPS, N_STEPS, steps, last, 2, state) == LW_ERR_ARGUMENT);
    CHECK(lw_delayed_save_prefix(c, &inflow, traj, N_STEPS, 0, steps, last, 2, state) == LW_OK);
    CHECK(lw_delayed_resume_turbine(c, &inflow, traj, N_STEPS, 0, steps, order[N - 2], state, &resumed) ==
          LW_ERR_ARGUMENT);
    const lw_inflow other = {9.0, 268.5, 0.08};
    CHECK(lw_delayed_resume_turbine(c, &other, traj, N_STEPS, 0, steps, last, state, &resumed) == LW_ERR_ARGUMENT);
    double bad[N_STEPS * N];
    memcpy(bad, traj, sizeof bad);
    bad[0 * N + last] = NAN;
    CHECK(lw_delayed_resume_turbine(c, &inflow, bad, N_STEPS, 0, steps, last, state, &resumed) == LW_ERR_NONFINITE);
    CHECK(lw_delayed_resume_turbine(c, &inflow, traj, N_STEPS, 0, steps, last, state, NULL) == LW_ERR_ARGUMENT);
    CHECK(lw_delayed_resume_turbine(c, &inflow, traj, N_STEPS, 0, steps, last, state, &resumed) == LW_OK);
    lw_model_config config;
    CHECK(lw_model_config_by_name(names[mdl], &config) == LW_OK);
    CHECK(lw_context_set_config(c, &config) == LW_OK);
    CHECK(lw_delayed_resume_turbine(c, &inflow, traj, N_STEPS, 0, steps, last, state, &resumed) == LW_ERR_ARGUMENT);
    CHECK(lw_delayed_save_prefix(c, &inflow, traj, N_STEPS, 0, steps, last, 2, state) == LW_OK);
    CHECK(lw_set_layout(c, N, x, y) == LW_OK);
    CHECK(lw_delayed_resume_turbine(c, &inflow, traj, N_STEPS, 0, steps, last, state, &resumed) == LW_ERR_ARGUMENT);
    memset(state, 0, size * sizeof *state); /* not a saved state */
    CHECK(lw_delayed_resume_turbine(c, &inflow, traj, N_STEPS, 0, steps, last, state, &resumed) == LW_ERR_ARGUMENT);
    free(state);
    lw_context_destroy(c);
  }
  CHECK(lw_delayed_state_size(NULL) == 0);
}

/* The subset save/resume: with the prefix split it is lw_evaluate_delayed_turbine bit for
 * bit (also after the varying yaws change), and so with a reach matrix that keeps every pair; a
 * receiver with every source left out, or every pair, has the free stream's power; lists that
 * break the rules and states of the other kind are refused. */
static void test_delayed_subset(void) {
  enum { N = 9, N_STEPS = 40 };
  double x[N], y[N];
  for (int i = 0; i < N; ++i) { /* the staggered 3 x 3 farm of test_delayed_resume */
    x[i] = (i % 3) * 5.0 * 178.3 + (i / 3) * 150.0;
    y[i] = (i / 3) * 2.5 * 178.3;
  }
  const lw_inflow inflow = {9.0, 268.0, 0.08};
  static double traj[N_STEPS * N], changed[N_STEPS * N];
  for (int k = 0; k < N_STEPS; ++k)
    for (int i = 0; i < N; ++i) traj[k * N + i] = (k >= 5 + 3 * i && k < 30) ? 4.0 * i - 16.0 : 2.0 * i - 8.0;
  const char *const *names = lw_model_config_names();
  for (int mdl = 0; names[mdl]; ++mdl) {
    lw_context *c = make_context(names[mdl], N);
    CHECK(lw_set_layout(c, N, x, y) == LW_OK);
    int steps[N * N], order[N], pos[N], fixed[N], varying[N];
    CHECK(lw_delay_matrix(c, inflow.ws_mps, inflow.wd_deg, 10.0, NULL, steps) == LW_OK);
    CHECK(lw_downwind_order(c, inflow.wd_deg, order) == LW_OK);
    for (int p = 0; p < N; ++p) pos[order[p]] = p;
    const size_t size = lw_delayed_state_size(c);
    double *state = malloc(size * sizeof *state);
    CHECK(state != NULL);
    if (!state) return;
    long compared = 0;
    for (int r = 0; r < N; ++r) {
      for (int m = 0; m <= pos[r]; ++m) {
        int n_fixed = 0, n_varying = 0;
        for (int p = 0; p <= pos[r]; ++p) {
          if (p < m) fixed[n_fixed++] = p;
          else varying[n_varying++] = p;
        }
        memcpy(changed, traj, sizeof traj);
        for (int k = 0; k < N_STEPS; ++k)
          for (int p = m; p < N; ++p) changed[k * N + order[p]] += 7.0 + 0.1 * k;
        for (int k = 0; k < N_STEPS; k += 9) {
          double direct = 0, resumed = 0;
          CHECK(lw_delayed_save_subset(c, &inflow, traj, N_STEPS, k, steps, r, fixed, n_fixed, varying, n_varying,
                                       NULL, state) == LW_OK);
          CHECK(lw_delayed_resume_subset(c, &inflow, changed, N_STEPS, k, steps, r, varying, n_varying, NULL, state,
                                         &resumed) == LW_OK);
          CHECK(lw_evaluate_delayed_turbine(c, &inflow, changed, N_STEPS, k, steps, r, &direct) == LW_OK);
          CHECK(same_bits(direct, resumed));
          ++compared;
        }
      }
    }
    CHECK(compared > 150);

    /* Every source left out: the free stream's power at the receiver's own yaw. */
    const int last = order[N - 1], pl = N - 1;
    double alone = 0, free_power = 0;
    CHECK(lw_delayed_save_subset(c, &inflow, traj, N_STEPS, 3, steps, last, NULL, 0, &pl, 1, NULL, state) == LW_OK);
    CHECK(lw_delayed_resume_subset(c, &inflow, traj, N_STEPS, 3, steps, last, &pl, 1, NULL, state, &alone) == LW_OK);
    lw_turbine_power_ct(lw_context_turbine(c), inflow.ws_mps, traj[3 * N + last], &free_power, NULL);
    CHECK(free_power > 1e6 && fabs(alone - free_power) <= 1e-12 * free_power); /* its own table path */
    unsigned char none_reach[N * N], all_reach[N * N];
    memset(none_reach, 0, sizeof none_reach);
    memset(all_reach, 1, sizeof all_reach);
    int upstream[N];
    for (int p = 0; p < pl; ++p) upstream[p] = p;
    double blocked = 0, kept = 0, direct = 0;
    CHECK(lw_delayed_save_subset(c, &inflow, traj, N_STEPS, 3, steps, last, upstream, pl, &pl, 1, none_reach, state) ==
          LW_OK);
    CHECK(lw_delayed_resume_subset(c, &inflow, traj, N_STEPS, 3, steps, last, &pl, 1, none_reach, state, &blocked) ==
          LW_OK);
    CHECK(same_bits(blocked, alone));
    CHECK(lw_delayed_save_subset(c, &inflow, traj, N_STEPS, 3, steps, last, upstream, pl, &pl, 1, all_reach, state) ==
          LW_OK);
    CHECK(lw_delayed_resume_subset(c, &inflow, traj, N_STEPS, 3, steps, last, &pl, 1, all_reach, state, &kept) ==
          LW_OK);
    CHECK(lw_evaluate_delayed_turbine(c, &inflow, traj, N_STEPS, 3, steps, last, &direct) == LW_OK);
    CHECK(same_bits(kept, direct) && kept < alone);

    /* Refusals. */
    const int unsorted[2] = {1, 0}, to_last[2] = {0, N - 1}, other_end[2] = {0, 1};
    CHECK(lw_delayed_save_subset(c, &inflow, traj, N_STEPS, 0, steps, last, unsorted, 2, &pl, 1, NULL, state) ==
          LW_ERR_ARGUMENT);
    CHECK(lw_delayed_save_subset(c, &inflow, traj, N_STEPS, 0, steps, last, NULL, 0, other_end, 2, NULL, state) ==
          LW_ERR_ARGUMENT); /* the varying list must end at the receiver */
    CHECK(lw_delayed_save_subset(c, &inflow, traj, N_STEPS, 0, steps, last, to_last, 1, to_last, 2, NULL, state) ==
          LW_ERR_ARGUMENT); /* a position in both lists */
    CHECK(lw_delayed_save_subset(c, &inflow, traj, N_STEPS, 0, steps, last, to_last, 2, &pl, 1, NULL, state) ==
          LW_ERR_ARGUMENT); /* the receiver among the fixed */
    CHECK(lw_delayed_save_subset(c, &inflow, traj, N_STEPS, 0, steps, last, NULL, 0, to_last, 2, NULL, state) == LW_OK);
    CHECK(lw_delayed_resume_subset(c, &inflow, traj, N_STEPS, 0, steps, last, &pl, 1, NULL, state, &alone) ==
          LW_ERR_ARGUMENT); /* another varying list */
    CHECK(lw_delayed_resume_turbine(c, &inflow, traj, N_STEPS, 0, steps, last, state, &alone) == LW_ERR_ARGUMENT);
    CHECK(lw_delayed_save_prefix(c, &inflow, traj, N_STEPS, 0, steps, last, 2, state) == LW_OK);
    CHECK(lw_delayed_resume_subset(c, &inflow, traj, N_STEPS, 0, steps, last, &pl, 1, NULL, state, &alone) ==
          LW_ERR_ARGUMENT); /* a prefix state */
    free(state);
    lw_context_destroy(c);
  }
}

/* lw_wake_reach: later positions only; the row along the wind reached, a turbine 20 D aside not (at
 * 5 D downstream), every later one with the GCL Hill deflection; bad arguments refused. */
static void test_wake_reach(void) {
  const double x[3] = {0.0, 891.5, 891.5}, y[3] = {0.0, 0.0, 20 * 178.3};
  const lw_inflow inflow = {10.0, 270.0, 0.07};
  unsigned char reach[9];
  lw_context *c = make_context("niayifar-jimenez", 3);
  CHECK(lw_set_layout(c, 3, x, y) == LW_OK);
  CHECK(lw_wake_reach(c, &inflow, 33.0, 1e-12, reach) == LW_OK);
  CHECK(reach[0 * 3 + 1] == 1 && reach[0 * 3 + 2] == 0);
  CHECK(reach[1 * 3 + 0] == 0 && reach[2 * 3 + 0] == 0 && reach[0] == 0 && reach[4] == 0 && reach[8] == 0);
  CHECK(lw_wake_reach(c, &inflow, 33.0, 0.0, reach) == LW_ERR_RANGE);
  CHECK(lw_wake_reach(c, &inflow, 33.0, 1.0, reach) == LW_ERR_RANGE);
  CHECK(lw_wake_reach(c, &inflow, NAN, 1e-12, reach) == LW_ERR_NONFINITE);
  CHECK(lw_wake_reach(c, &inflow, 33.0, 1e-12, NULL) == LW_ERR_ARGUMENT);
  lw_context_destroy(c);
  c = make_context("bastankhah-hill", 3);
  CHECK(lw_set_layout(c, 3, x, y) == LW_OK);
  CHECK(lw_wake_reach(c, &inflow, 33.0, 1e-12, reach) == LW_OK);
  CHECK(reach[0 * 3 + 1] == 1 && reach[0 * 3 + 2] == 1 && reach[1 * 3 + 0] == 0);
  lw_context_destroy(c);
}

static void test_batch_and_flow_field(void) {
  const char *const *names = lw_model_config_names();
  for (int m = 0; names[m]; ++m) {
    lw_context *c = make_context(names[m], 3);
    CHECK(lw_set_layout(c, 3, kRowX, kRowY) == LW_OK);
    lw_inflow inflows[4] = {{10, 265, 0.07}, {8, 270, 0.05}, {12, 275, 0.1}, {10, 270, 0.07}};
    const double yaws[12] = {-14.6, -17.5, 0, 20, 15, 0, 0, 0, 0, 30, -30, 5};
    double batch_power[12], batch_ct[12];
    CHECK(lw_evaluate_batch(c, 4, inflows, 4, yaws, NULL, batch_ct, NULL, batch_power) == LW_OK);
    for (int k = 0; k < 4; ++k) {
      double p[3], ws[3];
      lw_farm_result r = {ws, NULL, NULL, p};
      CHECK(lw_evaluate(c, &inflows[k], yaws + 3 * k, &r) == LW_OK);
      for (int i = 0; i < 3; ++i) CHECK(p[i] == batch_power[3 * k + i]);
      /* Flow field just upstream of each turbine equals its effective wind speed (no own wake). */
      double px[3], py[3], field[3];
      for (int i = 0; i < 3; ++i) {
        const double theta = (270.0 - inflows[k].wd_deg) * 3.14159265358979323846 / 180.0;
        px[i] = kRowX[i] - 0.01 * cos(theta);
        py[i] = kRowY[i] - 0.01 * sin(theta);
      }
      CHECK(lw_flow_field(c, &inflows[k], yaws + 3 * k, 3, px, py, field) == LW_OK);
      for (int i = 0; i < 3; ++i) CHECK_NEAR(field[i], ws[i], 1e-4);
    }
    /* Far upstream the flow is undisturbed; in the near wake it is slowed. */
    double fx[2] = {-5000.0, 300.0}, fy[2] = {0.0, 0.0}, field[2];
    CHECK(lw_flow_field(c, &inflows[3], NULL, 2, fx, fy, field) == LW_OK);
    CHECK_NEAR(field[0], 10.0, 1e-12);
    CHECK(field[1] < 7.0);
    lw_context_destroy(c);
  }
}

/* A turbine out of service makes no power and no wake: the row with turbine 0 out equals the row of
 * turbines 1 and 2 alone; the delayed evaluation follows it; set_layout puts it back in service. */
static void test_out_of_service(void) {
  lw_context *c = make_context("niayifar-jimenez", 3);
  const lw_inflow inflow = {10.0, 270.0, 0.07};
  CHECK(lw_set_out_of_service(c, NULL) == LW_ERR_NO_LAYOUT);
  CHECK(lw_set_layout(c, 3, kRowX, kRowY) == LW_OK);
  const unsigned char out0[3] = {1, 0, 0};
  double p_all[3], p_out[3], p_two[2], ct_out[3], p_delayed[3];
  const double yaw[3] = {20.0, 10.0, 0.0};
  lw_farm_result r_all = {NULL, NULL, NULL, p_all}, r_out = {NULL, ct_out, NULL, p_out}, r_two = {NULL, NULL, NULL, p_two};
  CHECK(lw_evaluate(c, &inflow, yaw, &r_all) == LW_OK);
  CHECK(lw_set_out_of_service(c, out0) == LW_OK);
  CHECK(lw_evaluate(c, &inflow, yaw, &r_out) == LW_OK);
  CHECK(p_out[0] == 0.0 && ct_out[0] == 0.0);
  CHECK(p_out[1] > p_all[1] + 1e5); /* turbine 1 is out of turbine 0's wake */
  int steps[9];
  CHECK(lw_delay_matrix(c, 10.0, 270.0, 5.0, NULL, steps) == LW_OK);
  double traj[3 * 3];
  for (int k = 0; k < 3; ++k) for (int i = 0; i < 3; ++i) traj[k * 3 + i] = yaw[i];
  CHECK(lw_evaluate_delayed(c, &inflow, traj, 3, 2, steps, p_delayed) == LW_OK);
  CHECK_NEAR(p_delayed[1], p_out[1], 1e-6);
  CHECK_NEAR(p_delayed[2], p_out[2], 1e-6);
  lw_context *two = make_context("niayifar-jimenez", 2);
  CHECK(lw_set_layout(two, 2, kRowX + 1, kRowY + 1) == LW_OK);
  CHECK(lw_evaluate(two, &inflow, yaw + 1, &r_two) == LW_OK);
  CHECK_NEAR(p_out[1], p_two[0], 1e-6);
  CHECK_NEAR(p_out[2], p_two[1], 1e-6);
  CHECK(lw_set_layout(c, 3, kRowX, kRowY) == LW_OK); /* back in service */
  CHECK(lw_evaluate(c, &inflow, yaw, &r_out) == LW_OK);
  for (int i = 0; i < 3; ++i) CHECK_NEAR(p_out[i], p_all[i], 1e-6);
  lw_context_destroy(two);
  lw_context_destroy(c);
}

/* Named turbines and layouts, and their specifications from C (the processes' --turbine, --layout). */
static void test_names_and_specs(void) {
  const char *const *turbines = lw_turbine_names();
  const char *const *layouts = lw_layout_names();
  CHECK(strcmp(turbines[0], "dtu10mw") == 0 && strcmp(turbines[1], "v80") == 0 && turbines[2] == NULL);
  CHECK(strcmp(layouts[0], "row3") == 0 && strcmp(layouts[2], "hornsrev1") == 0 && layouts[3] == NULL);
  lw_turbine t;
  double p = 0.0, ct = 0.0;
  CHECK(lw_turbine_by_name("v80", &t) == LW_OK && t.diameter_m == 80.0 && t.hub_height_m == 70.0 && t.n_rows == 23);
  lw_turbine_power_ct(&t, 3.5, 0.0, &p, &ct);
  CHECK_NEAR(p, 33300.0, 1e-9);
  CHECK_NEAR(ct, 0.409, 1e-15);
  lw_turbine_power_ct(&t, 26.0, 0.0, &p, &ct); /* PyWake holds the table's last row */
  CHECK(p == 2e6 && ct == 0.053);
  CHECK(lw_turbine_by_name("v90", &t) == LW_ERR_ARGUMENT);
  char error[256] = "";
  CHECK(lw_turbine_from_spec("v90", &t, error, sizeof error) == LW_ERR_ARGUMENT && strstr(error, "'v90'") != NULL);
  CHECK(lw_turbine_from_spec("dtu10mw", &t, error, sizeof error) == LW_OK && t.diameter_m == 178.3);
  double x[128], y[128];
  int n = 0;
  CHECK(lw_layout_by_name("row3", 178.3, 128, &n, x, y) == LW_OK && n == 3);
  CHECK(x[0] == kRowX[0] && x[1] == kRowX[1] && x[2] == kRowX[2] && y[2] == 0.0);
  CHECK(lw_layout_by_name("hornsrev1", 80.0, 128, &n, x, y) == LW_OK && n == 80);
  CHECK(lw_layout_by_name("hornsrev1", 80.0, 79, &n, x, y) == LW_ERR_CAPACITY);
  CHECK(lw_layout_by_name("grid4x4", 80.0, 128, &n, x, y) == LW_OK && n == 16 && x[5] == 400.0 && y[5] == 320.0);
  CHECK(lw_layout_from_spec("0,0;0,500", 178.3, 128, &n, x, y, error, sizeof error) == LW_OK && n == 2 && y[1] == 500.0);
  CHECK(lw_layout_from_spec("0,0;0,50", 178.3, 128, &n, x, y, error, sizeof error) == LW_ERR_RANGE);
  CHECK(strstr(error, "closer than one rotor diameter") != NULL);
  CHECK(lw_layout_from_spec("0,0;1,1;2000,0", 178.3, 2, &n, x, y, error, sizeof error) == LW_ERR_CAPACITY);
  CHECK(lw_layout_from_spec("0,0", 178.3, 128, &n, x, y, NULL, 0) == LW_OK && n == 1); /* no error buffer */
  CHECK(lw_layout_validate(0, x, y, 178.3, 128, error, sizeof error) == LW_ERR_ARGUMENT);
  CHECK(lw_layout_validate(2, kRowX, kRowY, 892.0, 128, error, sizeof error) == LW_ERR_RANGE);
  CHECK(lw_layout_validate(3, kRowX, kRowY, 891.5, 128, error, sizeof error) == LW_OK);
  char tiny[8]; /* a message longer than the buffer is cut, still terminated */
  CHECK(lw_layout_from_spec("row9", 178.3, 128, &n, x, y, tiny, sizeof tiny) != LW_OK && strlen(tiny) == 7);
}

int main(void) {
  test_names_and_specs();
  test_out_of_service();
  test_arguments();
  test_turbine();
  test_delay_matrix();
  test_yaw_history();
  test_delayed_power();
  test_delayed_resume();
  test_delayed_subset();
  test_wake_reach();
  test_batch_and_flow_field();
  return TEST_RESULT();
}
