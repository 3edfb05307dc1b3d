/* WakeSteer C policy: inference and the descriptor's checks (policy.h) — all that the controller
 * and a firmware build link. The file format, the C emitter and the random networks are in
 * policy_file.c, policy_emit.c and policy_random.c. */
#include "policy.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "policy_internal.h"

void wsp_put_msg(char *msg, size_t len, const char *fmt, ...) {
  va_list ap;
  if (!msg || len == 0) return;
  va_start(ap, fmt);
  vsnprintf(msg, len, fmt, ap);
  va_end(ap);
}

/* ------------------------------------------------------------------ shapes and wsp_segments */

uint32_t wsp_layer_in(const policy_t *p, uint32_t l) { return l == 0 ? p->obs_dim : p->hidden_dim[l - 1]; }
uint32_t wsp_layer_out(const policy_t *p, uint32_t l) { return l == p->n_hidden ? p->act_dim : p->hidden_dim[l]; }

int wsp_check_dims(const policy_t *p, char *msg, size_t len) {
  uint32_t l;
  if (p->obs_dim < 1 || p->obs_dim > POLICY_MAX_OBS) {
    wsp_put_msg(msg, len, "obs_dim %lu outside 1..%u", (unsigned long)p->obs_dim, POLICY_MAX_OBS);
    return 0;
  }
  if (p->act_dim < 1 || p->act_dim > POLICY_MAX_ACT) {
    wsp_put_msg(msg, len, "act_dim %lu outside 1..%u", (unsigned long)p->act_dim, POLICY_MAX_ACT);
    return 0;
  }
  if (p->n_hidden < 1 || p->n_hidden > POLICY_MAX_HIDDEN_LAYERS) {
    wsp_put_msg(msg, len, "n_hidden %lu outside 1..%u", (unsigned long)p->n_hidden, POLICY_MAX_HIDDEN_LAYERS);
    return 0;
  }
  for (l = 0; l < POLICY_MAX_HIDDEN_LAYERS; ++l) {
    const uint32_t h = p->hidden_dim[l];
    if (l < p->n_hidden && (h < 1 || h > POLICY_MAX_HIDDEN)) {
      wsp_put_msg(msg, len, "hidden_dim[%lu] = %lu outside 1..%u", (unsigned long)l, (unsigned long)h,
                  POLICY_MAX_HIDDEN);
      return 0;
    }
    if (l >= p->n_hidden && h != 0) {
      wsp_put_msg(msg, len, "hidden_dim[%lu] = %lu but n_hidden is %lu (must be 0)", (unsigned long)l, (unsigned long)h,
                  (unsigned long)p->n_hidden);
      return 0;
    }
  }
  if (p->hidden_activation != POLICY_ACT_RELU && p->hidden_activation != POLICY_ACT_TANH) {
    wsp_put_msg(msg, len, "unknown hidden_activation %lu (1 = ReLU, 2 = tanh)", (unsigned long)p->hidden_activation);
    return 0;
  }
  if (p->obs_input != POLICY_OBS_NORMALISED && p->obs_input != POLICY_OBS_RAW) {
    wsp_put_msg(msg, len, "unknown obs_input %lu (0 = normalised, 1 = raw)", (unsigned long)p->obs_input);
    return 0;
  }
  return 1;
}

size_t wsp_segments(const policy_t *p, const float **ptr, size_t *count) {
  size_t n = 0;
  uint32_t l;
  if (!wsp_check_dims(p, NULL, 0)) return 0;
  ptr[n] = p->obs_offset, count[n++] = p->obs_dim;
  ptr[n] = p->obs_scale, count[n++] = p->obs_dim;
  for (l = 0; l <= p->n_hidden; ++l) {
    ptr[n] = p->weight[l], count[n++] = (size_t)wsp_layer_in(p, l) * wsp_layer_out(p, l);
    ptr[n] = p->bias[l], count[n++] = wsp_layer_out(p, l);
  }
  ptr[n] = p->action_scale, count[n++] = p->act_dim;
  ptr[n] = p->action_bias, count[n++] = p->act_dim;
  return n;
}

