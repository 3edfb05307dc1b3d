/* The C policy (controller/policy): exact arithmetic on a hand-computed network, agreement with a
 * double-precision reference on random networks, the binary file's round trip and every refusal,
 * the C-source (builtin) path bit-identical to the file path, non-finite inputs refused, and no
 * allocation in inference (the C allocator is interposed and counted; not under sanitizers, which
 * bring allocators of their own).
 *
 * Built twice (tests/controller/policy.cmake): test_policy against wakesteer_policy, and
 * test_policy_builtin against a library with generated weights compiled in, with
 * TEST_POLICY_BUILTIN_BIN / TEST_POLICY_BUILTIN_C naming the binary file and the C source the
 * build made from it. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "policy.h"
#include "policy_emit.h"
#include "policy_file.h"
#include "policy_random.h"
#include "test_check.h"

#ifndef TEST_POLICY_TMP_PREFIX
#define TEST_POLICY_TMP_PREFIX "test_policy_tmp_"
#endif

#if defined(__SANITIZE_ADDRESS__) || defined(WAKESTEER_TEST_NO_ALLOC_COUNT)
#define COUNT_ALLOCATIONS 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(memory_sanitizer)
#define COUNT_ALLOCATIONS 0
#endif
#endif
#ifndef COUNT_ALLOCATIONS
#define COUNT_ALLOCATIONS 1
#endif

/* ------------------------------------------------------------------ allocator interposition */
#if COUNT_ALLOCATIONS
#include "alloc_counter.h"
#endif

/* ------------------------------------------------------------------ helpers */

static policy_storage_t g_a, g_b, g_c;
static unsigned char g_file[POLICY_MAX_FILE_BYTES + 64];
static unsigned char g_work[POLICY_MAX_FILE_BYTES + 64];

static uint64_t g_rng = 0x243F6A8885A308D3ull;
static float rand_pm1(void) {
  g_rng = g_rng * 6364136223846793005ull + 1442695040888963407ull;
  return (float)((double)(g_rng >> 40) / 8388608.0 - 1.0);
}

/* A scratch file name in the working directory; the last 8 results stay valid. */
static const char *tmp_path(const char *name) {
  static char buf[8][256];
  static unsigned next = 0;
  char *b = buf[next++ % 8];
  snprintf(b, sizeof buf[0], "%s%s", TEST_POLICY_TMP_PREFIX, name);
  return b;
}

static size_t read_file(const char *path, unsigned char *buf, size_t cap) {
  FILE *f = fopen(path, "rb");
  size_t n;
  if (!f) return 0;
  n = fread(buf, 1, cap, f);
  fclose(f);
  return n;
}

static void write_file(const char *path, const unsigned char *buf, size_t n) {
  FILE *f = fopen(path, "wb");
  CHECK(f != NULL);
  if (!f) return;
  CHECK(fwrite(buf, 1, n, f) == n);
  fclose(f);
}

/* Two files with the same bytes (any size). */
static int same_file(const char *x, const char *y) {
  FILE *f = fopen(x, "rb"), *g = fopen(y, "rb");
  int same = f != NULL && g != NULL, a = 0, b = 0;
  while (same && a != EOF) {
    a = fgetc(f), b = fgetc(g);
    same = a == b;
  }
  if (f) fclose(f);
  if (g) fclose(g);
  return same;
}

static void put_le32(unsigned char *b, uint32_t v) {
  b[0] = (unsigned char)(v & 0xffu);
  b[1] = (unsigned char)((v >> 8) & 0xffu);
  b[2] = (unsigned char)((v >> 16) & 0xffu);
  b[3] = (unsigned char)((v >> 24) & 0xffu);
}
static uint32_t get_le32(const unsigned char *b) {
  return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}
static void put_le_f32(unsigned char *b, float f) {
  uint32_t u;
  memcpy(&u, &f, 4);
  put_le32(b, u);
}
static void put_le_f64(unsigned char *b, double d) {
  uint64_t u;
  int k;
  memcpy(&u, &d, 8);
  for (k = 0; k < 8; ++k) b[k] = (unsigned char)((u >> (8 * k)) & 0xffu);
}
static void fix_crc(unsigned char *buf, size_t n) { put_le32(buf + n - 4, policy_crc32(0, buf, n - 4)); }

static int bits_equal(const float *a, const float *b, size_t n) { return memcmp(a, b, n * sizeof(float)) == 0; }

