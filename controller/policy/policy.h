/* WakeSteer C policy: the SAC actor's deterministic action in plain C99 — no allocation, no
 * dependency but libm, no mutable global state (reentrant: one policy serves every env), bounded
 * time (loops bounded by the fixed maxima below).
 *
 * ============================================================================================
 * The network (CleanRL sac_continuous_action.py, class Actor, deterministic action)
 * ============================================================================================
 *   x0 = (obs - obs_offset) * obs_scale                    per input; identity by default
 *   x_l = act(W_l x_{l-1} + b_l),  l = 1 .. n_hidden        CleanRL: fc1, fc2 (n_hidden = 2), ReLU
 *   mean = W_m x_{n_hidden} + b_m                            CleanRL: fc_mean (fc_logstd not needed)
 *   action = tanh(mean) * action_scale + action_bias         CleanRL's buffers; 1 and 0 for [-1, 1]
 * Everything is IEEE float32 (as torch's default dtype), compiled with -ffp-contract=off (no fused
 * multiply-add). Each dot product has a fixed summation order: accumulator k (k = 0..7) sums
 * W[j][i]*x[i] over i = k mod 8 in increasing i, then
 *   y_j = (((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))) + b_j.
 * That order is not torch's (torch's GEMM blocks differ), so parity with torch is within a float
 * tolerance (about 1e-6 relative); the two ways of getting weights below give bit-identical
 * actions because they run this same code on the same float values. tanh is libm's tanhf.
 * Weights are W[out][in] row-major — torch's nn.Linear.weight layout, so `w.flatten()` is the order.
 *
 * Observation: `obs_input` says what the caller must pass: POLICY_OBS_NORMALISED (the observation
 * already in the trainer's normalised form, docs/design.md "RL": per turbine (ws, wd, yaw) in [-1, 1];
 * offset 0 and scale 1 then) or POLICY_OBS_RAW (physical measurements; obs_offset/obs_scale do the
 * normalisation, e.g. offset = (low + high)/2, scale = 2/(high - low)). `obs_tag` names the layout;
 * the controller computes the one it names (controller/core/observation.hpp: "raw ws,wd,yaw per
 * turbine[ mean Ns][ +prev action]", rolling means over N s and the previous action) and refuses a
 * layout of that grammar it cannot compute.
 *
 * Action: `action_tag` names its meaning, e.g. POLICY_TAG_MPC_ESTIMATE "mpc-estimate wd,ws,ti"
 * (SAC-MPC: three normalised components, denormalised linearly onto [wd_deg_min, wd_deg_max],
 * [ws_mps_min, ws_mps_max], [ti_min, ti_max]: v = min + (a + 1)/2 (max - min), see
 * policy_denormalise_inflow) or POLICY_TAG_RL_DIRECT "rl-direct yaw-rate" (SAC-RL: one normalised
 * yaw rate per turbine, the controller applies Δγ = a·r_max·Δt). `yaw_limit_deg` is the limit the
 * policy was trained with (rl-policy uses it unless told otherwise).
 *
 * ============================================================================================
 * Two ways to get weights (both fill a policy_t; policy_act is the same code for both)
 * ============================================================================================
 * (1) Firmware: a C source with the weights as `static const float` arrays and a `static const
 *     policy_t`, defining `const policy_t *wakesteer_policy_builtin(void)`. Written by
 *     policy_write_c_source (CLI: `wakesteer-policy-tool to-c POLICY.bin policy_weights.c`, which is
 *     what the trainer's export runs). Configure with
 *         cmake -DWAKESTEER_POLICY_C=path/to/policy_weights.c ...
 *     and wakesteer_policy compiles it in (a relative path is taken from the directory cmake runs
 *     in); without the option wakesteer_policy_builtin() returns NULL. The target also carries the
 *     compile definition WAKESTEER_POLICY_HAS_BUILTIN (1 or 0) to its users.
 * (2) Development: the binary file below, loaded at start-up by policy_load_file into caller
 *     storage (policy_storage_t, about 1 MiB at the maxima: make it static).
 *
 * ============================================================================================
 * Binary file format, version 1 (all integers and floats little-endian; no padding, no alignment)
 * ============================================================================================
 *  offset size type       field
 *       0    8 char[8]    magic "WSPOLICY" (no NUL)
 *       8    4 u32        format_version = 1
 *      12    4 u32        obs_dim            1 .. 384
 *      16    4 u32        act_dim            1 .. 128
 *      20    4 u32        n_hidden           1 .. 3 (CleanRL: 2)
 *      24   12 u32[3]     hidden_dim         1 .. 256 for the first n_hidden entries, 0 for the rest
 *      36    4 u32        hidden_activation  1 = ReLU (CleanRL), 2 = tanh
 *      40    4 u32        obs_input          0 = normalised, 1 = raw (see above)
 *      44    4 u32        reserved           0
 *      48    8 f64        yaw_limit_deg      finite, 0 < limit <= 90
 *      56    8 f64        wd_deg_min         the SAC-MPC denormalisation ranges: finite, min <= max
 *      64    8 f64        wd_deg_max           (0, 0 where unused, e.g. for rl-direct)
 *      72    8 f64        ws_mps_min
 *      80    8 f64        ws_mps_max
 *      88    8 f64        ti_min
 *      96    8 f64        ti_max
 *     104   64 char[64]   action_tag   printable ASCII (0x20..0x7e), at most 63 characters,
 *     168   64 char[64]   obs_tag        NUL-padded: every byte after the text is 0
 *     232   64 char[64]   label        free text (trainer run id, git revision, step)
 *     296      f32[...]   payload, in this order (P floats in all):
 *                           obs_offset[obs_dim], obs_scale[obs_dim],
 *                           for l = 1 .. n_hidden + 1 (the last one the mean head):
 *                             weight_l[out_l][in_l] (row-major), bias_l[out_l],
 *                             in_1 = obs_dim, in_l = hidden_dim[l-2], out_l = hidden_dim[l-1],
 *                             out_{n_hidden+1} = act_dim,
 *                           action_scale[act_dim], action_bias[act_dim]
 *  296+4P    4 u32        CRC-32 (IEEE 802.3, reflected, as zlib.crc32 / binascii.crc32) of
 *                         bytes [0, 296 + 4P)
 *  file size = 300 + 4P exactly; every float finite.
 * The loader refuses, with one error line (no newline) naming the file: a file it cannot open,
 * wrong magic, another version, dims above the maxima or inconsistent (including unknown
 * activation / obs_input values and a non-zero reserved field), a truncated file, trailing bytes,
 * a checksum mismatch, NaN/Inf anywhere, bad metadata (limits, ranges, tags).
 *
 * A Python writer (CleanRL's Actor `actor`, numpy, struct, zlib), for the trainer issue:
 *   import struct, zlib, numpy as np
 *   def write_policy(path, actor, obs_offset, obs_scale, action_tag, obs_tag, label, obs_input,
 *                    yaw_limit_deg, wd=(0, 0), ws=(0, 0), ti=(0, 0)):
 *       layers = [actor.fc1, actor.fc2, actor.fc_mean]
 *       hidden = [l.out_features for l in layers[:-1]]
 *       obs_dim, act_dim = layers[0].in_features, layers[-1].out_features
 *       tag = lambda s: s.encode("ascii").ljust(64, b"\0")[:64]   # <= 63 characters
 *       head = b"WSPOLICY" + struct.pack("<10I", 1, obs_dim, act_dim, len(hidden),
 *                                        *(hidden + [0] * (3 - len(hidden))), 1, obs_input, 0)
 *       head += struct.pack("<7d", yaw_limit_deg, *wd, *ws, *ti)
 *       head += tag(action_tag) + tag(obs_tag) + tag(label)             # 296 bytes
 *       arrays = [obs_offset, obs_scale]
 *       for l in layers: arrays += [l.weight.detach().numpy(), l.bias.detach().numpy()]
 *       arrays += [actor.action_scale.numpy(), actor.action_bias.numpy()]
 *       body = head + b"".join(np.asarray(a, dtype="<f4").ravel().tobytes() for a in arrays)
 *       open(path, "wb").write(body + struct.pack("<I", zlib.crc32(body)))
 *
 * Maxima and storage: obs 384 (3 x 128 turbines), hidden 256 (1..3 layers), act 128.
 * policy_t is small (dims, metadata, pointers to the float arrays); a builtin policy points to its
 * exact-size const arrays, a loaded one into policy_storage_t.params. Do not copy a
 * policy_storage_t by value (its policy_t would point into the original); a policy_t may be copied.
 */
