/* Evaluations allocate nothing: this program interposes the C allocator (malloc and friends, which
 * operator new also ends in) and counts calls while libwake evaluates. Not built under sanitizers,
 * which bring allocators of their own. */
#define _GNU_SOURCE
#include <libwake/libwake.h>
#include <stddef.h>
#include <stdlib.h>

#include "test_check.h"

#include "alloc_counter.h"

enum { N = 40, STEPS = 120 };

int main(void) {
  static double x[N], y[N], yaw[N], power[N], ws[N], ct[N], ti[N];
  static double yaw_batch[8 * N], power_batch[8 * N], traj[STEPS * N], field_x[50], field_y[50],
      field[50];
  static int delay_steps[N * N];
  static unsigned char reach[N * N];
  static double state[8 + 2 * N]; /* checked against lw_delayed_state_size below */
  for (int i = 0; i < N; ++i) { /* an 8 x 5 staggered farm */
    x[i] = (i % 8) * 5.0 * 178.3 + (i / 8 % 2) * 300.0;
    y[i] = (i / 8) * 4.0 * 178.3;
    yaw[i] = (i % 5) * 7.0 - 14.0;
  }
  for (int k = 0; k < 8 * N; ++k) yaw_batch[k] = (k % 11) * 5.0 - 25.0;
  for (int k = 0; k < STEPS * N; ++k) traj[k] = (k / N > 50) ? 15.0 : 0.0;
  for (int k = 0; k < 50; ++k) {
    field_x[k] = k * 150.0;
    field_y[k] = (k % 7) * 100.0;
  }
  const lw_inflow inflows[3] = {{10, 270, 0.07}, {9, 263, 0.06}, {11, 281, 0.09}};

  const char *const *names = lw_model_config_names();
  for (int m = 0; names[m]; ++m) {
    lw_turbine turbine;
    lw_model_config config;
    lw_turbine_dtu10mw(&turbine);
    CHECK(lw_model_config_by_name(names[m], &config) == LW_OK);
    lw_context *c = lw_context_create(N, &turbine, &config, NULL); /* init may allocate */
    lw_yaw_history *h = lw_yaw_history_create(N, 200);
    CHECK(c != NULL && h != NULL);
    if (!c || !h) return 1;
    CHECK(lw_delayed_state_size(c) <= sizeof state / sizeof state[0]);

    g_counting = 1;
    g_allocations = 0;
    CHECK(lw_set_layout(c, N, x, y) == LW_OK);
    for (int r = 0; r < 3; ++r) {
      const lw_farm_result res = {ws, ct, ti, power};
      CHECK(lw_evaluate(c, &inflows[r], yaw, &res) == LW_OK);
      CHECK(lw_evaluate_batch(c, 8, &inflows[r], 1, yaw_batch, NULL, NULL, NULL, power_batch) == LW_OK);
      CHECK(lw_flow_field(c, &inflows[r], yaw, 50, field_x, field_y, field) == LW_OK);
      CHECK(lw_delay_matrix(c, inflows[r].ws_mps, inflows[r].wd_deg, 5.0, NULL, delay_steps) == LW_OK);
      CHECK(lw_evaluate_delayed(c, &inflows[r], traj, STEPS, STEPS - 1, delay_steps, power) == LW_OK);
      /* The resumable single-receiver evaluation: the most downstream turbine, half its upstream saved. */
      int order[N];
      double resumed = 0.0;
      CHECK(lw_downwind_order(c, inflows[r].wd_deg, order) == LW_OK);
      CHECK(lw_delayed_save_prefix(c, &inflows[r], traj, STEPS, STEPS - 1, delay_steps, order[N - 1], N / 2,
                                   state) == LW_OK);
      CHECK(lw_delayed_resume_turbine(c, &inflows[r], traj, STEPS, STEPS - 1, delay_steps, order[N - 1], state,
                                      &resumed) == LW_OK);
      CHECK(resumed == power[order[N - 1]]);
      /* The subset pair (the same split) and the reach cone. */
      int fixed_pos[N], varying_pos[N];
      for (int p = 0; p < N; ++p) *(p < N / 2 ? &fixed_pos[p] : &varying_pos[p - N / 2]) = p;
      CHECK(lw_delayed_save_subset(c, &inflows[r], traj, STEPS, STEPS - 1, delay_steps, order[N - 1], fixed_pos,
                                   N / 2, varying_pos, N - N / 2, NULL, state) == LW_OK);
      CHECK(lw_delayed_resume_subset(c, &inflows[r], traj, STEPS, STEPS - 1, delay_steps, order[N - 1], varying_pos,
                                     N - N / 2, NULL, state, &resumed) == LW_OK);
      CHECK(resumed == power[order[N - 1]]);
      CHECK(lw_wake_reach(c, &inflows[r], 33.0, 1e-12, reach) == LW_OK);
      CHECK(lw_delayed_save_subset(c, &inflows[r], traj, STEPS, STEPS - 1, delay_steps, order[N - 1], fixed_pos,
                                   N / 2, varying_pos, N - N / 2, reach, state) == LW_OK);
      CHECK(lw_delayed_resume_subset(c, &inflows[r], traj, STEPS, STEPS - 1, delay_steps, order[N - 1], varying_pos,
                                     N - N / 2, reach, state, &resumed) == LW_OK);
      CHECK(lw_yaw_history_push(h, yaw) == LW_OK);
      CHECK(lw_yaw_history_copy_recent(h, STEPS, traj) == LW_OK);
    }
    CHECK(lw_context_set_config(c, &config) == LW_OK);
    const lw_farm_result res = {ws, ct, ti, power};
    CHECK(lw_evaluate(c, &inflows[0], yaw, &res) == LW_OK);
    g_counting = 0;
    if (g_allocations != 0)
      fprintf(stderr, "model %s: %ld allocation(s) during evaluation\n", names[m], g_allocations);
    CHECK(g_allocations == 0);

    /* The counter itself works: creating a context is counted. */
    g_counting = 1;
    g_allocations = 0;
    lw_context *probe = lw_context_create(4, &turbine, &config, NULL);
    g_counting = 0;
    CHECK(g_allocations > 0);
    lw_context_destroy(probe);
    lw_yaw_history_destroy(h);
    lw_context_destroy(c);
  }
  return TEST_RESULT();
}
