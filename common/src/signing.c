/* The bus's message signatures (signing.h): libsodium's HMAC-SHA-256, nothing home-made. */
#include "wakesteer/signing.h"

#include <errno.h>
#include <fcntl.h>
#include <sodium.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* ws_sign_key_t holds libsodium's HMAC state (C99 has no static_assert: an array of size -1 fails). */
typedef char ws_sign_state_fits[sizeof(crypto_auth_hmacsha256_state) <= sizeof(ws_sign_key_t) ? 1 : -1];

static const uint8_t kMagic[4] = {'W', 'S', 'G', '1'};

const char *ws_sign_verdict_name(int verdict) {
  static const char *const names[WS_SIGN_N_VERDICTS] = {"ok", "no_signature", "bad_mac", "replayed", "unknown_sender"};
  return verdict >= 0 && verdict < WS_SIGN_N_VERDICTS ? names[verdict] : "unknown";
}

uint64_t ws_sign_now_us(void) {
  struct timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

static void put_be32(uint8_t *p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = (uint8_t)(v >> (24 - 8 * i));
}
static void put_be64(uint8_t *p, uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = (uint8_t)(v >> (56 - 8 * i));
}
static uint32_t get_be32(const uint8_t *p) {
  return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}
static uint64_t get_be64(const uint8_t *p) { return (uint64_t)get_be32(p) << 32 | get_be32(p + 4); }

int ws_sign_key_from_bytes(const uint8_t bytes[WS_SIGN_KEY_BYTES], ws_sign_key_t *key) {
  if (sodium_init() < 0) return -1;
  memset(key, 0, sizeof *key);
  crypto_auth_hmacsha256_init((crypto_auth_hmacsha256_state *)key->state_words, bytes, WS_SIGN_KEY_BYTES);
  return 0;
}

/* Why the opened key file is refused (NULL: it is fine); its bytes are read into bytes. */
static const char *refuse_key_file(int fd, uint8_t bytes[WS_SIGN_KEY_BYTES], char *detail, size_t detail_len) {
  struct stat st;
  if (fstat(fd, &st) != 0) return "cannot be examined";
  if (!S_ISREG(st.st_mode)) return "is not a regular file";
  if (st.st_uid != geteuid()) return "is not owned by this user";
  if (st.st_mode & 077) {
    snprintf(detail, detail_len, "has mode %04o: others may read it (chmod 600 it)", (unsigned)(st.st_mode & 07777));
    return detail;
  }
  if (st.st_size != WS_SIGN_KEY_BYTES) {
    snprintf(detail, detail_len, "holds %lld bytes, not %d (tools/wakesteer keygen FILE writes one)",
             (long long)st.st_size, WS_SIGN_KEY_BYTES);
    return detail;
  }
  if (read(fd, bytes, WS_SIGN_KEY_BYTES) != WS_SIGN_KEY_BYTES) return "cannot be read";
  int same = 1;
  for (int i = 1; i < WS_SIGN_KEY_BYTES; ++i) same &= bytes[i] == bytes[0];
  return same ? "is one byte value repeated, not a random key" : NULL;
}

int ws_sign_key_load(const char *path, ws_sign_key_t *key, char *err, size_t err_len) {
  uint8_t bytes[WS_SIGN_KEY_BYTES];
  char detail[160];
  const int fd = open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    snprintf(err, err_len, "key file %s: %s", path, strerror(errno));
    return -1;
  }
  const char *why = refuse_key_file(fd, bytes, detail, sizeof detail);
  close(fd);
  if (why) {
    snprintf(err, err_len, "key file %s %s", path, why);
    sodium_memzero(bytes, sizeof bytes);
    return -1;
  }
  const int rc = ws_sign_key_from_bytes(bytes, key);
  sodium_memzero(bytes, sizeof bytes);
  if (rc != 0) snprintf(err, err_len, "libsodium failed to start");
  return rc;
}

int ws_signer_init(ws_signer_t *signer, const ws_sign_key_t *key) {
  if (sodium_init() < 0) return -1;
  signer->key = *key;
  do signer->sender_id = randombytes_random();
  while (signer->sender_id == 0);
  signer->last_stamp_us = 0;
  return 0;
}

