/* The firmware monitor: linked into wakesteer-controller-monitor (the controller's own main and
 * code, unchanged) to measure what a board's memory budget needs, the same way on x86-64 and on
 * aarch64 under QEMU:
 *  - heap: every malloc-family call counted, in init and after it; the bytes in use at the end of
 *    init (mallinfo2);
 *  - stack: each thread's stack painted with a pattern before it runs; its high-water mark is the
 *    deepest word no longer holding the pattern, read at exit. The main thread is painted below
 *    the point the monitor's constructor runs at (MONITOR_MAIN_PAINT_BYTES); other threads (LCM's
 *    receive thread) get a painted stack of their own through pthread_create;
 *  - the end of init is the controller's first wait for a message (lcm_handle_timeout): from then
 *    on the process is in its loop, which must allocate nothing;
 *  - around every subscription handler (lcm_subscribe) the markers wakesteer_monitor_handle_begin
 *    / _end_decision / _end_other, which an instruction counter (tools/firmware/insn_count.c, a
 *    QEMU plugin) watches: the instructions of one control decision are those between a begin and
 *    an end_decision (a handled message that published a yaw command).
 * The report is one JSON object written at exit to $WAKESTEER_MONITOR_REPORT (nothing without it). */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <malloc.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include <lcm/lcm.h>

#include "wakesteer_msgs/channels.h"

#define MONITOR_MAIN_PAINT_BYTES (512u * 1024u)   /* below the constructor's frame */
#define MONITOR_THREAD_STACK_BYTES (1024u * 1024u) /* each other thread's own stack (glibc: 8 MiB) */
#define MONITOR_MAX_THREADS 8
#define MONITOR_PATTERN 0x5afe57ac6a11ab1eULL

extern void *__libc_malloc(size_t size);
extern void *__libc_calloc(size_t n, size_t size);
extern void *__libc_realloc(void *p, size_t size);
extern void *__libc_memalign(size_t alignment, size_t size);
extern void __libc_free(void *p);

static pid_t g_main_tid;
static int g_after_init;
static long g_init_allocations, g_loop_allocations, g_loop_allocations_main;
static size_t g_loop_bytes;
static size_t g_heap_in_use_at_init, g_heap_arena_at_init;
static long g_handled, g_decisions;
static int g_published_yaw;

/* Each decision's env and simulated time, in order (the instruction counter's lines pair with
 * them one to one): from the published yaw_command_t's header (LCM's big-endian encoding: the
 * type's 8-byte fingerprint, then run_id int64, env_id int32, episode int64, seq int64, t_s double). */
#define MONITOR_MAX_DECISIONS 65536
static int32_t g_decision_env[MONITOR_MAX_DECISIONS];
static double g_decision_t_s[MONITOR_MAX_DECISIONS];
static long g_n_decision_times;
#define YAW_CMD_ENV_OFFSET 16
#define YAW_CMD_T_OFFSET 36

static uint64_t big_endian(const unsigned char *p, int n) {
  uint64_t v = 0;
  for (int i = 0; i < n; ++i) v = v << 8 | p[i];
  return v;
}

struct painted {
  uint64_t *low;  /* lowest painted word */
  size_t bytes;
  uintptr_t top;  /* the stack's top (highest address) */
};
static struct painted g_main_stack;
static struct painted g_threads[MONITOR_MAX_THREADS];
static int g_n_threads;

/* Where the allocations after init come from: the calling function's library and symbol. */
#define MONITOR_MAX_CALLERS 32
static void *g_caller[MONITOR_MAX_CALLERS];
static long g_caller_count[MONITOR_MAX_CALLERS];
static int g_n_callers;
static pthread_mutex_t g_caller_lock = PTHREAD_MUTEX_INITIALIZER;

static void note_caller(void *caller) {
  pthread_mutex_lock(&g_caller_lock);
  int i = 0;
  while (i < g_n_callers && g_caller[i] != caller) ++i;
  if (i == g_n_callers && g_n_callers < MONITOR_MAX_CALLERS) g_caller[g_n_callers++] = caller;
  if (i < g_n_callers) ++g_caller_count[i];
  pthread_mutex_unlock(&g_caller_lock);
}

