/* WakeSteer C policy: the binary WSPOLICY file — what the trainer's export writes and the
 * controller's --policy FILE loads (policy.h, "Two ways to get weights", (2)). Library
 * wakesteer_policy_file; libc only (stdio for the file). The network and policy_t: policy.h.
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
 * A Python writer (CleanRL's Actor `actor`, numpy, struct, zlib) (python/wakesteer/rl/export.py writes it so):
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
 */
#ifndef WAKESTEER_POLICY_FILE_H
#define WAKESTEER_POLICY_FILE_H

#include <stddef.h>
#include <stdint.h>

#include "policy.h"

#ifdef __cplusplus
extern "C" {
#endif

#define POLICY_FORMAT_VERSION 1u
#define POLICY_HEADER_BYTES 296u
#define POLICY_MAX_FILE_BYTES (POLICY_HEADER_BYTES + 4u * POLICY_MAX_PARAMS + 4u)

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

#ifdef __cplusplus
}
#endif
#endif