/* Every descriptor field and every float of two policies, bit for bit. */
static int same_policy(const policy_t *x, const policy_t *y) {
  uint32_t l, in, out;
  int ok = x->obs_dim == y->obs_dim && x->act_dim == y->act_dim && x->n_hidden == y->n_hidden &&
           memcmp(x->hidden_dim, y->hidden_dim, sizeof x->hidden_dim) == 0 &&
           x->hidden_activation == y->hidden_activation && x->obs_input == y->obs_input &&
           memcmp(&x->yaw_limit_deg, &y->yaw_limit_deg, sizeof(double)) == 0 && x->wd_deg_min == y->wd_deg_min &&
           x->wd_deg_max == y->wd_deg_max && x->ws_mps_min == y->ws_mps_min && x->ws_mps_max == y->ws_mps_max &&
           x->ti_min == y->ti_min && x->ti_max == y->ti_max &&
           memcmp(x->action_tag, y->action_tag, POLICY_TAG_LEN) == 0 &&
           memcmp(x->obs_tag, y->obs_tag, POLICY_TAG_LEN) == 0 && memcmp(x->label, y->label, POLICY_TAG_LEN) == 0;
  if (!ok) return 0;
  ok = bits_equal(x->obs_offset, y->obs_offset, x->obs_dim) && bits_equal(x->obs_scale, y->obs_scale, x->obs_dim) &&
       bits_equal(x->action_scale, y->action_scale, x->act_dim) &&
       bits_equal(x->action_bias, y->action_bias, x->act_dim);
  for (l = 0; ok && l <= x->n_hidden; ++l) {
    if (policy_layer_shape(x, l, &in, &out) != POLICY_OK) return 0;
    ok = bits_equal(x->weight[l], y->weight[l], (size_t)in * out) && bits_equal(x->bias[l], y->bias[l], out);
  }
  return ok;
}

/* The network in double precision, straight from the definition in policy.h. */
static void reference_act(const policy_t *p, const float *obs, double *action) {
  double a[POLICY_MAX_OBS], b[POLICY_MAX_OBS], *cur = a, *nxt = b, *t;
  uint32_t i, j, l, in, out;
  for (i = 0; i < p->obs_dim; ++i) a[i] = ((double)obs[i] - (double)p->obs_offset[i]) * (double)p->obs_scale[i];
  for (l = 0; l <= p->n_hidden; ++l) {
    policy_layer_shape(p, l, &in, &out);
    for (j = 0; j < out; ++j) {
      double s = (double)p->bias[l][j];
      for (i = 0; i < in; ++i) s += (double)p->weight[l][(size_t)j * in + i] * cur[i];
      if (l < p->n_hidden) s = p->hidden_activation == POLICY_ACT_RELU ? (s < 0.0 ? 0.0 : s) : tanh(s);
      nxt[j] = s;
    }
    t = cur, cur = nxt, nxt = t;
  }
  for (j = 0; j < p->act_dim; ++j) action[j] = tanh(cur[j]) * (double)p->action_scale[j] + (double)p->action_bias[j];
}

static void random_policy(policy_storage_t *st, uint32_t obs, uint32_t nh, uint32_t h0, uint32_t h1, uint32_t h2,
                          uint32_t act, uint64_t seed) {
  const uint32_t hidden[3] = {h0, h1, h2};
  char err[256];
  const int rc = policy_init_random(st, obs, nh, hidden, act, seed, err, sizeof err);
  if (rc != POLICY_OK) fprintf(stderr, "policy_init_random: %s\n", err);
  CHECK(rc == POLICY_OK);
  CHECK(policy_validate(&st->policy, err, sizeof err) == POLICY_OK);
}

/* ------------------------------------------------------------------ tests */

static void test_crc32(void) {
  CHECK(policy_crc32(0, "123456789", 9) == 0xCBF43926u); /* the CRC-32 check value */
  CHECK(policy_crc32(policy_crc32(0, "1234", 4), "56789", 5) == 0xCBF43926u);
  CHECK(policy_crc32(0, "", 0) == 0u);
}

/* obs 2 -> 2 ReLU -> 2 ReLU -> 2, every linear step exact in float. */
static const float k_off[2] = {0.0f, 1.0f}, k_scale[2] = {1.0f, 0.5f};
static const float k_w0[4] = {1.0f, -1.0f, 0.5f, 2.0f}, k_b0[2] = {0.25f, -3.0f};
static const float k_w1[4] = {2.0f, 0.0f, -1.0f, 1.0f}, k_b1[2] = {0.0f, 1.0f};
static const float k_w2[4] = {1.0f, 2.0f, 0.0f, -4.0f}, k_b2[2] = {-1.0f, 0.5f};
static const float k_ascale[2] = {2.0f, 1.0f}, k_abias[2] = {0.5f, 0.0f};

static policy_t tiny_policy(void) {
  policy_t p;
  memset(&p, 0, sizeof p);
  p.obs_dim = 2, p.act_dim = 2, p.n_hidden = 2;
  p.hidden_dim[0] = 2, p.hidden_dim[1] = 2;
  p.hidden_activation = POLICY_ACT_RELU;
  p.obs_input = POLICY_OBS_RAW;
  p.obs_offset = k_off, p.obs_scale = k_scale;
  p.weight[0] = k_w0, p.bias[0] = k_b0;
  p.weight[1] = k_w1, p.bias[1] = k_b1;
  p.weight[2] = k_w2, p.bias[2] = k_b2;
  p.action_scale = k_ascale, p.action_bias = k_abias;
  p.yaw_limit_deg = 33.0;
  p.wd_deg_min = 255.0, p.wd_deg_max = 285.0;
  p.ws_mps_min = 6.0, p.ws_mps_max = 14.0;
  p.ti_min = 0.04, p.ti_max = 0.12;
  strcpy(p.action_tag, "hand \"computed\" a\\b ?\?/"); /* no trigraph here */
  strcpy(p.obs_tag, "two inputs");
  strcpy(p.label, "tiny");
  return p;
}