#ifndef WAKESTEER_POLICY_H
#define WAKESTEER_POLICY_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

#define POLICY_FORMAT_VERSION 1u
#define POLICY_MAX_OBS 384u
#define POLICY_MAX_HIDDEN 256u
#define POLICY_MAX_HIDDEN_LAYERS 3u
#define POLICY_MAX_ACT 128u
#define POLICY_TAG_LEN 64u
#define POLICY_HEADER_BYTES 296u
/* Floats of the largest network: offsets/scales, 384x256, 2 x 256x256, 256x128, biases, scale/bias. */
#define POLICY_MAX_PARAMS                                                                      \
  (2u * POLICY_MAX_OBS + (POLICY_MAX_OBS + 1u) * POLICY_MAX_HIDDEN +                           \
   (POLICY_MAX_HIDDEN_LAYERS - 1u) * (POLICY_MAX_HIDDEN + 1u) * POLICY_MAX_HIDDEN +            \
   (POLICY_MAX_HIDDEN + 1u) * POLICY_MAX_ACT + 2u * POLICY_MAX_ACT)
#define POLICY_MAX_FILE_BYTES (POLICY_HEADER_BYTES + 4u * POLICY_MAX_PARAMS + 4u)

#define POLICY_TAG_MPC_ESTIMATE "mpc-estimate wd,ws,ti"
/* SAC-MPC with a relative wind direction (issue 13): the first component, denormalised onto
 * [wd_deg_min, wd_deg_max] (e.g. -5 .. 5), is added to the farm's measured wind direction (the mean
 * over the turbines of the observation's wd; ControlCore) */