static void count(size_t bytes, void *caller) {
  if (!g_after_init) {
    __atomic_add_fetch(&g_init_allocations, 1, __ATOMIC_RELAXED);
    return;
  }
  __atomic_add_fetch(&g_loop_allocations, 1, __ATOMIC_RELAXED);
  __atomic_add_fetch(&g_loop_bytes, bytes, __ATOMIC_RELAXED);
  if (gettid() == g_main_tid) ++g_loop_allocations_main;
  note_caller(caller);
}
#define COUNT(bytes) count((bytes), __builtin_return_address(0))

void *malloc(size_t size) {
  COUNT(size);
  return __libc_malloc(size);
}
void *calloc(size_t n, size_t size) {
  COUNT(n * size);
  return __libc_calloc(n, size);
}
void *realloc(void *p, size_t size) {
  COUNT(size);
  return __libc_realloc(p, size);
}
void *memalign(size_t alignment, size_t size) {
  COUNT(size);
  return __libc_memalign(alignment, size);
}
void *aligned_alloc(size_t alignment, size_t size) {
  COUNT(size);
  return __libc_memalign(alignment, size);
}
int posix_memalign(void **out, size_t alignment, size_t size) {
  COUNT(size);
  *out = __libc_memalign(alignment, size);
  return *out ? 0 : 12; /* ENOMEM */
}
void free(void *p) { __libc_free(p); }
/* C++'s operator new and new[] (Itanium ABI names), so that the caller counted is the code that
 * said `new`, not libstdc++. Out of memory: abort (a monitor build, not a product). */
void *_Znwm(size_t size);
void *_Znam(size_t size);
void *_Znwm(size_t size) {
  COUNT(size);
  void *p = __libc_malloc(size ? size : 1);
  if (!p) abort();
  return p;
}
void *_Znam(size_t size) {
  COUNT(size);
  void *p = __libc_malloc(size ? size : 1);
  if (!p) abort();
  return p;
}

static void paint(uint64_t *low, size_t bytes) {
  for (size_t i = 0; i < bytes / sizeof(uint64_t); ++i) low[i] = MONITOR_PATTERN;
}

/* The deepest use: the lowest word that no longer holds the pattern, as bytes below the top. */
static size_t high_water(const struct painted *s) {
  const size_t n = s->bytes / sizeof(uint64_t);
  size_t i = 0;
  while (i < n && s->low[i] == MONITOR_PATTERN) ++i;
  return (size_t)(s->top - (uintptr_t)(s->low + i));
}

static uintptr_t main_stack_top(void) {
  FILE *maps = fopen("/proc/self/maps", "r");
  char line[512];
  uintptr_t top = 0;
  while (maps && fgets(line, sizeof line, maps)) {
    unsigned long lo, hi;
    if (strstr(line, "[stack]") && sscanf(line, "%lx-%lx", &lo, &hi) == 2) top = hi;
  }
  if (maps) fclose(maps);
  return top;
}

/* Paints MONITOR_MAIN_PAINT_BYTES below its own frame: the pages are the main stack's, touched the
 * ordinary way (a local array), so the kernel grows the stack over them. */
__attribute__((noinline)) static void paint_main_stack(void) {
  volatile uint64_t area[MONITOR_MAIN_PAINT_BYTES / sizeof(uint64_t)];
  paint((uint64_t *)area, sizeof area);
  g_main_stack.low = (uint64_t *)area;
  g_main_stack.bytes = sizeof area;
  __asm__ volatile("" ::: "memory");
}

__attribute__((constructor)) static void monitor_start(void) {
  g_main_tid = gettid();
  paint_main_stack();
  g_main_stack.top = main_stack_top();
  if (g_main_stack.top == 0) g_main_stack.top = (uintptr_t)(g_main_stack.low + g_main_stack.bytes / sizeof(uint64_t));
}

typedef int (*pthread_create_fn)(pthread_t *, const pthread_attr_t *, void *(*)(void *), void *);