static const char *const k_segment_names[] = {"obs_offset", "obs_scale", "weight", "bias"};
static void segment_name(const policy_t *p, size_t s, char *out, size_t len) {
  const size_t last = 2 + 2 * ((size_t)p->n_hidden + 1);
  if (s < 2) wsp_put_msg(out, len, "%s", k_segment_names[s]);
  else if (s < last)
    wsp_put_msg(out, len, "layer %lu %s", (unsigned long)((s - 2) / 2), k_segment_names[2 + (s - 2) % 2]);
  else wsp_put_msg(out, len, "%s", s == last ? "action_scale" : "action_bias");
}

size_t policy_param_count(const policy_t *p) {
  const float *ptr[WSP_MAX_SEGMENTS];
  size_t count[WSP_MAX_SEGMENTS], n, s, total = 0;
  if (!p) return 0;
  n = wsp_segments(p, ptr, count);
  for (s = 0; s < n; ++s) total += count[s];
  return total;
}

int policy_layer_shape(const policy_t *p, uint32_t layer, uint32_t *in_dim, uint32_t *out_dim) {
  if (!p || !wsp_check_dims(p, NULL, 0) || layer > p->n_hidden) return POLICY_ERR_ARG;
  if (in_dim) *in_dim = wsp_layer_in(p, layer);
  if (out_dim) *out_dim = wsp_layer_out(p, layer);
  return POLICY_OK;
}

void wsp_layout(policy_t *p, float *params) {
  float *q = params;
  uint32_t l;
  p->obs_offset = q, q += p->obs_dim;
  p->obs_scale = q, q += p->obs_dim;
  for (l = 0; l <= POLICY_MAX_HIDDEN_LAYERS; ++l) {
    if (l <= p->n_hidden) {
      p->weight[l] = q, q += (size_t)wsp_layer_in(p, l) * wsp_layer_out(p, l);
      p->bias[l] = q, q += wsp_layer_out(p, l);
    } else {
      p->weight[l] = NULL;
      p->bias[l] = NULL;
    }
  }
  p->action_scale = q, q += p->act_dim;
  p->action_bias = q;
}

/* ------------------------------------------------------------------ validation */

static int check_tag(const char *tag, const char *name, char *msg, size_t len) {
  size_t i = 0;
  while (i < POLICY_TAG_LEN && tag[i] != '\0') {
    const unsigned char c = (unsigned char)tag[i];
    if (c < 0x20 || c > 0x7e) {
      wsp_put_msg(msg, len, "%s has a non-printable byte 0x%02x at %lu", name, c, (unsigned long)i);
      return 0;
    }
    ++i;
  }
  if (i == POLICY_TAG_LEN) {
    wsp_put_msg(msg, len, "%s is not NUL-terminated within %u bytes", name, POLICY_TAG_LEN);
    return 0;
  }
  for (; i < POLICY_TAG_LEN; ++i)
    if (tag[i] != '\0') {
      wsp_put_msg(msg, len, "%s is not NUL-padded (byte %lu after its end is not 0)", name, (unsigned long)i);
      return 0;
    }
  return 1;
}

static int check_range(double lo, double hi, const char *name, char *msg, size_t len) {
  if (!isfinite(lo) || !isfinite(hi) || lo > hi) {
    wsp_put_msg(msg, len, "%s range [%g, %g] is not finite with min <= max", name, lo, hi);
    return 0;
  }
  return 1;
}

int wsp_check_policy(const policy_t *p, char *msg, size_t len) {
  const float *ptr[WSP_MAX_SEGMENTS];
  size_t count[WSP_MAX_SEGMENTS], n, s, i;
  if (!wsp_check_dims(p, msg, len)) return POLICY_ERR_DIMS;
  n = wsp_segments(p, ptr, count);
  for (s = 0; s < n; ++s) {
    char name[64];
    if (!ptr[s]) {
      segment_name(p, s, name, sizeof name);
      wsp_put_msg(msg, len, "%s is NULL", name);
      return POLICY_ERR_ARG;
    }
    for (i = 0; i < count[s]; ++i)
      if (!isfinite(ptr[s][i])) {
        segment_name(p, s, name, sizeof name);
        wsp_put_msg(msg, len, "%s[%lu] is %s", name, (unsigned long)i, isnan(ptr[s][i]) ? "NaN" : "Inf");
        return POLICY_ERR_VALUE;
      }
  }
  if (!isfinite(p->yaw_limit_deg) || !(p->yaw_limit_deg > 0.0) || p->yaw_limit_deg > 90.0) {
    wsp_put_msg(msg, len, "yaw_limit_deg %g outside (0, 90]", p->yaw_limit_deg);
    return POLICY_ERR_VALUE;
  }
  if (!check_range(p->wd_deg_min, p->wd_deg_max, "wd_deg", msg, len) ||
      !check_range(p->ws_mps_min, p->ws_mps_max, "ws_mps", msg, len) ||
      !check_range(p->ti_min, p->ti_max, "ti", msg, len) || !check_tag(p->action_tag, "action_tag", msg, len) ||
      !check_tag(p->obs_tag, "obs_tag", msg, len) || !check_tag(p->label, "label", msg, len))
    return POLICY_ERR_VALUE;
  return POLICY_OK;
}