#define POLICY_TAG_MPC_ESTIMATE_DWD "mpc-estimate dwd,ws,ti"
/* SAC-MPC as a correction (issue 13): the three components, denormalised onto their ranges (e.g. dwd
 * -3 .. 3, dws -4 .. 4, dti -0.04 .. 0.04), are added to the controller's classical estimate from the
 * turbines' measurements (mpc-measured's, inflow_estimator.hpp; ControlCore) */
#define POLICY_TAG_MPC_CORRECTION "mpc-estimate dwd,dws,dti"
#define POLICY_TAG_RL_DIRECT "rl-direct yaw-rate"

/* Status codes: 0 is success, every error is negative. */
enum {
  POLICY_OK = 0,
  POLICY_ERR_ARG = -1,       /* NULL pointer, unusable policy descriptor, bad argument */
  POLICY_ERR_IO = -2,        /* cannot open / read / write */
  POLICY_ERR_MAGIC = -3,     /* not a WSPOLICY file */
  POLICY_ERR_VERSION = -4,   /* unsupported format version */
  POLICY_ERR_DIMS = -5,      /* dims above the maxima or inconsistent, unknown header value */
  POLICY_ERR_TRUNCATED = -6, /* file shorter than its header says */
  POLICY_ERR_TRAILING = -7,  /* bytes after the checksum */
  POLICY_ERR_CHECKSUM = -8,  /* CRC-32 mismatch */
  POLICY_ERR_VALUE = -9,     /* NaN/Inf weight, bad metadata or tag */
  POLICY_ERR_INPUT = -10,    /* non-finite observation: no action written */
  POLICY_ERR_NUMERIC = -11   /* the network produced a non-finite action: no action written */
};

enum { POLICY_ACT_RELU = 1, POLICY_ACT_TANH = 2 };       /* hidden_activation */
enum { POLICY_OBS_NORMALISED = 0, POLICY_OBS_RAW = 1 };  /* obs_input */
typedef enum {
  POLICY_KIND_UNKNOWN = 0,
  POLICY_KIND_MPC_ESTIMATE = 1, /* action_tag starts with "mpc-estimate" */
  POLICY_KIND_RL_DIRECT = 2     /* action_tag starts with "rl-direct" */
} policy_kind_t;

typedef struct policy {
  uint32_t obs_dim, act_dim, n_hidden;
  uint32_t hidden_dim[POLICY_MAX_HIDDEN_LAYERS]; /* 0 beyond n_hidden */
  uint32_t hidden_activation;                    /* POLICY_ACT_* */
  uint32_t obs_input;                            /* POLICY_OBS_* */
  const float *obs_offset, *obs_scale;           /* [obs_dim] each */
  /* Layer l = 0 .. n_hidden (the last one is the mean head): weight[l] is [out][in] row-major,
   * bias[l] is [out]; entries beyond n_hidden are NULL. */
  const float *weight[POLICY_MAX_HIDDEN_LAYERS + 1];
  const float *bias[POLICY_MAX_HIDDEN_LAYERS + 1];
  const float *action_scale, *action_bias; /* [act_dim] each */
  double yaw_limit_deg;
  double wd_deg_min, wd_deg_max, ws_mps_min, ws_mps_max, ti_min, ti_max;
  char action_tag[POLICY_TAG_LEN], obs_tag[POLICY_TAG_LEN], label[POLICY_TAG_LEN];
} policy_t;

