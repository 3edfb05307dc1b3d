/* WakeSteer C policy: seeded random networks, for tests, benchmarks and the fuzz target (never a
 * shipped policy: its tags are "random"). Library wakesteer_policy_random. */
#ifndef WAKESTEER_POLICY_RANDOM_H
#define WAKESTEER_POLICY_RANDOM_H

#include <stddef.h>
#include <stdint.h>

#include "policy.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A seeded random network (torch's default Linear init U(-1/sqrt(in), 1/sqrt(in)) from splitmix64;
 * offsets in [-0.1, 0.1], scales in [0.75, 1.25], action scales in [0.5, 1.5] and biases in
 * [-0.25, 0.25] so that every array matters; tags "random", placeholder ranges) in caller storage. */
int policy_init_random(policy_storage_t *storage, uint32_t obs_dim, uint32_t n_hidden, const uint32_t *hidden_dim,
                       uint32_t act_dim, uint64_t seed, char *err, size_t errlen);

#ifdef __cplusplus
}
#endif
#endif