/* The 32-byte HMAC of channel and the len bytes at data, from the key's prepared state. */
static void mac_of(const ws_sign_key_t *key, const char *channel, const uint8_t *data, size_t len, uint8_t out[32]) {
  crypto_auth_hmacsha256_state st;
  memcpy(&st, key->state_words, sizeof st);
  const size_t channel_len = strlen(channel);
  uint8_t channel_len_be[4];
  put_be32(channel_len_be, (uint32_t)channel_len);
  crypto_auth_hmacsha256_update(&st, channel_len_be, 4);
  crypto_auth_hmacsha256_update(&st, (const unsigned char *)channel, channel_len);
  crypto_auth_hmacsha256_update(&st, data, len);
  crypto_auth_hmacsha256_final(&st, out);
  sodium_memzero(&st, sizeof st);
}

size_t ws_sign(ws_signer_t *signer, const char *channel, uint8_t *buf, size_t len, size_t cap) {
  if (cap < len || cap - len < WS_SIGN_TRAILER_BYTES) return 0;
  const uint64_t now_us = ws_sign_now_us();
  signer->last_stamp_us = now_us > signer->last_stamp_us ? now_us : signer->last_stamp_us + 1;
  uint8_t *t = buf + len;
  memcpy(t, kMagic, 4);
  put_be32(t + 4, signer->sender_id);
  put_be64(t + 8, signer->last_stamp_us);
  uint8_t mac[32];
  mac_of(&signer->key, channel, buf, len + 16, mac);
  memcpy(t + 16, mac, WS_SIGN_MAC_BYTES);
  return len + WS_SIGN_TRAILER_BYTES;
}

void ws_sign_guard_init(ws_sign_guard_t *guard, uint64_t now_us) {
  memset(guard, 0, sizeof *guard);
  guard->floor_us = now_us > WS_SIGN_SLACK_US ? now_us - WS_SIGN_SLACK_US : 0;
}

/* A sender heard from for the first time: remembered; a full table forgets its quietest sender and
 * raises the floor past that sender's last stamp, so none of its old messages is taken again. */
static void remember_sender(ws_sign_guard_t *g, uint32_t sender_id, uint64_t stamp_us) {
  int slot = g->n_senders;
  if (slot == WS_SIGN_MAX_SENDERS) {
    slot = 0;
    for (int i = 1; i < g->n_senders; ++i)
      if (g->senders[i].last_stamp_us < g->senders[slot].last_stamp_us) slot = i;
    if (g->senders[slot].last_stamp_us + 1 > g->floor_us) g->floor_us = g->senders[slot].last_stamp_us + 1;
  } else {
    ++g->n_senders;
  }
  g->senders[slot].sender_id = sender_id;
  g->senders[slot].last_stamp_us = stamp_us;
}

static int judge(const ws_sign_key_t *key, ws_sign_guard_t *g, const char *channel, const uint8_t *data, size_t len) {
  if (len < WS_SIGN_TRAILER_BYTES || memcmp(data + len - WS_SIGN_TRAILER_BYTES, kMagic, 4) != 0)
    return WS_SIGN_NO_SIGNATURE;
  uint8_t mac[32];
  mac_of(key, channel, data, len - WS_SIGN_MAC_BYTES, mac);
  if (sodium_memcmp(mac, data + len - WS_SIGN_MAC_BYTES, WS_SIGN_MAC_BYTES) != 0) return WS_SIGN_BAD_MAC;
  const uint8_t *t = data + len - WS_SIGN_TRAILER_BYTES;
  const uint32_t sender_id = get_be32(t + 4);
  const uint64_t stamp_us = get_be64(t + 8);
  if (sender_id == 0) return WS_SIGN_UNKNOWN_SENDER;
  for (int i = 0; i < g->n_senders; ++i) {
    if (g->senders[i].sender_id != sender_id) continue;
    if (stamp_us <= g->senders[i].last_stamp_us) return WS_SIGN_REPLAYED;
    g->senders[i].last_stamp_us = stamp_us;
    return WS_SIGN_OK;
  }
  if (stamp_us < g->floor_us) return WS_SIGN_UNKNOWN_SENDER;
  remember_sender(g, sender_id, stamp_us);
  return WS_SIGN_OK;
}

int ws_verify(const ws_sign_key_t *key, ws_sign_guard_t *guard, const char *channel, const uint8_t *data, size_t len,
              size_t *payload_len) {
  const int verdict = judge(key, guard, channel, data, len);
  ++guard->counts[verdict];
  if (verdict == WS_SIGN_OK) *payload_len = len - WS_SIGN_TRAILER_BYTES;
  return verdict;
}