static void test_tiny_exact(void) {
  const policy_t p = tiny_policy();
  const float obs[2] = {1.0f, 2.0f};
  const double obs_d[2] = {1.0, 2.0};
  float act[2];
  double act_d[2];
  char err[256];
  CHECK(policy_validate(&p, err, sizeof err) == POLICY_OK);
  CHECK(policy_param_count(&p) == 2 + 2 + 6 + 6 + 6 + 2 + 2);
  /* x = (1, 0.5); fc1: (0.75, -1.5) -> (0.75, 0); fc2: (1.5, 0.25); mean: (1, -0.5). */
  CHECK(policy_act(&p, obs, act) == POLICY_OK);
  CHECK(act[0] == 2.0f * tanhf(1.0f) + 0.5f);
  CHECK(act[1] == tanhf(-0.5f));
  CHECK_NEAR(act[0], 2.0 * tanh(1.0) + 0.5, 1e-6);
  CHECK_NEAR(act[1], tanh(-0.5), 1e-6);
  CHECK(policy_act_d(&p, obs_d, act_d) == POLICY_OK);
  CHECK(act_d[0] == (double)act[0] && act_d[1] == (double)act[1]);

  /* A hidden unit at exactly 0 and a negative one: ReLU zeroes both; mean = bias. */
  {
    const float obs2[2] = {-10.0f, 1.0f}; /* x = (-10, 0): fc1 (-9.75, -8) -> 0, fc2 (0, 1), mean (1, -3.5) */
    CHECK(policy_act(&p, obs2, act) == POLICY_OK);
    CHECK(act[0] == 2.0f * tanhf(1.0f) + 0.5f);
    CHECK(act[1] == tanhf(-3.5f));
  }

  /* One tanh hidden layer: obs 0.5 -> tanh(2 * 0.5) -> mean = that -> tanh(tanh(1)). */
  {
    static const float one[1] = {1.0f}, zero[1] = {0.0f}, two[1] = {2.0f};
    policy_t q = p;
    const float o[1] = {0.5f};
    q.obs_dim = 1, q.act_dim = 1, q.n_hidden = 1;
    q.hidden_dim[0] = 1, q.hidden_dim[1] = 0;
    q.hidden_activation = POLICY_ACT_TANH;
    q.obs_offset = zero, q.obs_scale = one;
    q.weight[0] = two, q.bias[0] = zero;
    q.weight[1] = one, q.bias[1] = zero;
    q.weight[2] = NULL, q.bias[2] = NULL;
    q.action_scale = one, q.action_bias = zero;
    CHECK(policy_validate(&q, err, sizeof err) == POLICY_OK);
    CHECK(policy_act(&q, o, act) == POLICY_OK);
    CHECK(act[0] == tanhf(tanhf(1.0f)));
  }
}

/* The fixed summation order of policy.h, on a 19-input dot product with terms of very different size. */
static void test_summation_order(void) {
  static float w[19], one[1] = {1.0f}, zero[1] = {0.0f}, obs[19], offs[19], scl[19];
  policy_t p = tiny_policy();
  float act[1], s[8] = {0, 0, 0, 0, 0, 0, 0, 0}, expect;
  uint32_t i;
  for (i = 0; i < 19; ++i) {
    w[i] = (i % 3 == 0) ? 1.0e4f : 1.0e-4f * (float)(i + 1);
    obs[i] = 0.001f * (float)(i * i) - 0.1f;
    offs[i] = 0.0f, scl[i] = 1.0f;
  }
  p.obs_dim = 19, p.act_dim = 1, p.n_hidden = 1;
  p.hidden_dim[0] = 1, p.hidden_dim[1] = 0;
  p.obs_offset = offs, p.obs_scale = scl;
  p.weight[0] = w, p.bias[0] = zero;
  p.weight[1] = one, p.bias[1] = zero;
  p.weight[2] = NULL, p.bias[2] = NULL;
  p.action_scale = one, p.action_bias = zero;
  p.hidden_activation = POLICY_ACT_TANH;
  for (i = 0; i < 19; ++i) s[i % 8] += w[i] * obs[i];
  expect = tanhf(tanhf(((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]))));
  CHECK(policy_act(&p, obs, act) == POLICY_OK);
  CHECK(act[0] == expect);
}

static void test_random_vs_reference(void) {
  static const uint32_t shapes[][6] = {
      /* obs, n_hidden, h0, h1, h2, act */
      {9, 2, 256, 256, 0, 3}, {384, 2, 256, 256, 0, 128},   {17, 3, 5, 33, 7, 4},
      {1, 1, 1, 0, 0, 1},     {384, 3, 256, 256, 256, 128}, {48, 2, 64, 64, 0, 16},
  };
  size_t s;
  int k, act_kind;
  for (s = 0; s < sizeof shapes / sizeof shapes[0]; ++s)
    for (act_kind = POLICY_ACT_RELU; act_kind <= POLICY_ACT_TANH; ++act_kind) {
      const uint32_t *d = shapes[s];
      double worst = 0.0;
      random_policy(&g_a, d[0], d[1], d[2], d[3], d[4], d[5], 100 + s);
      g_a.policy.hidden_activation = (uint32_t)act_kind;
      for (k = 0; k < 20; ++k) {
        float obs[POLICY_MAX_OBS], act[POLICY_MAX_ACT];
        double ref[POLICY_MAX_ACT];
        uint32_t i;
        for (i = 0; i < d[0]; ++i) obs[i] = rand_pm1();
        CHECK(policy_act(&g_a.policy, obs, act) == POLICY_OK);
        reference_act(&g_a.policy, obs, ref);
        for (i = 0; i < d[5]; ++i) {
          const double e = fabs((double)act[i] - ref[i]);
          if (e > worst) worst = e;
        }
      }
      if (worst > 2e-6)
        fprintf(stderr, "shape %lu activation %d: worst |float - double| = %g\n", (unsigned long)s, act_kind, worst);
      CHECK(worst <= 2e-6);
    }
}

