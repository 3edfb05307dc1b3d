/* WakeSteer C policy: what its units share and its users do not see (the descriptor's shapes, the
 * payload's segments, the checks). Not installed, not for callers: policy.h and the tool-side
 * headers (policy_file.h, policy_emit.h, policy_random.h) are the API. Defined in policy.c. */
#ifndef WAKESTEER_POLICY_INTERNAL_H
#define WAKESTEER_POLICY_INTERNAL_H

#include <float.h>
#include <stddef.h>
#include <stdint.h>

#include "policy.h"

/* The arithmetic (policy.h) and the file format (policy_file.h) assume IEEE-754 binary32/binary64. */
#if FLT_RADIX != 2 || FLT_MANT_DIG != 24 || FLT_MAX_EXP != 128
#error "controller/policy needs IEEE-754 binary32 float"
#endif
#if DBL_MANT_DIG != 53
#error "controller/policy needs IEEE-754 binary64 double"
#endif
typedef char policy_float_is_4_bytes[sizeof(float) == 4 ? 1 : -1];
typedef char policy_double_is_8_bytes[sizeof(double) == 8 ? 1 : -1];

#ifdef __cplusplus
extern "C" {
#endif

/* Payload arrays of the largest network (offset, scale, weight and bias per layer, action scale and
 * bias); the length of one diagnostic line. */
enum { WSP_MAX_SEGMENTS = 2 + 2 * (POLICY_MAX_HIDDEN_LAYERS + 1) + 2, WSP_MSG_LEN = 256 };

#if defined(__GNUC__)
#define POLICY_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define POLICY_PRINTF(f, a)
#endif

/* snprintf into msg[len]; nothing when msg is NULL or len 0 (the checks' callers may want no text). */
void wsp_put_msg(char *msg, size_t len, const char *fmt, ...) POLICY_PRINTF(3, 4);

/* Layer l's input and output widths (l = 0 .. n_hidden; n_hidden is the mean head). */
uint32_t wsp_layer_in(const policy_t *p, uint32_t l);
uint32_t wsp_layer_out(const policy_t *p, uint32_t l);
/* 1 when the dims are within the maxima and consistent; else 0 and msg says what is wrong. */
int wsp_check_dims(const policy_t *p, char *msg, size_t len);
/* The payload arrays in file order (ptr[s], count[s] floats); returns how many, 0 for bad dims. */
size_t wsp_segments(const policy_t *p, const float **ptr, size_t *count);
/* Point the descriptor's arrays into params (file order; p's dims must be valid). */
void wsp_layout(policy_t *p, float *params);
/* Everything policy_validate checks; a POLICY_* code, msg says what is wrong (without a prefix). */
int wsp_check_policy(const policy_t *p, char *msg, size_t len);

#ifdef __cplusplus
}
#endif
#endif
