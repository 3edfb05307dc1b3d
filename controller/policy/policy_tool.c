/* wakesteer-policy-tool: make, convert, inspect, evaluate and time policies (policy.h).
 *   random-binary OUT SEED DIMS   a seeded random network as a binary policy file; DIMS is
 *                                 obs,hidden[,hidden[,hidden]],act, e.g. 9,256,256,3
 *   to-c IN.bin OUT.c             the firmware C source for -DWAKESTEER_POLICY_C
 *   eval IN.bin                   observations on stdin (whitespace-separated numbers, obs_dim per
 *                                 action), one line of act_dim actions (%.9g) per observation on
 *                                 stdout; a refused observation prints "error: ..." instead (exit 3)
 *   info IN.bin                   the file's dims and metadata as one JSON line
 * IN.bin may be --builtin for the policy compiled in with -DWAKESTEER_POLICY_C (to-c, eval, info).
 *   bench DIMS [N]                time N (default 20000) policy_act calls on a random network; one
 *                                 JSON line, microseconds per call */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "policy.h"
#include "policy_emit.h"
#include "policy_file.h"
#include "policy_random.h"

static policy_storage_t g_storage;

static int usage(void) {
  fprintf(stderr,
          "usage: wakesteer-policy-tool random-binary OUT SEED DIMS | to-c IN.bin OUT.c | eval IN.bin |\n"
          "       info IN.bin | bench DIMS [N]     (DIMS: obs,hidden[,hidden[,hidden]],act;\n"
          "       IN.bin may be --builtin: the policy compiled in with -DWAKESTEER_POLICY_C)\n");
  return 2;
}

/* "9,256,256,3" -> obs 9, hidden {256, 256}, act 3. */
static int parse_dims(const char *s, uint32_t *obs, uint32_t *n_hidden, uint32_t hidden[3], uint32_t *act) {
  unsigned long v[5];
  int n = 0, i;
  const char *q = s;
  while (*q) {
    char *end;
    if (n == 5) return 0;
    v[n] = strtoul(q, &end, 10);
    if (end == q || v[n] == 0 || v[n] > 100000ul) return 0;
    ++n;
    if (*end == ',') ++end;
    else if (*end != '\0') return 0;
    q = end;
  }
  if (n < 3) return 0;
  *obs = (uint32_t)v[0];
  *act = (uint32_t)v[n - 1];
  *n_hidden = (uint32_t)(n - 2);
  for (i = 0; i < 3; ++i) hidden[i] = i < n - 2 ? (uint32_t)v[i + 1] : 0u;
  return 1;
}

static int make_random(const char *dims, unsigned long long seed) {
  char err[512];
  uint32_t obs, nh, hidden[3], act;
  if (!parse_dims(dims, &obs, &nh, hidden, &act)) {
    fprintf(stderr, "wakesteer-policy-tool: bad DIMS '%s' (want obs,hidden[,hidden[,hidden]],act)\n", dims);
    return 0;
  }
  if (policy_init_random(&g_storage, obs, nh, hidden, act, (uint64_t)seed, err, sizeof err) != POLICY_OK) {
    fprintf(stderr, "wakesteer-policy-tool: %s\n", err);
    return 0;
  }
  return 1;
}

/* A policy file, or "--builtin": the policy compiled in (-DWAKESTEER_POLICY_C), copied into g_storage's
 * descriptor (it keeps pointing at the builtin's const arrays). */
static int load(const char *path) {
  char err[512];
  if (strcmp(path, "--builtin") == 0) {
    const policy_t *b = wakesteer_policy_builtin();
    if (!b) {
      fprintf(stderr, "wakesteer-policy-tool: no policy compiled in (configure with -DWAKESTEER_POLICY_C=...)\n");
      return 0;
    }
    if (policy_validate(b, err, sizeof err) != POLICY_OK) {
      fprintf(stderr, "wakesteer-policy-tool: builtin: %s\n", err);
      return 0;
    }
    g_storage.policy = *b;
    return 1;
  }
  if (policy_load_file(path, &g_storage, err, sizeof err) != POLICY_OK) {
    fprintf(stderr, "wakesteer-policy-tool: %s\n", err);
    return 0;
  }
  return 1;
}

static int cmd_random_binary(int argc, char **argv) {
  char err[512], *end;
  unsigned long long seed;
  if (argc != 5) return usage();
  seed = strtoull(argv[3], &end, 10);
  if (end == argv[3] || *end) {
    fprintf(stderr, "wakesteer-policy-tool: bad SEED '%s'\n", argv[3]);
    return 2;
  }
  if (!make_random(argv[4], seed)) return 1;
  if (policy_save_file(&g_storage.policy, argv[2], err, sizeof err) != POLICY_OK) {
    fprintf(stderr, "wakesteer-policy-tool: %s\n", err);
    return 1;
  }
  return 0;
}

static int cmd_to_c(int argc, char **argv) {
  FILE *out;
  int rc;
  if (argc != 4) return usage();
  if (!load(argv[2])) return 1;
  out = fopen(argv[3], "w");
  if (!out) {
    perror(argv[3]);
    return 1;
  }
  rc = policy_write_c_source(&g_storage.policy, out);
  if (fclose(out) != 0 && rc == POLICY_OK) rc = POLICY_ERR_IO;
  if (rc != POLICY_OK) {
    fprintf(stderr, "wakesteer-policy-tool: writing %s: %s\n", argv[3], policy_status_name(rc));
    remove(argv[3]);
    return 1;
  }
  return 0;
}

