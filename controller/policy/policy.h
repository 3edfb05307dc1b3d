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
 *     policy_write_c_source (policy_emit.h; CLI: `wakesteer-policy-tool to-c POLICY.bin
 *     policy_weights.c`, which is what the trainer's export runs). Configure with
 *         cmake -DWAKESTEER_POLICY_C=path/to/policy_weights.c ...
 *     and wakesteer_policy compiles it in (a relative path is taken from the directory cmake runs
 *     in); without the option wakesteer_policy_builtin() returns NULL. The target also carries the
 *     compile definition WAKESTEER_POLICY_HAS_BUILTIN (1 or 0) to its users.
 * (2) Development: the binary WSPOLICY file (its format: policy_file.h), loaded at start-up by
 *     policy_load_file into caller storage (policy_storage_t, about 1 MiB at the maxima: make it
 *     static).
 *
 * ============================================================================================
 * Libraries (CMake targets, controller/policy/CMakeLists.txt) and their headers
 * ============================================================================================
 *   wakesteer_policy         this header: inference, the descriptor's checks, the builtin policy.
 *                            What the controller's core and a firmware build link; libm only.
 *   wakesteer_policy_file    policy_file.h: the binary file (load, save, checksum, CRC-32).
 *   wakesteer_policy_emit    policy_emit.h: the firmware C source for (1).
 *   wakesteer_policy_random  policy_random.h: seeded random networks for tests and benchmarks.
 * The three tool-side libraries depend on wakesteer_policy_inference (this header without the
 * builtin, so that a test can link its own builtin); nothing here depends on them.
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

#ifdef __cplusplus
extern "C" {
#endif

#define POLICY_MAX_OBS 384u
#define POLICY_MAX_HIDDEN 256u
#define POLICY_MAX_HIDDEN_LAYERS 3u
#define POLICY_MAX_ACT 128u
#define POLICY_TAG_LEN 64u
/* Floats of the largest network: offsets/scales, 384x256, 2 x 256x256, 256x128, biases, scale/bias. */
#define POLICY_MAX_PARAMS                                                           \
  (2u * POLICY_MAX_OBS + (POLICY_MAX_OBS + 1u) * POLICY_MAX_HIDDEN +                \
   (POLICY_MAX_HIDDEN_LAYERS - 1u) * (POLICY_MAX_HIDDEN + 1u) * POLICY_MAX_HIDDEN + \
   (POLICY_MAX_HIDDEN + 1u) * POLICY_MAX_ACT + 2u * POLICY_MAX_ACT)

#define POLICY_TAG_MPC_ESTIMATE "mpc-estimate wd,ws,ti"
/* SAC-MPC with a relative wind direction: the first component, denormalised onto
 * [wd_deg_min, wd_deg_max] (e.g. -5 .. 5), is added to the farm's measured wind direction (the mean
 * over the turbines of the observation's wd; ControlCore), so that the network need not map its
 * input to an absolute direction within a few tenths of a degree. */
#define POLICY_TAG_MPC_ESTIMATE_DWD "mpc-estimate dwd,ws,ti"
/* SAC-MPC as a correction: the three components, denormalised onto their ranges (e.g. dwd -3 .. 3,
 * dws -4 .. 4, dti -0.04 .. 0.04), are added to the controller's classical estimate from the
 * turbines' measurements (mpc-measured's, inflow_estimator.hpp; ControlCore): a zero action is
 * mpc-measured exactly, and the agent has only the estimator's bias to learn. */
#define POLICY_TAG_MPC_CORRECTION "mpc-estimate dwd,dws,dti"
#define POLICY_TAG_RL_DIRECT "rl-direct yaw-rate"

/* Status codes of every policy library (the file's among them): 0 is success, every error is negative. */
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

enum { POLICY_ACT_RELU = 1, POLICY_ACT_TANH = 2 };      /* hidden_activation */
enum { POLICY_OBS_NORMALISED = 0, POLICY_OBS_RAW = 1 }; /* obs_input */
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

/* Caller-provided storage for a loaded (policy_file.h) or generated (policy_random.h) policy:
 * `policy` points into `params`. */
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
int policy_denormalise_inflow(const policy_t *policy, const float action[3], double *wd_deg, double *ws_mps,
                              double *ti);
policy_kind_t policy_action_kind(const policy_t *policy);

/* ---- descriptor checks ---- */

/* Shape of layer l (0 .. n_hidden; n_hidden is the mean head). POLICY_ERR_ARG for a bad l. */
int policy_layer_shape(const policy_t *policy, uint32_t layer, uint32_t *in_dim, uint32_t *out_dim);
/* Number of payload floats (P in policy_file.h); 0 when the dims are invalid. */
size_t policy_param_count(const policy_t *policy);
/* Everything the loader checks, on a descriptor (dims, pointers, every float finite, metadata,
 * tags). err (may be NULL) gets one line. */
int policy_validate(const policy_t *policy, char *err, size_t errlen);
const char *policy_status_name(int status);

/* ---- the policy compiled in ---- */

/* The policy compiled in with -DWAKESTEER_POLICY_C=... ((1) above); NULL when none is. */
const policy_t *wakesteer_policy_builtin(void);

#ifdef __cplusplus
}
#endif
#endif