/* Every other thread on a painted stack of the monitor's own (kept mapped until exit). */
int pthread_create(pthread_t *thread, const pthread_attr_t *attr, void *(*start)(void *), void *arg) {
  static pthread_create_fn real;
  if (!real) *(void **)&real = dlsym(RTLD_NEXT, "pthread_create"); /* POSIX: dlsym to a function */
  if (g_n_threads >= MONITOR_MAX_THREADS) return real(thread, attr, start, arg);
  void *stack = mmap(NULL, MONITOR_THREAD_STACK_BYTES, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_STACK,
                     -1, 0);
  if (stack == MAP_FAILED) return real(thread, attr, start, arg);
  paint(stack, MONITOR_THREAD_STACK_BYTES);
  pthread_attr_t mine;
  pthread_attr_init(&mine);
  int detach = PTHREAD_CREATE_JOINABLE;
  if (attr) pthread_attr_getdetachstate(attr, &detach);
  pthread_attr_setdetachstate(&mine, detach);
  pthread_attr_setstack(&mine, stack, MONITOR_THREAD_STACK_BYTES);
  struct painted *p = &g_threads[g_n_threads++];
  p->low = stack;
  p->bytes = MONITOR_THREAD_STACK_BYTES;
  p->top = (uintptr_t)stack + MONITOR_THREAD_STACK_BYTES;
  const int rc = real(thread, &mine, start, arg);
  pthread_attr_destroy(&mine);
  return rc;
}

/* Markers for the instruction counter: empty, not inlined, exported; the asm keeps each distinct. */
__attribute__((noinline, used, visibility("default"))) void wakesteer_monitor_handle_begin(void) {
  __asm__ volatile("" ::: "memory");
}
__attribute__((noinline, used, visibility("default"))) void wakesteer_monitor_handle_end_decision(void) {
  __asm__ volatile("nop" ::: "memory");
}
__attribute__((noinline, used, visibility("default"))) void wakesteer_monitor_handle_end_other(void) {
  __asm__ volatile("nop\n nop" ::: "memory");
}

static void end_of_init(void) {
  const struct mallinfo2 mi = mallinfo2();
  g_heap_in_use_at_init = mi.uordblks + mi.hblkhd;
  g_heap_arena_at_init = mi.arena + mi.hblkhd;
  g_after_init = 1;
}

typedef int (*handle_fn)(lcm_t *, int);
typedef int (*publish_fn)(lcm_t *, const char *, const void *, unsigned int);

int lcm_handle_timeout(lcm_t *lcm, int timeout_millis) {
  static handle_fn real;
  if (!real) *(void **)&real = dlsym(RTLD_NEXT, "lcm_handle_timeout");
  if (!g_after_init) end_of_init();
  const int rc = real(lcm, timeout_millis);
  if (rc > 0) ++g_handled;
  return rc;
}

/* Every subscription's handler runs between the markers: the instructions of one handled message
 * are the controller's own (decoding, checks, control, publishing), without LCM's queueing, whose
 * locks the receive thread contends for at moments the host's timing decides. */
#define MONITOR_MAX_SUBSCRIPTIONS 16
struct wrapped_handler {
  lcm_msg_handler_t handler;
  void *userdata;
};
static struct wrapped_handler g_handlers[MONITOR_MAX_SUBSCRIPTIONS];
static int g_n_handlers;

static void marked_handler(const lcm_recv_buf_t *rbuf, const char *channel, void *userdata) {
  const struct wrapped_handler *w = userdata;
  g_published_yaw = 0;
  wakesteer_monitor_handle_begin();
  w->handler(rbuf, channel, w->userdata);
  if (g_published_yaw) {
    ++g_decisions;
    wakesteer_monitor_handle_end_decision();
  } else {
    wakesteer_monitor_handle_end_other();
  }
}

typedef lcm_subscription_t *(*subscribe_fn)(lcm_t *, const char *, lcm_msg_handler_t, void *);