static void test_file_round_trip(void) {
  static const uint32_t shapes[][6] = {{9, 2, 256, 256, 0, 3}, {384, 2, 256, 256, 0, 128}, {17, 3, 5, 33, 7, 4}};
  size_t s;
  char err[512];
  for (s = 0; s < 3; ++s) {
    const uint32_t *d = shapes[s];
    const char *path = tmp_path("round_trip.bin");
    size_t n, k;
    random_policy(&g_a, d[0], d[1], d[2], d[3], d[4], d[5], 7 + s);
    g_a.policy.obs_input = POLICY_OBS_RAW;
    strcpy(g_a.policy.action_tag, POLICY_TAG_MPC_ESTIMATE);
    strcpy(g_a.policy.obs_tag, "per-turbine ws,wd,yaw");
    g_a.policy.yaw_limit_deg = 45.0;
    CHECK(policy_save_file(&g_a.policy, path, err, sizeof err) == POLICY_OK);
    n = read_file(path, g_file, sizeof g_file);
    CHECK(n == POLICY_HEADER_BYTES + 4 * policy_param_count(&g_a.policy) + 4);
    CHECK(memcmp(g_file, "WSPOLICY", 8) == 0 && get_le32(g_file + 8) == 1u);
    CHECK(get_le32(g_file + n - 4) == policy_checksum(&g_a.policy));
    CHECK(get_le32(g_file + n - 4) == policy_crc32(0, g_file, n - 4));
    memset(&g_b, 0xA5, sizeof g_b.policy);
    CHECK(policy_load_file(path, &g_b, err, sizeof err) == POLICY_OK);
    CHECK(err[0] == '\0');
    CHECK(same_policy(&g_a.policy, &g_b.policy));
    CHECK(policy_checksum(&g_b.policy) == policy_checksum(&g_a.policy));
    CHECK(policy_action_kind(&g_b.policy) == POLICY_KIND_MPC_ESTIMATE);
    for (k = 0; k < 50; ++k) {
      float obs[POLICY_MAX_OBS], x[POLICY_MAX_ACT], y[POLICY_MAX_ACT];
      uint32_t i;
      for (i = 0; i < d[0]; ++i) obs[i] = 3.0f * rand_pm1();
      CHECK(policy_act(&g_a.policy, obs, x) == POLICY_OK);
      CHECK(policy_act(&g_b.policy, obs, y) == POLICY_OK);
      CHECK(bits_equal(x, y, d[5]));
    }
    /* Save what was loaded: the same bytes. */
    CHECK(policy_save_file(&g_b.policy, tmp_path("round_trip2.bin"), err, sizeof err) == POLICY_OK);
    CHECK(same_file(tmp_path("round_trip.bin"), tmp_path("round_trip2.bin")));
    remove(tmp_path("round_trip2.bin"));
    remove(tmp_path("round_trip.bin"));
  }
  /* The tiny hand-made policy (tags with quotes, backslash, question marks) too. */
  {
    const policy_t p = tiny_policy();
    CHECK(policy_save_file(&p, tmp_path("tiny.bin"), err, sizeof err) == POLICY_OK);
    CHECK(policy_load_file(tmp_path("tiny.bin"), &g_b, err, sizeof err) == POLICY_OK);
    CHECK(same_policy(&p, &g_b.policy));
    remove(tmp_path("tiny.bin"));
  }
}

/* A refused load: the code, one line naming the file and saying why, an unusable descriptor. */
static void expect_refusal(const char *path, int code, const char *why, int line) {
  char err[512];
  float obs[POLICY_MAX_OBS] = {0}, act[POLICY_MAX_ACT];
  const int rc = policy_load_file(path, &g_c, err, sizeof err);
  const int ok = rc == code && strstr(err, path) != NULL && strstr(err, why) != NULL && strchr(err, '\n') == NULL &&
                 g_c.policy.obs_dim == 0 && policy_act(&g_c.policy, obs, act) == POLICY_ERR_ARG;
  if (!ok)
    fprintf(stderr, "line %d: expected %s containing '%s', got %d (%s): %s\n", line, policy_status_name(code), why, rc,
            policy_status_name(rc), err);
  CHECK(ok);
}
#define REFUSE(path, code, why) expect_refusal(path, code, why, __LINE__)

/* Write g_file with a patch applied: u32 or f32/f64 at an offset, CRC fixed (or not). */
static const char *variant(size_t n) {
  write_file(tmp_path("bad.bin"), g_work, n);
  return tmp_path("bad.bin");
}
static void reset_work(size_t n) { memcpy(g_work, g_file, n); }

