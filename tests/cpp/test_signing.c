/* common/include/wakesteer/signing.h: a signed message passes once and only once, on its own
 * channel, with its own key; a changed byte, another key, no trailer, a repeat, an older stamp and a
 * recording older than the receiver are each refused and counted under their verdict; 10^5 random
 * byte strings and bit flips never pass; the key file rules; and signing and verifying allocate
 * nothing. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "alloc_counter.h"
#include "test_check.h"
#include "wakesteer/signing.h"

static ws_sign_key_t key_of(uint8_t first) {
  uint8_t bytes[WS_SIGN_KEY_BYTES];
  for (int i = 0; i < WS_SIGN_KEY_BYTES; ++i) bytes[i] = (uint8_t)(first + 7 * i);
  ws_sign_key_t key;
  CHECK(ws_sign_key_from_bytes(bytes, &key) == 0);
  return key;
}

/* A 100-byte message signed on channel into buf: its signed length. */
static size_t signed_message(ws_signer_t *signer, const char *channel, uint8_t *buf, size_t cap) {
  for (int i = 0; i < 100; ++i) buf[i] = (uint8_t)i;
  return ws_sign(signer, channel, buf, 100, cap);
}

static void test_verdicts(void) {
  const ws_sign_key_t key = key_of(1), other = key_of(2);
  ws_signer_t signer, forger;
  CHECK(ws_signer_init(&signer, &key) == 0 && signer.sender_id != 0);
  CHECK(ws_signer_init(&forger, &other) == 0);
  ws_sign_guard_t guard;
  ws_sign_guard_init(&guard, ws_sign_now_us());
  uint8_t buf[256], copy[256];
  size_t payload = 0;
  const size_t n = signed_message(&signer, "WAKESTEER_MEAS", buf, sizeof buf);
  CHECK(n == 100 + WS_SIGN_TRAILER_BYTES);
  CHECK(signed_message(&signer, "X", buf, 120) == 0); /* no room for the trailer */
  signed_message(&signer, "WAKESTEER_MEAS", buf, sizeof buf);
  memcpy(copy, buf, n);
  CHECK(ws_verify(&key, &guard, "WAKESTEER_YAW_CMD", buf, n, &payload) == WS_SIGN_BAD_MAC); /* another channel */
  CHECK(ws_verify(&key, &guard, "WAKESTEER_MEAS", buf, n, &payload) == WS_SIGN_OK && payload == 100);
  CHECK(ws_verify(&key, &guard, "WAKESTEER_MEAS", copy, n, &payload) == WS_SIGN_REPLAYED);
  const size_t m = signed_message(&signer, "WAKESTEER_MEAS", buf, sizeof buf);
  buf[17] ^= 1;
  CHECK(ws_verify(&key, &guard, "WAKESTEER_MEAS", buf, m, &payload) == WS_SIGN_BAD_MAC);
  buf[17] ^= 1;
  CHECK(ws_verify(&key, &guard, "WAKESTEER_MEAS", buf, m, &payload) == WS_SIGN_OK);
  const size_t f = signed_message(&forger, "WAKESTEER_MEAS", buf, sizeof buf);
  CHECK(ws_verify(&key, &guard, "WAKESTEER_MEAS", buf, f, &payload) == WS_SIGN_BAD_MAC);
  CHECK(ws_verify(&key, &guard, "WAKESTEER_MEAS", buf, 100, &payload) == WS_SIGN_NO_SIGNATURE);
  CHECK(ws_verify(&key, &guard, "WAKESTEER_MEAS", buf, 5, &payload) == WS_SIGN_NO_SIGNATURE);
  CHECK(guard.counts[WS_SIGN_OK] == 2 && guard.counts[WS_SIGN_REPLAYED] == 1 && guard.counts[WS_SIGN_BAD_MAC] == 3 &&
        guard.counts[WS_SIGN_NO_SIGNATURE] == 2);
  CHECK(strcmp(ws_sign_verdict_name(WS_SIGN_UNKNOWN_SENDER), "unknown_sender") == 0);
}

/* A message recorded before the receiver started (another run's, same key) is refused; one made
 * after it is taken, however many senders came and went before. */
