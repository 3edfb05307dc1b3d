/* WakeSteer C policy: the binary file, version 1 (policy_file.h) — reading, writing, its checksum. */
#include "policy_file.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "policy_internal.h"

static const char k_magic[8] = {'W', 'S', 'P', 'O', 'L', 'I', 'C', 'Y'};

/* ------------------------------------------------------------------ CRC-32 and byte order */

uint32_t policy_crc32(uint32_t crc, const void *data, size_t n) {
  static const uint32_t nibble[16] = {0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u,
                                      0x4DB26158u, 0x5005713Cu, 0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu,
                                      0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu};
  const unsigned char *b = (const unsigned char *)data;
  size_t i;
  crc = ~crc;
  for (i = 0; i < n; ++i) {
    crc ^= b[i];
    crc = (crc >> 4) ^ nibble[crc & 15u];
    crc = (crc >> 4) ^ nibble[crc & 15u];
  }
  return ~crc;
}

static void put_u32(unsigned char *b, uint32_t v) {
  b[0] = (unsigned char)(v & 0xffu);
  b[1] = (unsigned char)((v >> 8) & 0xffu);
  b[2] = (unsigned char)((v >> 16) & 0xffu);
  b[3] = (unsigned char)((v >> 24) & 0xffu);
}
static uint32_t get_u32(const unsigned char *b) {
  return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}
static void put_f64(unsigned char *b, double d) {
  uint64_t u;
  int k;
  memcpy(&u, &d, 8);
  for (k = 0; k < 8; ++k) b[k] = (unsigned char)((u >> (8 * k)) & 0xffu);
}
static double get_f64(const unsigned char *b) {
  uint64_t u = 0;
  double d;
  int k;
  for (k = 7; k >= 0; --k) u = (u << 8) | b[k];
  memcpy(&d, &u, 8);
  return d;
}
static void put_f32(unsigned char *b, float f) {
  uint32_t u;
  memcpy(&u, &f, 4);
  put_u32(b, u);
}
static float get_f32(const unsigned char *b) {
  const uint32_t u = get_u32(b);
  float f;
  memcpy(&f, &u, 4);
  return f;
}

/* ------------------------------------------------------------------ serialisation */

static void encode_header(const policy_t *p, unsigned char *h) {
  uint32_t l;
  memset(h, 0, POLICY_HEADER_BYTES);
  memcpy(h, k_magic, 8);
  put_u32(h + 8, POLICY_FORMAT_VERSION);
  put_u32(h + 12, p->obs_dim);
  put_u32(h + 16, p->act_dim);
  put_u32(h + 20, p->n_hidden);
  for (l = 0; l < POLICY_MAX_HIDDEN_LAYERS; ++l) put_u32(h + 24 + 4 * l, p->hidden_dim[l]);
  put_u32(h + 36, p->hidden_activation);
  put_u32(h + 40, p->obs_input);
  put_u32(h + 44, 0);
  put_f64(h + 48, p->yaw_limit_deg);
  put_f64(h + 56, p->wd_deg_min);
  put_f64(h + 64, p->wd_deg_max);
  put_f64(h + 72, p->ws_mps_min);
  put_f64(h + 80, p->ws_mps_max);
  put_f64(h + 88, p->ti_min);
  put_f64(h + 96, p->ti_max);
  memcpy(h + 104, p->action_tag, POLICY_TAG_LEN);
  memcpy(h + 168, p->obs_tag, POLICY_TAG_LEN);
  memcpy(h + 232, p->label, POLICY_TAG_LEN);
}

typedef struct {
  FILE *f; /* NULL: checksum only */
  uint32_t crc;
  int failed;
} sink_t;

static void sink_write(sink_t *s, const unsigned char *b, size_t n) {
  s->crc = policy_crc32(s->crc, b, n);
  if (s->f && !s->failed && fwrite(b, 1, n, s->f) != n) s->failed = 1;
}