static void test_refusals(void) {
  char good[256], err[512];
  size_t n, p_count, pay = POLICY_HEADER_BYTES;
  snprintf(good, sizeof good, "%s", tmp_path("good.bin")); /* kept past tmp_path's 8 buffers */
  random_policy(&g_a, 9, 2, 16, 16, 0, 3, 5);
  CHECK(policy_save_file(&g_a.policy, good, err, sizeof err) == POLICY_OK);
  n = read_file(good, g_file, sizeof g_file);
  p_count = policy_param_count(&g_a.policy);
  CHECK(n == 296 + 4 * 507 + 4 && p_count == 507);
  CHECK(policy_load_file(good, &g_c, err, sizeof err) == POLICY_OK);

  REFUSE("no/such/dir/policy.bin", POLICY_ERR_IO, "cannot open");
  reset_work(n);
  REFUSE(variant(0), POLICY_ERR_TRUNCATED, "empty");

  /* magic */
  reset_work(n), g_work[0] = 'X';
  REFUSE(variant(n), POLICY_ERR_MAGIC, "magic");
  memcpy(g_work, "hello, this is not a policy\n", 28);
  REFUSE(variant(28), POLICY_ERR_MAGIC, "magic");
  reset_work(n);
  REFUSE(variant(5), POLICY_ERR_TRUNCATED, "truncated"); /* "WSPOL" */

  /* version (checksum fixed, so the version is what is refused) */
  reset_work(n), put_le32(g_work + 8, 2), fix_crc(g_work, n);
  REFUSE(variant(n), POLICY_ERR_VERSION, "version 2");
  reset_work(n), put_le32(g_work + 8, 0);
  REFUSE(variant(n), POLICY_ERR_VERSION, "version 0");

  /* dims above the maxima, zero, or inconsistent; unknown header values */
  {
    static const struct {
      size_t off;
      uint32_t v;
      const char *why;
    } dims[] = {
        {12, 385, "obs_dim 385"},
        {12, 0, "obs_dim 0"},
        {16, 129, "act_dim 129"},
        {16, 0, "act_dim 0"},
        {20, 0, "n_hidden 0"},
        {20, 4, "n_hidden 4"},
        {24, 257, "hidden_dim[0] = 257"},
        {28, 0, "hidden_dim[1] = 0"},
        {32, 5, "hidden_dim[2] = 5 but n_hidden is 2"},
        {36, 0, "hidden_activation 0"},
        {36, 3, "hidden_activation 3"},
        {40, 2, "obs_input 2"},
        {44, 1, "reserved"},
        {12, 0xffffffffu, "obs_dim 4294967295"},
    };
    size_t i;
    for (i = 0; i < sizeof dims / sizeof dims[0]; ++i) {
      reset_work(n), put_le32(g_work + dims[i].off, dims[i].v), fix_crc(g_work, n);
      REFUSE(variant(n), POLICY_ERR_DIMS, dims[i].why);
    }
  }
  /* Dims valid but not those of the content: the size gives it away. */
  reset_work(n), put_le32(g_work + 24, 17);
  REFUSE(variant(n), POLICY_ERR_TRUNCATED, "truncated");
  reset_work(n), put_le32(g_work + 24, 15);
  REFUSE(variant(n), POLICY_ERR_TRAILING, "trailing bytes");

  /* truncated anywhere */
  {
    const size_t cuts[] = {11, 100, 295, 296, 297, 300, 1000, n - 5, n - 4, n - 3, n - 1};
    size_t i;
    for (i = 0; i < sizeof cuts / sizeof cuts[0]; ++i) {
      reset_work(n);
      REFUSE(variant(cuts[i]), POLICY_ERR_TRUNCATED, "truncated");
    }
  }
  /* trailing bytes */
  reset_work(n), g_work[n] = 0;
  REFUSE(variant(n + 1), POLICY_ERR_TRAILING, "trailing bytes");
  reset_work(n), memset(g_work + n, 0, 4), fix_crc(g_work, n + 4);
  REFUSE(variant(n + 4), POLICY_ERR_TRAILING, "trailing bytes");

  /* checksum: a bit anywhere */
  {
    const size_t flips[] = {50, 120, 240, pay + 4 * 100 + 1, n - 10, n - 1};
    size_t i;
    for (i = 0; i < sizeof flips / sizeof flips[0]; ++i) {
      reset_work(n), g_work[flips[i]] ^= 0x10;
      REFUSE(variant(n), POLICY_ERR_CHECKSUM, "checksum mismatch");
    }
  }

  /* NaN / Inf in the payload (checksum fixed) */
  {
    const struct {
      size_t index;
      float v;
      const char *why;
    } bad[] = {
        {0, NAN, "obs_offset[0] is NaN"},          {9 + 4, INFINITY, "obs_scale[4] is Inf"},
        {18 + 7, NAN, "layer 0 weight[7] is NaN"}, {18 + 144 + 15, -INFINITY, "layer 0 bias[15] is Inf"},
        {507 - 4, NAN, "action_scale[2] is NaN"},  {507 - 1, INFINITY, "action_bias[2] is Inf"},
    };
    size_t i;
    for (i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
      reset_work(n), put_le_f32(g_work + pay + 4 * bad[i].index, bad[i].v), fix_crc(g_work, n);
      REFUSE(variant(n), POLICY_ERR_VALUE, bad[i].why);
    }
  }
  /* metadata */
  reset_work(n), put_le_f64(g_work + 48, NAN), fix_crc(g_work, n);
  REFUSE(variant(n), POLICY_ERR_VALUE, "yaw_limit_deg");
  reset_work(n), put_le_f64(g_work + 48, 0.0), fix_crc(g_work, n);
  REFUSE(variant(n), POLICY_ERR_VALUE, "yaw_limit_deg");
  reset_work(n), put_le_f64(g_work + 56, 300.0), fix_crc(g_work, n);
  REFUSE(variant(n), POLICY_ERR_VALUE, "wd_deg range");
  reset_work(n), put_le_f64(g_work + 96, INFINITY), fix_crc(g_work, n);
  REFUSE(variant(n), POLICY_ERR_VALUE, "ti range");
  reset_work(n), memset(g_work + 104, 'a', 64), fix_crc(g_work, n);
  REFUSE(variant(n), POLICY_ERR_VALUE, "action_tag is not NUL-terminated");
  reset_work(n), g_work[168] = '\t', fix_crc(g_work, n);
  REFUSE(variant(n), POLICY_ERR_VALUE, "obs_tag has a non-printable byte");
  reset_work(n), g_work[232 + 63] = 'x', fix_crc(g_work, n);
  REFUSE(variant(n), POLICY_ERR_VALUE, "label is not NUL-padded");

  /* The good file still loads (the patches were on copies); err may be NULL or short. */
  CHECK(policy_load_file(good, &g_c, NULL, 0) == POLICY_OK);
  CHECK(policy_load_file("no/such/file", &g_c, NULL, 0) == POLICY_ERR_IO);
  {
    char small[8];
    CHECK(policy_load_file("no/such/file", &g_c, small, sizeof small) == POLICY_ERR_IO);
    CHECK(strlen(small) == 7);
  }
  CHECK(policy_load_file(NULL, &g_c, err, sizeof err) == POLICY_ERR_ARG);
  CHECK(policy_load_file(good, NULL, err, sizeof err) == POLICY_ERR_ARG);

  /* save and emit refuse an invalid policy */
  {
    policy_t bad = g_a.policy;
    FILE *f = tmpfile();
    remove(tmp_path("never.bin"));
    bad.yaw_limit_deg = NAN;
    CHECK(policy_save_file(&bad, tmp_path("never.bin"), err, sizeof err) == POLICY_ERR_VALUE);
    CHECK(strstr(err, "yaw_limit_deg") != NULL);
    CHECK(read_file(tmp_path("never.bin"), g_work, 16) == 0);
    CHECK(f != NULL);
    if (f) {
      CHECK(policy_write_c_source(&bad, f) == POLICY_ERR_VALUE);
      fclose(f);
    }
    bad = g_a.policy;
    bad.weight[1] = NULL;
    CHECK(policy_validate(&bad, err, sizeof err) == POLICY_ERR_ARG);
    CHECK(policy_checksum(&bad) == 0u);
    CHECK(policy_save_file(&g_a.policy, "no/such/dir/x.bin", err, sizeof err) == POLICY_ERR_IO);
  }
  remove(tmp_path("bad.bin"));
  remove(good);
}