int policy_validate(const policy_t *p, char *err, size_t errlen) {
  char msg[WSP_MSG_LEN];
  int rc;
  if (!p) {
    wsp_put_msg(err, errlen, "invalid policy: NULL");
    return POLICY_ERR_ARG;
  }
  rc = wsp_check_policy(p, msg, sizeof msg);
  if (rc != POLICY_OK) wsp_put_msg(err, errlen, "invalid policy: %s", msg);
  else wsp_put_msg(err, errlen, "%s", "");
  return rc;
}

/* ------------------------------------------------------------------ inference */

/* Fixed summation order (policy.h): accumulator k of a row takes the terms i = k mod 8, then
 * ((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7)). Written so that the compiler keeps each row's 8
 * accumulators in two 4-wide (SSE/NEON) registers; four rows at a time share the loads of x and
 * hide the add latency. Every row gets the same operations in the same order however it is grouped. */
static float sum8(const float *s) { return ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7])); }

static void dense(const float *w, const float *b, uint32_t in, uint32_t out, const float *x, float *y) {
  const size_t n = in, m = n & ~(size_t)7, tail = n - m;
  size_t i, j, k, r;
  for (j = 0; j + 4 <= out; j += 4) {
    const float *wr = w + j * n;
    float s[4][8] = {{0}}; /* indexed by constants only (after unrolling): stays in registers */
    for (i = 0; i < m; i += 8)
      for (r = 0; r < 4; ++r)
        for (k = 0; k < 8; ++k) s[r][k] += wr[r * n + i + k] * x[i + k];
    for (r = 0; r < 4; ++r)
      for (k = 0; k < 8; ++k)
        if (k < tail) s[r][k] += wr[r * n + m + k] * x[m + k];
    for (r = 0; r < 4; ++r) y[j + r] = sum8(s[r]) + b[j + r];
  }
  for (; j < out; ++j) {
    const float *w0 = w + j * n;
    float s0[8] = {0};
    for (i = 0; i < m; i += 8)
      for (k = 0; k < 8; ++k) s0[k] += w0[i + k] * x[i + k];
    for (k = 0; k < 8; ++k)
      if (k < tail) s0[k] += w0[m + k] * x[m + k];
    y[j] = sum8(s0) + b[j];
  }
}

/* Cheap per-call check: dims within the maxima and the arrays present (bounds every loop). */
static int usable(const policy_t *p) {
  uint32_t l;
  if (!wsp_check_dims(p, NULL, 0) || !p->obs_offset || !p->obs_scale || !p->action_scale || !p->action_bias) return 0;
  for (l = 0; l <= p->n_hidden; ++l)
    if (!p->weight[l] || !p->bias[l]) return 0;
  return 1;
}