/* Header and payload (everything the checksum covers) of a validated policy. */
static void serialise(const policy_t *p, sink_t *s) {
  unsigned char buf[1024];
  const float *ptr[WSP_MAX_SEGMENTS];
  size_t count[WSP_MAX_SEGMENTS], n, seg, i, fill = 0;
  encode_header(p, buf);
  sink_write(s, buf, POLICY_HEADER_BYTES);
  n = wsp_segments(p, ptr, count);
  for (seg = 0; seg < n; ++seg)
    for (i = 0; i < count[seg]; ++i) {
      put_f32(buf + fill, ptr[seg][i]);
      fill += 4;
      if (fill == sizeof buf) sink_write(s, buf, fill), fill = 0;
    }
  if (fill) sink_write(s, buf, fill);
}

uint32_t policy_checksum(const policy_t *p) {
  sink_t s = {NULL, 0u, 0};
  if (!p || wsp_check_policy(p, NULL, 0) != POLICY_OK) return 0;
  serialise(p, &s);
  return s.crc;
}

int policy_save_file(const policy_t *p, const char *path, char *err, size_t errlen) {
  char msg[WSP_MSG_LEN];
  unsigned char tail[4];
  sink_t s = {NULL, 0u, 0};
  int rc;
  if (!p || !path) {
    wsp_put_msg(err, errlen, "policy save: NULL argument");
    return POLICY_ERR_ARG;
  }
  rc = wsp_check_policy(p, msg, sizeof msg);
  if (rc != POLICY_OK) {
    wsp_put_msg(err, errlen, "policy save '%s': invalid policy: %s", path, msg);
    return rc;
  }
  s.f = fopen(path, "wb");
  if (!s.f) {
    wsp_put_msg(err, errlen, "policy save '%s': cannot open for writing: %s", path, strerror(errno));
    return POLICY_ERR_IO;
  }
  serialise(p, &s);
  put_u32(tail, s.crc);
  if (!s.failed && fwrite(tail, 1, 4, s.f) != 4) s.failed = 1;
  if (fclose(s.f) != 0) s.failed = 1;
  if (s.failed) {
    wsp_put_msg(err, errlen, "policy save '%s': write error", path);
    return POLICY_ERR_IO;
  }
  wsp_put_msg(err, errlen, "%s", "");
  return POLICY_OK;
}

/* ------------------------------------------------------------------ loading */

static void decode_header(const unsigned char *h, policy_t *p) {
  uint32_t l;
  memset(p, 0, sizeof *p);
  p->obs_dim = get_u32(h + 12);
  p->act_dim = get_u32(h + 16);
  p->n_hidden = get_u32(h + 20);
  for (l = 0; l < POLICY_MAX_HIDDEN_LAYERS; ++l) p->hidden_dim[l] = get_u32(h + 24 + 4 * l);
  p->hidden_activation = get_u32(h + 36);
  p->obs_input = get_u32(h + 40);
  p->yaw_limit_deg = get_f64(h + 48);
  p->wd_deg_min = get_f64(h + 56);
  p->wd_deg_max = get_f64(h + 64);
  p->ws_mps_min = get_f64(h + 72);
  p->ws_mps_max = get_f64(h + 80);
  p->ti_min = get_f64(h + 88);
  p->ti_max = get_f64(h + 96);
  memcpy(p->action_tag, h + 104, POLICY_TAG_LEN);
  memcpy(p->obs_tag, h + 168, POLICY_TAG_LEN);
  memcpy(p->label, h + 232, POLICY_TAG_LEN);
}

/* Reads up to n bytes; returns how many (short only at end of file or on error). */
static size_t read_bytes(FILE *f, unsigned char *b, size_t n) { return fread(b, 1, n, f); }