static void test_non_finite_input(void) {
  float obs[POLICY_MAX_OBS], act[POLICY_MAX_ACT];
  double obs_d[POLICY_MAX_OBS], act_d[POLICY_MAX_ACT];
  const uint32_t where[3] = {0, 4, 8};
  int w, i;
  random_policy(&g_a, 9, 2, 256, 256, 0, 3, 11);
  for (w = 0; w < 3; ++w) {
    const float bad[3] = {NAN, INFINITY, -INFINITY};
    for (i = 0; i < 3; ++i) {
      uint32_t k;
      for (k = 0; k < 9; ++k) obs[k] = 0.1f * (float)k, obs_d[k] = 0.1 * k;
      obs[where[w]] = bad[i];
      obs_d[where[w]] = (double)bad[i];
      act[0] = act[1] = act[2] = 12345.0f;
      act_d[0] = act_d[1] = act_d[2] = 12345.0;
      CHECK(policy_act(&g_a.policy, obs, act) == POLICY_ERR_INPUT);
      CHECK(act[0] == 12345.0f && act[1] == 12345.0f && act[2] == 12345.0f);
      CHECK(policy_act_d(&g_a.policy, obs_d, act_d) == POLICY_ERR_INPUT);
      CHECK(act_d[0] == 12345.0 && act_d[1] == 12345.0 && act_d[2] == 12345.0);
    }
  }
  /* finite as double, infinite as float */
  {
    uint32_t k;
    for (k = 0; k < 9; ++k) obs_d[k] = 0.0;
    obs_d[3] = 1e300;
    CHECK(policy_act_d(&g_a.policy, obs_d, act_d) == POLICY_ERR_INPUT);
  }
  /* An overflow inside the network: Inf - Inf in the mean head, refused, nothing written. */
  {
    static const float big[2] = {3.0e38f, 3.0e38f}, zero2[2] = {0.0f, 0.0f}, one[1] = {1.0f}, zero[1] = {0.0f};
    static const float head[2] = {1.0f, -1.0f};
    policy_t p = tiny_policy();
    const float o[1] = {10.0f};
    p.obs_dim = 1, p.act_dim = 1, p.n_hidden = 1;
    p.hidden_dim[0] = 2, p.hidden_dim[1] = 0;
    p.obs_offset = zero, p.obs_scale = one;
    p.weight[0] = big, p.bias[0] = zero2;
    p.weight[1] = head, p.bias[1] = zero;
    p.weight[2] = NULL, p.bias[2] = NULL;
    p.action_scale = one, p.action_bias = zero;
    act[0] = 12345.0f;
    CHECK(policy_validate(&p, NULL, 0) == POLICY_OK);
    CHECK(policy_act(&p, o, act) == POLICY_ERR_NUMERIC);
    CHECK(act[0] == 12345.0f);
  }
  /* unusable arguments */
  {
    policy_t zero_policy;
    memset(&zero_policy, 0, sizeof zero_policy);
    CHECK(policy_act(NULL, obs, act) == POLICY_ERR_ARG);
    CHECK(policy_act(&g_a.policy, NULL, act) == POLICY_ERR_ARG);
    CHECK(policy_act(&g_a.policy, obs, NULL) == POLICY_ERR_ARG);
    CHECK(policy_act(&zero_policy, obs, act) == POLICY_ERR_ARG);
  }
}

