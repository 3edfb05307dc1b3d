/* A firmware build's link of the C policy: the inference library and the generated weights
 * compiled in (wakesteer_policy_add_library), nothing of the tool side (file, emitter, random
 * networks; tests/controller/policy.cmake links nothing else). That this links is half the check;
 * the other half runs the builtin as the controller does: validate once, then act, and refuse a
 * non-finite observation without writing the action. */
#include <math.h>
#include <stdint.h>

#include "policy.h"
#include "test_check.h"

int main(void) {
  float obs[POLICY_MAX_OBS] = {0}, act[POLICY_MAX_ACT], untouched[POLICY_MAX_ACT];
  const policy_t *p = wakesteer_policy_builtin();
  uint32_t i;
  char err[256];
  CHECK(WAKESTEER_POLICY_HAS_BUILTIN == 1);
  CHECK(p != NULL);
  if (!p) return TEST_RESULT();
  CHECK(policy_validate(p, err, sizeof err) == POLICY_OK);
  for (i = 0; i < p->obs_dim; ++i) obs[i] = 0.25f * (float)((int)(i % 5) - 2);
  CHECK(policy_act(p, obs, act) == POLICY_OK);
  for (i = 0; i < p->act_dim; ++i) {
    /* tanh(mean) * scale + bias: within |scale| + |bias| */
    CHECK(isfinite(act[i]));
    CHECK(fabsf(act[i]) <= fabsf(p->action_scale[i]) + fabsf(p->action_bias[i]));
    untouched[i] = act[i];
  }
  obs[0] = NAN;
  CHECK(policy_act(p, obs, act) == POLICY_ERR_INPUT);
  for (i = 0; i < p->act_dim; ++i) CHECK(act[i] == untouched[i]);
  return TEST_RESULT();
}