static int cmd_eval(int argc, char **argv) {
  static float obs[POLICY_MAX_OBS], act[POLICY_MAX_ACT];
  const policy_t *p = &g_storage.policy;
  uint32_t n = 0, i;
  int refused = 0, c;
  if (argc != 3) return usage();
  if (!load(argv[2])) return 1;
  for (;;) {
    c = scanf("%f", &obs[n]);
    if (c == EOF) break;
    if (c != 1) {
      fprintf(stderr, "wakesteer-policy-tool: eval: input is not a number\n");
      return 2;
    }
    if (++n < p->obs_dim) continue;
    n = 0;
    c = policy_act(p, obs, act);
    if (c != POLICY_OK) {
      printf("error: %s\n", policy_status_name(c));
      refused = 1;
      continue;
    }
    for (i = 0; i < p->act_dim; ++i) printf(i ? " %.9g" : "%.9g", (double)act[i]);
    putchar('\n');
  }
  if (n != 0) {
    fprintf(stderr, "wakesteer-policy-tool: eval: %lu numbers left over (obs_dim is %lu)\n", (unsigned long)n,
            (unsigned long)p->obs_dim);
    return 2;
  }
  return refused ? 3 : 0;
}

static int cmd_info(int argc, char **argv) {
  const policy_t *p = &g_storage.policy;
  if (argc != 3) return usage();
  if (!load(argv[2])) return 1;
  printf("{\"obs_dim\": %lu, \"act_dim\": %lu, \"hidden\": [", (unsigned long)p->obs_dim, (unsigned long)p->act_dim);
  for (uint32_t l = 0; l < p->n_hidden; ++l) printf(l ? ", %lu" : "%lu", (unsigned long)p->hidden_dim[l]);
  printf(
      "], \"activation\": \"%s\", \"obs_input\": \"%s\", \"params\": %lu, \"crc32\": \"0x%08lx\", "
      "\"yaw_limit_deg\": %.17g, \"wd_deg\": [%.17g, %.17g], \"ws_mps\": [%.17g, %.17g], \"ti\": [%.17g, %.17g], ",
      p->hidden_activation == POLICY_ACT_RELU ? "relu" : "tanh", p->obs_input == POLICY_OBS_RAW ? "raw" : "normalised",
      (unsigned long)policy_param_count(p), (unsigned long)policy_checksum(p), p->yaw_limit_deg, p->wd_deg_min,
      p->wd_deg_max, p->ws_mps_min, p->ws_mps_max, p->ti_min, p->ti_max);
  /* Tags are printable ASCII; escape what JSON needs. */
  {
    const char *names[3] = {"action_tag", "obs_tag", "label"};
    const char *tags[3] = {p->action_tag, p->obs_tag, p->label};
    for (int t = 0; t < 3; ++t) {
      printf("%s\"%s\": \"", t ? ", " : "", names[t]);
      for (const char *s = tags[t]; *s; ++s) {
        if (*s == '"' || *s == '\\') putchar('\\');
        putchar(*s);
      }
      putchar('"');
    }
  }
  printf("}\n");
  return 0;
}

static double now_us(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec * 1e6 + (double)ts.tv_nsec * 1e-3;
}

static int cmp_double(const void *a, const void *b) {
  const double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

enum { BENCH_MAX = 200000, BENCH_OBS_SETS = 64 };

static int cmd_bench(int argc, char **argv) {
  static double t[BENCH_MAX];
  static float obs[BENCH_OBS_SETS][POLICY_MAX_OBS], act[POLICY_MAX_ACT];
  const policy_t *p = &g_storage.policy;
  unsigned long n = 20000, i;
  uint32_t k;
  double total = 0.0, sink = 0.0, t0;
  uint64_t s = 12345;
  if (argc != 3 && argc != 4) return usage();
  if (argc == 4) n = strtoul(argv[3], NULL, 10);
  if (n < 1 || n > BENCH_MAX) {
    fprintf(stderr, "wakesteer-policy-tool: bench: N must be 1..%d\n", BENCH_MAX);
    return 2;
  }
  if (!make_random(argv[2], 7)) return 1;
  for (i = 0; i < BENCH_OBS_SETS; ++i)
    for (k = 0; k < p->obs_dim; ++k) {
      s = s * 6364136223846793005ull + 1442695040888963407ull;
      obs[i][k] = (float)((double)(s >> 40) / 8388608.0 - 1.0);
    }
  for (i = 0; i < 200; ++i) policy_act(p, obs[i % BENCH_OBS_SETS], act); /* warm caches */
  for (i = 0; i < n; ++i) {
    t0 = now_us();
    if (policy_act(p, obs[i % BENCH_OBS_SETS], act) != POLICY_OK) return 1;
    t[i] = now_us() - t0;
    total += t[i];
    sink += (double)act[0];
  }
  qsort(t, n, sizeof t[0], cmp_double);
  printf(
      "{\"dims\": \"%s\", \"params\": %lu, \"calls\": %lu, \"us_mean\": %.3f, \"us_median\": %.3f, "
      "\"us_p99\": %.3f, \"us_max\": %.3f, \"checksum_of_actions\": %.6g}\n",
      argv[2], (unsigned long)policy_param_count(p), n, total / (double)n, t[n / 2], t[(n * 99) / 100], t[n - 1], sink);
  return 0;
}

int main(int argc, char **argv) {
  if (argc < 2) return usage();
  if (strcmp(argv[1], "random-binary") == 0) return cmd_random_binary(argc, argv);
  if (strcmp(argv[1], "to-c") == 0) return cmd_to_c(argc, argv);
  if (strcmp(argv[1], "eval") == 0) return cmd_eval(argc, argv);
  if (strcmp(argv[1], "info") == 0) return cmd_info(argc, argv);
  if (strcmp(argv[1], "bench") == 0) return cmd_bench(argc, argv);
  return usage();
}