static void test_metadata_helpers(void) {
  policy_t p = tiny_policy();
  float a3[3] = {-1.0f, 0.0f, 1.0f};
  double wd, ws, ti;
  static const float three[3] = {1, 1, 1}, zero3[3] = {0, 0, 0};
  CHECK(policy_denormalise_inflow(&p, a3, &wd, &ws, &ti) == POLICY_ERR_ARG); /* act_dim 2 */
  p.act_dim = 3;
  p.action_scale = three, p.action_bias = zero3;
  CHECK(policy_denormalise_inflow(&p, a3, &wd, &ws, &ti) == POLICY_OK);
  CHECK(wd == 255.0 && ws == 10.0 && ti == 0.12);
  a3[0] = 2.0f, a3[1] = -7.0f, a3[2] = 0.5f;
  CHECK(policy_denormalise_inflow(&p, a3, &wd, &ws, &ti) == POLICY_OK);
  CHECK(wd == 285.0 && ws == 6.0);
  CHECK_NEAR(ti, 0.1, 1e-15);
  a3[1] = NAN;
  CHECK(policy_denormalise_inflow(&p, a3, &wd, &ws, &ti) == POLICY_ERR_INPUT);

  CHECK(policy_action_kind(&p) == POLICY_KIND_UNKNOWN);
  strcpy(p.action_tag, POLICY_TAG_MPC_ESTIMATE);
  CHECK(policy_action_kind(&p) == POLICY_KIND_MPC_ESTIMATE);
  strcpy(p.action_tag, POLICY_TAG_RL_DIRECT);
  CHECK(policy_action_kind(&p) == POLICY_KIND_RL_DIRECT);
  CHECK(strcmp(policy_status_name(POLICY_ERR_CHECKSUM), "checksum mismatch") == 0);
  {
    uint32_t in = 0, out = 0;
    p = tiny_policy();
    CHECK(policy_layer_shape(&p, 2, &in, &out) == POLICY_OK && in == 2 && out == 2);
    CHECK(policy_layer_shape(&p, 3, &in, &out) == POLICY_ERR_ARG);
  }
}

/* The emitter's text: hex literals, escaped tags, the builtin function. */
static void test_c_source_text(void) {
  const policy_t p = tiny_policy();
  FILE *f = tmpfile();
  static char text[65536];
  size_t n;
  CHECK(f != NULL);
  if (!f) return;
  CHECK(policy_write_c_source(&p, f) == POLICY_OK);
  rewind(f);
  n = fread(text, 1, sizeof text - 1, f);
  text[n] = '\0';
  fclose(f);
  CHECK(strstr(text, "const policy_t *wakesteer_policy_builtin(void)") != NULL);
  CHECK(strstr(text, "static const float wsp_weight0[4] = {") != NULL);
  CHECK(strstr(text, "-0x1p+0f,") != NULL); /* -1.0f */
  CHECK(strstr(text, "0x1p-2f,") != NULL);  /* 0.25f */
  CHECK(strstr(text, ".action_tag = \"hand \\\"computed\\\" a\\\\b \\?\\?/\",") != NULL);
  CHECK(strstr(text, ".weight = {wsp_weight0, wsp_weight1, wsp_weight2, NULL},") != NULL);
}