int policy_act(const policy_t *p, const float *obs, float *action_out) {
  float a[POLICY_MAX_OBS], b[POLICY_MAX_OBS]; /* >= every layer width */
  float *cur = a, *nxt = b, *t;
  uint32_t i, l, in;
  if (!p || !obs || !action_out || !usable(p)) return POLICY_ERR_ARG;
  for (i = 0; i < p->obs_dim; ++i)
    if (!isfinite(obs[i])) return POLICY_ERR_INPUT;
  for (i = 0; i < p->obs_dim; ++i) cur[i] = (obs[i] - p->obs_offset[i]) * p->obs_scale[i];
  in = p->obs_dim;
  for (l = 0; l < p->n_hidden; ++l) {
    const uint32_t out = p->hidden_dim[l];
    dense(p->weight[l], p->bias[l], in, out, cur, nxt);
    if (p->hidden_activation == POLICY_ACT_RELU) {
      for (i = 0; i < out; ++i) nxt[i] = nxt[i] < 0.0f ? 0.0f : nxt[i]; /* NaN propagates, as torch's */
    } else {
      for (i = 0; i < out; ++i) nxt[i] = tanhf(nxt[i]);
    }
    t = cur, cur = nxt, nxt = t;
    in = out;
  }
  dense(p->weight[p->n_hidden], p->bias[p->n_hidden], in, p->act_dim, cur, nxt);
  /* An overflow anywhere upstream reaches the mean as Inf or NaN (Inf * w, Inf - Inf, Inf * 0). */
  for (i = 0; i < p->act_dim; ++i)
    if (!isfinite(nxt[i])) return POLICY_ERR_NUMERIC;
  for (i = 0; i < p->act_dim; ++i) {
    nxt[i] = tanhf(nxt[i]) * p->action_scale[i] + p->action_bias[i];
    if (!isfinite(nxt[i])) return POLICY_ERR_NUMERIC;
  }
  memcpy(action_out, nxt, (size_t)p->act_dim * sizeof(float));
  return POLICY_OK;
}

int policy_act_d(const policy_t *p, const double *obs, double *action_out) {
  float x[POLICY_MAX_OBS], y[POLICY_MAX_ACT];
  uint32_t i;
  int rc;
  if (!p || !obs || !action_out || !usable(p)) return POLICY_ERR_ARG;
  for (i = 0; i < p->obs_dim; ++i) {
    if (!isfinite(obs[i]) || fabs(obs[i]) > (double)FLT_MAX) return POLICY_ERR_INPUT;
    x[i] = (float)obs[i];
  }
  rc = policy_act(p, x, y);
  if (rc != POLICY_OK) return rc;
  for (i = 0; i < p->act_dim; ++i) action_out[i] = (double)y[i];
  return POLICY_OK;
}

static double denorm(float a, double lo, double hi) {
  const double c = a < -1.0f ? -1.0 : (a > 1.0f ? 1.0 : (double)a);
  return lo + (c + 1.0) * 0.5 * (hi - lo);
}

int policy_denormalise_inflow(const policy_t *p, const float action[3], double *wd_deg, double *ws_mps, double *ti) {
  if (!p || !action || !wd_deg || !ws_mps || !ti || p->act_dim != 3) return POLICY_ERR_ARG;
  if (!isfinite(action[0]) || !isfinite(action[1]) || !isfinite(action[2])) return POLICY_ERR_INPUT;
  *wd_deg = denorm(action[0], p->wd_deg_min, p->wd_deg_max);
  *ws_mps = denorm(action[1], p->ws_mps_min, p->ws_mps_max);
  *ti = denorm(action[2], p->ti_min, p->ti_max);
  return POLICY_OK;
}

policy_kind_t policy_action_kind(const policy_t *p) {
  if (!p) return POLICY_KIND_UNKNOWN;
  if (strncmp(p->action_tag, "mpc-estimate", 12) == 0) return POLICY_KIND_MPC_ESTIMATE;
  if (strncmp(p->action_tag, "rl-direct", 9) == 0) return POLICY_KIND_RL_DIRECT;
  return POLICY_KIND_UNKNOWN;
}

const char *policy_status_name(int status) {
  switch (status) {
    case POLICY_OK: return "ok";
    case POLICY_ERR_ARG: return "bad argument";
    case POLICY_ERR_IO: return "i/o error";
    case POLICY_ERR_MAGIC: return "bad magic";
    case POLICY_ERR_VERSION: return "unsupported version";
    case POLICY_ERR_DIMS: return "bad dims or header";
    case POLICY_ERR_TRUNCATED: return "truncated file";
    case POLICY_ERR_TRAILING: return "trailing bytes";
    case POLICY_ERR_CHECKSUM: return "checksum mismatch";
    case POLICY_ERR_VALUE: return "bad value";
    case POLICY_ERR_INPUT: return "non-finite observation";
    case POLICY_ERR_NUMERIC: return "non-finite action";
    default: return "unknown status";
  }
}