static int load(FILE *f, policy_storage_t *st, char *msg, size_t len) {
  unsigned char head[POLICY_HEADER_BYTES], buf[4096];
  policy_t p;
  size_t got, nparams, expected, done = 0;
  uint32_t crc, stored, version;
  int rc;

  got = read_bytes(f, head, POLICY_HEADER_BYTES);
  if (ferror(f)) return wsp_put_msg(msg, len, "read error"), POLICY_ERR_IO;
  if (got == 0) return wsp_put_msg(msg, len, "empty file (0 bytes)"), POLICY_ERR_TRUNCATED;
  if (memcmp(head, k_magic, got < 8 ? got : 8) != 0)
    return wsp_put_msg(msg, len, "not a WakeSteer policy file (magic is not \"WSPOLICY\")"), POLICY_ERR_MAGIC;
  if (got >= 12) {
    version = get_u32(head + 8);
    if (version != POLICY_FORMAT_VERSION)
      return wsp_put_msg(msg, len, "unsupported format version %lu (this build reads version %u)",
                         (unsigned long)version, POLICY_FORMAT_VERSION),
             POLICY_ERR_VERSION;
  }
  if (got < POLICY_HEADER_BYTES)
    return wsp_put_msg(msg, len, "truncated: %lu bytes, shorter than the %u-byte header", (unsigned long)got,
                       POLICY_HEADER_BYTES),
           POLICY_ERR_TRUNCATED;
  decode_header(head, &p);
  if (!wsp_check_dims(&p, msg, len)) return POLICY_ERR_DIMS;
  if (get_u32(head + 44) != 0)
    return wsp_put_msg(msg, len, "reserved header field (offset 44) is %lu, must be 0",
                       (unsigned long)get_u32(head + 44)),
           POLICY_ERR_DIMS;

  wsp_layout(&p, st->params);
  nparams = policy_param_count(&p);
  expected = POLICY_HEADER_BYTES + 4 * nparams + 4;
  crc = policy_crc32(0, head, POLICY_HEADER_BYTES);
  while (done < nparams) {
    const size_t want = (nparams - done) * 4 < sizeof buf ? (nparams - done) * 4 : sizeof buf;
    size_t i;
    got = read_bytes(f, buf, want);
    crc = policy_crc32(crc, buf, got);
    for (i = 0; i + 4 <= got; i += 4) st->params[done++] = get_f32(buf + i);
    if (got < want) {
      if (ferror(f)) return wsp_put_msg(msg, len, "read error"), POLICY_ERR_IO;
      return wsp_put_msg(msg, len, "truncated: %lu bytes, its header describes %lu",
                         (unsigned long)(POLICY_HEADER_BYTES + 4 * done + got % 4), (unsigned long)expected),
             POLICY_ERR_TRUNCATED;
    }
  }
  got = read_bytes(f, buf, 4);
  if (got < 4) {
    if (ferror(f)) return wsp_put_msg(msg, len, "read error"), POLICY_ERR_IO;
    return wsp_put_msg(msg, len, "truncated: %lu bytes, its header describes %lu", (unsigned long)(expected - 4 + got),
                       (unsigned long)expected),
           POLICY_ERR_TRUNCATED;
  }
  stored = get_u32(buf);
  if (fgetc(f) != EOF) {
    long size = -1;
    if (fseek(f, 0, SEEK_END) == 0) size = ftell(f);
    if (size > 0)
      wsp_put_msg(msg, len, "trailing bytes: %ld bytes, its header describes %lu", size, (unsigned long)expected);
    else
      wsp_put_msg(msg, len, "trailing bytes after the checksum (its header describes %lu bytes)",
                  (unsigned long)expected);
    return POLICY_ERR_TRAILING;
  }
  if (stored != crc)
    return wsp_put_msg(msg, len, "checksum mismatch (file says 0x%08lx, contents give 0x%08lx)", (unsigned long)stored,
                       (unsigned long)crc),
           POLICY_ERR_CHECKSUM;
  rc = wsp_check_policy(&p, msg, len);
  if (rc != POLICY_OK) return rc;
  st->policy = p;
  return POLICY_OK;
}

int policy_load_file(const char *path, policy_storage_t *storage, char *err, size_t errlen) {
  char msg[WSP_MSG_LEN];
  FILE *f;
  int rc;
  if (!storage || !path) {
    if (storage) memset(&storage->policy, 0, sizeof storage->policy);
    wsp_put_msg(err, errlen, "policy file: NULL argument");
    return POLICY_ERR_ARG;
  }
  memset(&storage->policy, 0, sizeof storage->policy);
  f = fopen(path, "rb");
  if (!f) {
    wsp_put_msg(err, errlen, "policy file '%s': cannot open: %s", path, strerror(errno));
    return POLICY_ERR_IO;
  }
  msg[0] = '\0';
  rc = load(f, storage, msg, sizeof msg);
  fclose(f);
  if (rc != POLICY_OK) {
    memset(&storage->policy, 0, sizeof storage->policy);
    wsp_put_msg(err, errlen, "policy file '%s': %s", path, msg);
  } else {
    wsp_put_msg(err, errlen, "%s", "");
  }
  return rc;
}