/* Caller-provided storage for a loaded or generated policy: `policy` points into `params`. */
typedef struct policy_storage {
  policy_t policy;
  float params[POLICY_MAX_PARAMS];
} policy_storage_t;

/* ---- inference (no allocation, bounded time, reentrant) ---- */

/* action_out[act_dim] = the deterministic action for obs[obs_dim]. A non-finite observation gives
 * POLICY_ERR_INPUT, a non-finite result POLICY_ERR_NUMERIC; in both cases (and for POLICY_ERR_ARG)
 * action_out is not written, so the caller's safety layer falls back. Assumes a validated policy
 * (policy_validate, done by policy_load_file; call it once on wakesteer_policy_builtin()); checks
 * only the dims and pointers itself. */
int policy_act(const policy_t *policy, const float *obs, float *action_out);
/* The same with double in and out: obs converted to float (non-finite after conversion: refused),
 * the float action widened. Same result as policy_act on the converted observation. */
int policy_act_d(const policy_t *policy, const double *obs, double *action_out);

/* SAC-MPC: map the action's three components (wd, ws, ti), each clipped to [-1, 1], onto the
 * policy's ranges. POLICY_ERR_ARG unless act_dim == 3; POLICY_ERR_INPUT for a non-finite action. */
int policy_denormalise_inflow(const policy_t *policy, const float action[3], double *wd_deg,
                              double *ws_mps, double *ti);
policy_kind_t policy_action_kind(const policy_t *policy);

/* ---- descriptor checks ---- */

/* Shape of layer l (0 .. n_hidden; n_hidden is the mean head). POLICY_ERR_ARG for a bad l. */
int policy_layer_shape(const policy_t *policy, uint32_t layer, uint32_t *in_dim, uint32_t *out_dim);
/* Number of payload floats (P above); 0 when the dims are invalid. */
size_t policy_param_count(const policy_t *policy);
/* Everything the loader checks, on a descriptor (dims, pointers, every float finite, metadata,
 * tags). err (may be NULL) gets one line. */
int policy_validate(const policy_t *policy, char *err, size_t errlen);

/* ---- binary file ---- */

/* Load a version-1 file into caller storage; on failure storage->policy is zeroed (policy_act then
 * refuses it) and err gets one line naming the file. The only allocation is libc's FILE in fopen. */
int policy_load_file(const char *path, policy_storage_t *storage, char *err, size_t errlen);
/* Write a validated policy as a version-1 file (refuses an invalid one). */
int policy_save_file(const policy_t *policy, const char *path, char *err, size_t errlen);
/* CRC-32 of the policy's file bytes before the checksum: the checksum its file carries. An identity
 * for logging ("policy crc 0x..."): a builtin and the file it came from have the same one. */
uint32_t policy_checksum(const policy_t *policy);
/* zlib-compatible CRC-32: crc = policy_crc32(0, data, n), chainable. */
uint32_t policy_crc32(uint32_t crc, const void *data, size_t n);

/* ---- firmware C source ---- */

/* Write a validated policy as a C99 source file defining wakesteer_policy_builtin() (hex float
 * literals: exact). POLICY_ERR_VALUE for an invalid policy, POLICY_ERR_IO for a write error. */
int policy_write_c_source(const policy_t *policy, FILE *out);
/* The policy compiled in with -DWAKESTEER_POLICY_C=...; NULL when none is. */
const policy_t *wakesteer_policy_builtin(void);

/* ---- tests and tools ---- */

/* A seeded random network (torch's default Linear init U(-1/sqrt(in), 1/sqrt(in)) from splitmix64;
 * offsets in [-0.1, 0.1], scales in [0.75, 1.25], action scales in [0.5, 1.5] and biases in
 * [-0.25, 0.25] so that every array matters; tags "random", placeholder ranges). */
int policy_init_random(policy_storage_t *storage, uint32_t obs_dim, uint32_t n_hidden,
                       const uint32_t *hidden_dim, uint32_t act_dim, uint64_t seed, char *err,
                       size_t errlen);
const char *policy_status_name(int status);

#ifdef __cplusplus
}
#endif
#endif
