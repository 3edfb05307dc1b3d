/* Message signatures of the LCM bus: HMAC-SHA-256 (libsodium), truncated to 128 bits.
 *
 * A signed message is the encoded LCM message followed by a 32-byte trailer:
 *   magic "WSG1" | sender id (u32, big-endian) | stamp (u64 microseconds, big-endian) | MAC (16 bytes)
 * The MAC covers the channel name (with its length first, so that no two channel/payload pairs
 * read alike), the encoded message and the trailer up to the MAC. The stamp is the sender's wall
 * clock, forced strictly increasing, so that a receiver takes a sender's messages only newer than
 * the last it took on that channel, and a sender it never heard from only if the stamp is not older
 * than the receiver itself (a recording of an earlier run is refused). Everything is fixed-size:
 * no call allocates, so the controller's loop may sign and verify. */
#ifndef WAKESTEER_SIGNING_H
#define WAKESTEER_SIGNING_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define WS_SIGN_KEY_BYTES 32
#define WS_SIGN_MAC_BYTES 16
#define WS_SIGN_TRAILER_BYTES 32
#define WS_SIGN_MAX_SENDERS 32
/* A new sender's first message may be this much older than the receiver's start: clocks of two
 * hosts differ a little, and a datagram sent just before the receiver's socket opened may still
 * come in. */
#define WS_SIGN_SLACK_US 1000000u

enum ws_sign_verdict {
  WS_SIGN_OK = 0,
  WS_SIGN_NO_SIGNATURE,   /* too short for a trailer, or no trailer's magic */
  WS_SIGN_BAD_MAC,        /* another key, or altered on the way */
  WS_SIGN_REPLAYED,       /* a stamp not newer than the last one taken from its sender on the channel */
  WS_SIGN_UNKNOWN_SENDER, /* a sender never heard from, older than this receiver (another run), or id 0 */
  WS_SIGN_N_VERDICTS
};

/* "ok", "no_signature", "bad_mac", "replayed", "unknown_sender" */
const char *ws_sign_verdict_name(int verdict);

/* The key, with HMAC's inner and outer state computed once (opaque: libsodium's state). */
typedef struct {
  uint64_t state_words[64];
} ws_sign_key_t;

/* Reads a key file: 32 bytes, a regular file owned by this user, readable by no one else (mode
 * 0600 or 0400), not all one byte value. 0 on success; else -1 and the reason in err. */
int ws_sign_key_load(const char *path, ws_sign_key_t *key, char *err, size_t err_len);
/* The key from its 32 bytes (tests, benches). 0 on success, -1 when libsodium cannot start. */
int ws_sign_key_from_bytes(const uint8_t bytes[WS_SIGN_KEY_BYTES], ws_sign_key_t *key);

typedef struct {
  ws_sign_key_t key;
  uint32_t sender_id;     /* random, never 0: a process's messages are one sender */
  uint64_t last_stamp_us; /* the last stamp sent */
} ws_signer_t;

/* A signer with a fresh random sender id. 0 on success, -1 when libsodium cannot start. */
int ws_signer_init(ws_signer_t *signer, const ws_sign_key_t *key);
/* Appends the trailer to the len encoded bytes in buf (capacity cap): the signed length, or 0 when
 * cap has no room for the trailer. */
size_t ws_sign(ws_signer_t *signer, const char *channel, uint8_t *buf, size_t len, size_t cap);

typedef struct {
  uint32_t sender_id;
  uint64_t last_stamp_us;
} ws_sign_sender_t;

/* One receiving channel's memory of its senders, and its counts per verdict. */
typedef struct {
  ws_sign_sender_t senders[WS_SIGN_MAX_SENDERS];
  int n_senders;
  uint64_t floor_us; /* a sender not yet heard from must be at least this new */
  uint64_t counts[WS_SIGN_N_VERDICTS];
} ws_sign_guard_t;

/* A guard for a receiver that starts listening at now_us (ws_sign_now_us()). */
void ws_sign_guard_init(ws_sign_guard_t *guard, uint64_t now_us);
/* The verdict on data (len bytes) received on channel, counted in the guard; on WS_SIGN_OK the
 * message's own length (without the trailer) is in *payload_len. */
int ws_verify(const ws_sign_key_t *key, ws_sign_guard_t *guard, const char *channel, const uint8_t *data, size_t len,
              size_t *payload_len);

/* The wall clock in microseconds (CLOCK_REALTIME): the stamps' clock. */
uint64_t ws_sign_now_us(void);

#ifdef __cplusplus
}
#endif

#endif /* WAKESTEER_SIGNING_H */