lcm_subscription_t *lcm_subscribe(lcm_t *lcm, const char *channel, lcm_msg_handler_t handler, void *userdata) {
  static subscribe_fn real;
  if (!real) *(void **)&real = dlsym(RTLD_NEXT, "lcm_subscribe");
  if (g_n_handlers >= MONITOR_MAX_SUBSCRIPTIONS) return real(lcm, channel, handler, userdata);
  struct wrapped_handler *w = &g_handlers[g_n_handlers++];
  w->handler = handler;
  w->userdata = userdata;
  return real(lcm, channel, marked_handler, w);
}

int lcm_publish(lcm_t *lcm, const char *channel, const void *data, unsigned int datalen) {
  static publish_fn real;
  if (!real) *(void **)&real = dlsym(RTLD_NEXT, "lcm_publish");
  if (strcmp(channel, WAKESTEER_CHANNEL_YAW_CMD) == 0) {
    g_published_yaw = 1;
    if (datalen >= YAW_CMD_T_OFFSET + 8 && g_n_decision_times < MONITOR_MAX_DECISIONS) {
      const unsigned char *bytes = data;
      const uint64_t t_bits = big_endian(bytes + YAW_CMD_T_OFFSET, 8);
      double t_s;
      memcpy(&t_s, &t_bits, sizeof t_s);
      g_decision_env[g_n_decision_times] = (int32_t)big_endian(bytes + YAW_CMD_ENV_OFFSET, 4);
      g_decision_t_s[g_n_decision_times++] = t_s;
    }
  }
  return real(lcm, channel, data, datalen);
}

__attribute__((destructor)) static void monitor_report(void) {
  const char *path = getenv("WAKESTEER_MONITOR_REPORT");
  if (!path || !*path) return;
  FILE *out = fopen(path, "w");
  if (!out) return;
  fprintf(out, "{\"heap\": {\"in_use_at_end_of_init_bytes\": %zu, \"arena_at_end_of_init_bytes\": %zu, "
               "\"allocations_in_init\": %ld, \"allocations_after_init\": %ld, "
               "\"allocations_after_init_main_thread\": %ld, \"bytes_allocated_after_init\": %zu}, ",
          g_heap_in_use_at_init, g_heap_arena_at_init, g_init_allocations, g_loop_allocations,
          g_loop_allocations_main, g_loop_bytes);
  fprintf(out, "\"allocations_after_init_by_caller\": [");
  for (int i = 0; i < g_n_callers; ++i) {
    Dl_info where;
    const int found = dladdr(g_caller[i], &where);
    const char *lib = found && where.dli_fname ? strrchr(where.dli_fname, '/') : NULL;
    fprintf(out, "%s{\"library\": \"%s\", \"function\": \"%s\", \"offset\": \"0x%lx\", \"allocations\": %ld}",
            i ? ", " : "", lib ? lib + 1 : "?", found && where.dli_sname ? where.dli_sname : "?",
            found ? (unsigned long)((uintptr_t)g_caller[i] - (uintptr_t)where.dli_fbase) : 0ul, g_caller_count[i]);
  }
  fprintf(out, "], ");
  fprintf(out, "\"stacks\": [{\"thread\": \"main\", \"high_water_bytes\": %zu, \"painted_bytes\": %zu, "
               "\"painted_from_top_bytes\": %zu}",
          high_water(&g_main_stack), g_main_stack.bytes,
          (size_t)(g_main_stack.top - (uintptr_t)g_main_stack.low));
  for (int i = 0; i < g_n_threads; ++i)
    fprintf(out, ", {\"thread\": \"other-%d\", \"high_water_bytes\": %zu, \"painted_bytes\": %zu, "
                 "\"painted_from_top_bytes\": %zu}",
            i + 1, high_water(&g_threads[i]), g_threads[i].bytes, g_threads[i].bytes);
  fprintf(out, "], \"messages_handled\": %ld, \"decisions\": %ld, \"decision_env\": [", g_handled, g_decisions);
  for (long i = 0; i < g_n_decision_times; ++i) fprintf(out, "%s%d", i ? ", " : "", (int)g_decision_env[i]);
  fprintf(out, "], \"decision_t_s\": [");
  for (long i = 0; i < g_n_decision_times; ++i) fprintf(out, "%s%.17g", i ? ", " : "", g_decision_t_s[i]);
  fprintf(out, "]}\n");
  fclose(out);
}