static void test_recordings_and_many_senders(void) {
  const ws_sign_key_t key = key_of(3);
  ws_signer_t old;
  ws_signer_init(&old, &key);
  uint8_t buf[256];
  size_t payload = 0;
  const size_t n = signed_message(&old, "C", buf, sizeof buf);
  ws_sign_guard_t guard;
  ws_sign_guard_init(&guard, ws_sign_now_us() + 2 * WS_SIGN_SLACK_US); /* a receiver started 2 s later */
  CHECK(ws_verify(&key, &guard, "C", buf, n, &payload) == WS_SIGN_UNKNOWN_SENDER);
  ws_sign_guard_init(&guard, ws_sign_now_us());
  uint8_t first_of[3 * WS_SIGN_MAX_SENDERS][256];
  size_t first_len[3 * WS_SIGN_MAX_SENDERS];
  for (int s = 0; s < 3 * WS_SIGN_MAX_SENDERS; ++s) {
    ws_signer_t signer;
    ws_signer_init(&signer, &key);
    first_len[s] = signed_message(&signer, "C", first_of[s], sizeof first_of[s]);
    CHECK(ws_verify(&key, &guard, "C", first_of[s], first_len[s], &payload) == WS_SIGN_OK);
  }
  int taken_again = 0;
  for (int s = 0; s < 3 * WS_SIGN_MAX_SENDERS; ++s)
    taken_again += ws_verify(&key, &guard, "C", first_of[s], first_len[s], &payload) == WS_SIGN_OK;
  CHECK(taken_again == 0); /* forgotten senders' old messages stay refused */
}

/* 10^5 random byte strings and single-bit flips of a signed message: none passes. */
static void test_garbage_never_passes(void) {
  const ws_sign_key_t key = key_of(5);
  ws_signer_t signer;
  ws_signer_init(&signer, &key);
  ws_sign_guard_t guard;
  ws_sign_guard_init(&guard, ws_sign_now_us());
  uint8_t good[256], buf[256];
  const size_t n = signed_message(&signer, "C", good, sizeof good);
  uint32_t state = 12345u;
  size_t payload = 0;
  int passed = 0;
  for (int i = 0; i < 100000; ++i) {
    state = state * 1664525u + 1013904223u; /* a plain LCG: reproducible inputs */
    size_t len;
    if (i % 2) {
      len = state % sizeof buf;
      for (size_t k = 0; k < len; ++k) buf[k] = (uint8_t)((state >> (k % 24)) ^ (uint32_t)(k * 131u));
    } else {
      memcpy(buf, good, n);
      len = n;
      buf[(state >> 8) % n] ^= (uint8_t)(1u << (state % 8));
    }
    passed += ws_verify(&key, &guard, "C", buf, len, &payload) == WS_SIGN_OK;
  }
  CHECK(passed == 0);
  CHECK(guard.counts[WS_SIGN_OK] == 0);
}

static void test_no_allocation(void) {
  const ws_sign_key_t key = key_of(4);
  ws_signer_t signer;
  ws_signer_init(&signer, &key);
  ws_sign_guard_t guard;
  ws_sign_guard_init(&guard, ws_sign_now_us());
  uint8_t buf[256];
  size_t payload = 0;
  g_counting = 1;
  for (int i = 0; i < 1000; ++i) {
    const size_t n = signed_message(&signer, "C", buf, sizeof buf);
    ws_verify(&key, &guard, "C", buf, n, &payload);
  }
  g_counting = 0;
  CHECK(g_allocations == 0);
  CHECK(guard.counts[WS_SIGN_OK] == 1000);
}

static void write_file(const char *path, const void *bytes, size_t n, mode_t mode) {
  FILE *f = fopen(path, "wb");
  CHECK(f != NULL);
  if (!f) return;
  fwrite(bytes, 1, n, f);
  fclose(f);
  chmod(path, mode);
}

static int refused_because(const char *path, const char *words) {
  ws_sign_key_t key;
  char err[512] = "";
  const int rc = ws_sign_key_load(path, &key, err, sizeof err);
  if (rc == 0 || !strstr(err, words)) fprintf(stderr, "key %s: rc %d, '%s' (wanted '%s')\n", path, rc, err, words);
  return rc != 0 && strstr(err, words) != NULL;
}

static void test_key_files(void) {
  char dir[] = "/tmp/wakesteer-signing-XXXXXX", path[128];
  CHECK(mkdtemp(dir) != NULL);
  uint8_t bytes[40];
  for (int i = 0; i < 40; ++i) bytes[i] = (uint8_t)(31 * i + 5);
  snprintf(path, sizeof path, "%s/key", dir);
  write_file(path, bytes, 32, 0600);
  ws_sign_key_t key;
  char err[512];
  CHECK(ws_sign_key_load(path, &key, err, sizeof err) == 0);
  chmod(path, 0644);
  CHECK(refused_because(path, "mode 0644"));
  write_file(path, bytes, 40, 0600);
  CHECK(refused_because(path, "holds 40 bytes"));
  memset(bytes, 0, sizeof bytes);
  write_file(path, bytes, 32, 0600);
  CHECK(refused_because(path, "not a random key"));
  unlink(path);
  CHECK(refused_because(path, "No such file"));
  CHECK(refused_because(dir, "not a regular file"));
  rmdir(dir);
}

int main(void) {
  test_verdicts();
  test_recordings_and_many_senders();
  test_garbage_never_passes();
  test_no_allocation();
  test_key_files();
  return TEST_RESULT();
}
