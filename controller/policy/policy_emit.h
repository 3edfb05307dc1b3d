/* WakeSteer C policy: the firmware C source — a policy's weights as C99 that a firmware build
 * compiles in (policy.h, "Two ways to get weights", (1)). Library wakesteer_policy_emit; what
 * `wakesteer-policy-tool to-c` runs. */
#ifndef WAKESTEER_POLICY_EMIT_H
#define WAKESTEER_POLICY_EMIT_H

#include <stdio.h>

#include "policy.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Write a validated policy as a C99 source file defining wakesteer_policy_builtin() (hex float
 * literals: exact; its header comment carries policy_checksum, policy_file.h). POLICY_ERR_VALUE for
 * an invalid policy, POLICY_ERR_IO for a write error. */
int policy_write_c_source(const policy_t *policy, FILE *out);

#ifdef __cplusplus
}
#endif
#endif
