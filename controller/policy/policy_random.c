/* WakeSteer C policy: seeded random networks for tests and benchmarks (policy_random.h). */
#include "policy_random.h"

#include <math.h>
#include <string.h>

#include "policy_internal.h"

/* ------------------------------------------------------------------ random networks */

static uint64_t splitmix64(uint64_t *s) {
  uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
/* Uniform in [-1, 1), 24 random bits: exact in float. */
static float uniform_pm1(uint64_t *s) { return (float)((double)(splitmix64(s) >> 40) * (1.0 / 8388608.0) - 1.0); }

int policy_init_random(policy_storage_t *st, uint32_t obs_dim, uint32_t n_hidden, const uint32_t *hidden_dim,
                       uint32_t act_dim, uint64_t seed, char *err, size_t errlen) {
  char msg[WSP_MSG_LEN];
  policy_t p;
  uint64_t s = seed;
  uint32_t l, i;
  size_t k;
  if (!st || (n_hidden > 0 && !hidden_dim)) {
    wsp_put_msg(err, errlen, "policy random: NULL argument");
    return POLICY_ERR_ARG;
  }
  memset(&st->policy, 0, sizeof st->policy);
  memset(&p, 0, sizeof p);
  p.obs_dim = obs_dim;
  p.act_dim = act_dim;
  p.n_hidden = n_hidden;
  for (l = 0; l < n_hidden && l < POLICY_MAX_HIDDEN_LAYERS; ++l) p.hidden_dim[l] = hidden_dim[l];
  p.hidden_activation = POLICY_ACT_RELU;
  p.obs_input = POLICY_OBS_NORMALISED;
  if (n_hidden > POLICY_MAX_HIDDEN_LAYERS || !wsp_check_dims(&p, msg, sizeof msg)) {
    if (n_hidden > POLICY_MAX_HIDDEN_LAYERS)
      wsp_put_msg(msg, sizeof msg, "n_hidden %lu outside 1..%u", (unsigned long)n_hidden, POLICY_MAX_HIDDEN_LAYERS);
    wsp_put_msg(err, errlen, "policy random: %s", msg);
    return POLICY_ERR_DIMS;
  }
  wsp_layout(&p, st->params);
  { /* the descriptor's const pointers, as offsets into the storage this function fills */
    float *w;
    for (i = 0; i < obs_dim; ++i) {
      st->params[i] = 0.1f * uniform_pm1(&s);
      st->params[obs_dim + i] = 1.0f + 0.25f * uniform_pm1(&s);
    }
    for (l = 0; l <= n_hidden; ++l) {
      const size_t in = wsp_layer_in(&p, l), o = wsp_layer_out(&p, l);
      const float bound = 1.0f / sqrtf((float)in);
      w = st->params + (p.weight[l] - st->params);
      for (k = 0; k < in * o; ++k) w[k] = bound * uniform_pm1(&s);
      w = st->params + (p.bias[l] - st->params);
      for (k = 0; k < o; ++k) w[k] = bound * uniform_pm1(&s);
    }
    w = st->params + (p.action_scale - st->params);
    for (i = 0; i < act_dim; ++i) w[i] = 1.0f + 0.5f * uniform_pm1(&s);
    w = st->params + (p.action_bias - st->params);
    for (i = 0; i < act_dim; ++i) w[i] = 0.25f * uniform_pm1(&s);
  }
  p.yaw_limit_deg = 33.0;
  p.wd_deg_min = 250.0, p.wd_deg_max = 290.0;
  p.ws_mps_min = 4.0, p.ws_mps_max = 16.0;
  p.ti_min = 0.02, p.ti_max = 0.2;
  wsp_put_msg(p.action_tag, sizeof p.action_tag, "random");
  wsp_put_msg(p.obs_tag, sizeof p.obs_tag, "random");
  wsp_put_msg(p.label, sizeof p.label, "random seed %llu", (unsigned long long)seed);
  st->policy = p;
  wsp_put_msg(err, errlen, "%s", "");
  return POLICY_OK;
}
