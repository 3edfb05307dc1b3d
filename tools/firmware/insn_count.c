/* wakesteer-qemu-insn: a QEMU TCG plugin that counts the guest instructions the controller retires
 * per handled message, deterministically (the count of executed instructions, not time).
 *
 *   qemu-aarch64 -plugin libwakesteer-qemu-insn.so,out=FILE wakesteer-controller-monitor ...
 *
 * Every executed translation block adds its instruction count to its vCPU's (thread's) counter.
 * The firmware monitor (controller/firmware/monitor.c) brackets each subscription handler with
 * calls to wakesteer_monitor_handle_begin and _end_decision (a yaw command was published) or
 * _end_other; at each end the plugin writes one line "decision N" or "other N" to FILE: the
 * instructions that thread retired since its begin. Other threads (LCM's receive thread) are
 * counted apart and not in those lines; at exit "thread V N" per vCPU.
 *
 * The declarations below are the parts of QEMU's plugin API (include/qemu/qemu-plugin.h, API
 * version 1, QEMU 7.2) that this plugin uses; Debian ships the plugin-enabled qemu-user but not
 * that header. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef uint64_t qemu_plugin_id_t;
typedef struct qemu_info_t qemu_info_t;
struct qemu_plugin_tb;
struct qemu_plugin_insn;
enum qemu_plugin_cb_flags { QEMU_PLUGIN_CB_NO_REGS, QEMU_PLUGIN_CB_R_REGS, QEMU_PLUGIN_CB_RW_REGS };
typedef void (*qemu_plugin_udata_cb_t)(qemu_plugin_id_t id, void *userdata);
typedef void (*qemu_plugin_vcpu_udata_cb_t)(unsigned int vcpu_index, void *userdata);
typedef void (*qemu_plugin_vcpu_tb_trans_cb_t)(qemu_plugin_id_t id, struct qemu_plugin_tb *tb);
void qemu_plugin_register_vcpu_tb_trans_cb(qemu_plugin_id_t id, qemu_plugin_vcpu_tb_trans_cb_t cb);
void qemu_plugin_register_vcpu_tb_exec_cb(struct qemu_plugin_tb *tb, qemu_plugin_vcpu_udata_cb_t cb,
                                          enum qemu_plugin_cb_flags flags, void *userdata);
void qemu_plugin_register_vcpu_insn_exec_cb(struct qemu_plugin_insn *insn, qemu_plugin_vcpu_udata_cb_t cb,
                                            enum qemu_plugin_cb_flags flags, void *userdata);
void qemu_plugin_register_atexit_cb(qemu_plugin_id_t id, qemu_plugin_udata_cb_t cb, void *userdata);
size_t qemu_plugin_tb_n_insns(const struct qemu_plugin_tb *tb);
struct qemu_plugin_insn *qemu_plugin_tb_get_insn(const struct qemu_plugin_tb *tb, size_t idx);
uint64_t qemu_plugin_insn_vaddr(const struct qemu_plugin_insn *insn);
const char *qemu_plugin_insn_symbol(const struct qemu_plugin_insn *insn);

__attribute__((visibility("default"))) int qemu_plugin_version = 1;

#define MAX_VCPUS 64

enum marker { MARK_BEGIN, MARK_DECISION, MARK_OTHER };
static const char *const kMarkerSymbols[] = {"wakesteer_monitor_handle_begin", "wakesteer_monitor_handle_end_decision",
                                             "wakesteer_monitor_handle_end_other"};

static uint64_t g_insns[MAX_VCPUS];  /* retired instructions per vCPU */
static uint64_t g_begin[MAX_VCPUS];  /* the count at that vCPU's last begin marker */
static int g_open[MAX_VCPUS];        /* a begin without its end yet */
static FILE *g_out;

static void on_tb(unsigned int vcpu, void *n_insns) {
  if (vcpu < MAX_VCPUS) g_insns[vcpu] += (uint64_t)(uintptr_t)n_insns;
}

static void on_marker(unsigned int vcpu, void *which) {
  if (vcpu >= MAX_VCPUS) return;
  const enum marker m = (enum marker)(uintptr_t)which;
  if (m == MARK_BEGIN) {
    g_begin[vcpu] = g_insns[vcpu];
    g_open[vcpu] = 1;
  } else if (g_open[vcpu]) {
    fprintf(g_out, "%s %llu\n", m == MARK_DECISION ? "decision" : "other",
            (unsigned long long)(g_insns[vcpu] - g_begin[vcpu]));
    g_open[vcpu] = 0;
  }
}

static void on_translate(qemu_plugin_id_t id, struct qemu_plugin_tb *tb) {
  (void)id;
  const size_t n = qemu_plugin_tb_n_insns(tb);
  qemu_plugin_register_vcpu_tb_exec_cb(tb, on_tb, QEMU_PLUGIN_CB_NO_REGS, (void *)(uintptr_t)n);
  if (n == 0) return;
  /* A marker is entered by a call, so its first instruction starts a block. */
  struct qemu_plugin_insn *first = qemu_plugin_tb_get_insn(tb, 0);
  const char *symbol = qemu_plugin_insn_symbol(first);
  if (!symbol) return;
  for (uintptr_t m = 0; m < sizeof kMarkerSymbols / sizeof kMarkerSymbols[0]; ++m)
    if (strcmp(symbol, kMarkerSymbols[m]) == 0)
      qemu_plugin_register_vcpu_insn_exec_cb(first, on_marker, QEMU_PLUGIN_CB_NO_REGS, (void *)m);
}

static void on_exit_(qemu_plugin_id_t id, void *userdata) {
  (void)id;
  (void)userdata;
  for (int v = 0; v < MAX_VCPUS; ++v)
    if (g_insns[v]) fprintf(g_out, "thread %d %llu\n", v, (unsigned long long)g_insns[v]);
  fclose(g_out);
}

__attribute__((visibility("default"))) int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info,
                                                                int argc, char **argv) {
  (void)info;
  const char *out = NULL;
  for (int i = 0; i < argc; ++i)
    if (strncmp(argv[i], "out=", 4) == 0) out = argv[i] + 4;
  if (!out) {
    fprintf(stderr, "wakesteer-qemu-insn: give out=FILE\n");
    return -1;
  }
  g_out = fopen(out, "w");
  if (!g_out) {
    fprintf(stderr, "wakesteer-qemu-insn: cannot write %s\n", out);
    return -1;
  }
  qemu_plugin_register_vcpu_tb_trans_cb(id, on_translate);
  qemu_plugin_register_atexit_cb(id, on_exit_, NULL);
  return 0;
}