/* The builtin (C-source) path against the binary file it was generated from. */
static void test_builtin(void) {
  const policy_t *b = wakesteer_policy_builtin();
  char err[512];
#if defined(TEST_POLICY_BUILTIN_BIN) && defined(TEST_POLICY_BUILTIN_C)
  size_t n, k;
  CHECK(WAKESTEER_POLICY_HAS_BUILTIN == 1);
  CHECK(b != NULL);
  if (!b) return;
  CHECK(policy_validate(b, err, sizeof err) == POLICY_OK);
  CHECK(policy_load_file(TEST_POLICY_BUILTIN_BIN, &g_b, err, sizeof err) == POLICY_OK);
  CHECK(same_policy(b, &g_b.policy));
  n = read_file(TEST_POLICY_BUILTIN_BIN, g_file, sizeof g_file);
  CHECK(n > 4 && policy_checksum(b) == get_le32(g_file + n - 4));
  for (k = 0; k < 2000; ++k) {
    float obs[POLICY_MAX_OBS], x[POLICY_MAX_ACT], y[POLICY_MAX_ACT];
    double obs_d[POLICY_MAX_OBS], xd[POLICY_MAX_ACT], yd[POLICY_MAX_ACT];
    uint32_t i;
    for (i = 0; i < b->obs_dim; ++i) obs[i] = (k < 1000 ? 1.0f : 5.0f) * rand_pm1(), obs_d[i] = (double)obs[i] * 1.1;
    CHECK(policy_act(b, obs, x) == POLICY_OK);
    CHECK(policy_act(&g_b.policy, obs, y) == POLICY_OK);
    CHECK(bits_equal(x, y, b->act_dim));
    CHECK(policy_act_d(b, obs_d, xd) == POLICY_OK);
    CHECK(policy_act_d(&g_b.policy, obs_d, yd) == POLICY_OK);
    CHECK(memcmp(xd, yd, b->act_dim * sizeof(double)) == 0);
  }
  /* Emitting again, from the file or from the builtin itself, gives the compiled source byte for byte. */
  {
    const policy_t *from[2];
    int i;
    from[0] = &g_b.policy, from[1] = b;
    for (i = 0; i < 2; ++i) {
      FILE *f = fopen(tmp_path("again.c"), "w");
      CHECK(f != NULL);
      if (!f) continue;
      CHECK(policy_write_c_source(from[i], f) == POLICY_OK);
      fclose(f);
      CHECK(same_file(tmp_path("again.c"), TEST_POLICY_BUILTIN_C));
    }
  }
  remove(tmp_path("again.c"));
#else
  CHECK((b != NULL) == (WAKESTEER_POLICY_HAS_BUILTIN == 1));
  if (b) CHECK(policy_validate(b, err, sizeof err) == POLICY_OK);
  (void)err;
#endif
}

static void test_no_allocation(void) {
#if COUNT_ALLOCATIONS
  float obs[POLICY_MAX_OBS], act[POLICY_MAX_ACT];
  double obs_d[POLICY_MAX_OBS], act_d[POLICY_MAX_ACT], wd, ws, ti;
  char err[256];
  int k;
  uint32_t i;
  const policy_t *b = wakesteer_policy_builtin();
  random_policy(&g_a, 9, 2, 256, 256, 0, 3, 21);
  random_policy(&g_b, 384, 2, 256, 256, 0, 128, 22);
  for (i = 0; i < POLICY_MAX_OBS; ++i) obs[i] = rand_pm1(), obs_d[i] = (double)obs[i];

  g_counting = 1;
  g_allocations = 0;
  for (k = 0; k < 10000; ++k) {
    obs[k % 9] = 0.5f * rand_pm1();
    CHECK(policy_act(&g_a.policy, obs, act) == POLICY_OK);
    CHECK(policy_denormalise_inflow(&g_a.policy, act, &wd, &ws, &ti) == POLICY_OK);
    if (b) CHECK(policy_act(b, obs, act) == POLICY_OK);
    if (k % 100 == 0) {
      CHECK(policy_act(&g_b.policy, obs, act) == POLICY_OK);
      CHECK(policy_act_d(&g_b.policy, obs_d, act_d) == POLICY_OK);
    }
  }
  obs[2] = NAN;
  CHECK(policy_act(&g_a.policy, obs, act) == POLICY_ERR_INPUT);
  CHECK(policy_validate(&g_b.policy, err, sizeof err) == POLICY_OK);
  CHECK(policy_checksum(&g_b.policy) != 0u);
  random_policy(&g_c, 9, 2, 64, 64, 0, 3, 23);
  g_counting = 0;
  if (g_allocations != 0) fprintf(stderr, "%ld allocation(s) in inference\n", g_allocations);
  CHECK(g_allocations == 0);

  /* The counter works: a direct malloc is counted, and so is stdio's FILE in a load. */
  {
    void *(*volatile alloc)(size_t) = malloc;
    void *q;
    g_counting = 1;
    g_allocations = 0;
    q = alloc(16);
    g_counting = 0;
    free(q);
    CHECK(g_allocations == 1);
    CHECK(policy_save_file(&g_c.policy, tmp_path("alloc.bin"), err, sizeof err) == POLICY_OK);
    g_counting = 1;
    g_allocations = 0;
    CHECK(policy_load_file(tmp_path("alloc.bin"), &g_c, err, sizeof err) == POLICY_OK);
    g_counting = 0;
    printf("policy_load_file: %ld allocation(s) (libc's fopen)\n", g_allocations);
    remove(tmp_path("alloc.bin"));
  }
#else
  printf("allocation count skipped (sanitizer build)\n");
#endif
}

int main(void) {
  test_crc32();
  test_tiny_exact();
  test_summation_order();
  test_random_vs_reference();
  test_file_round_trip();
  test_refusals();
  test_non_finite_input();
  test_metadata_helpers();
  test_c_source_text();
  test_builtin();
  test_no_allocation();
  return TEST_RESULT();
}
