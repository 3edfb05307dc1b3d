/* Field tables of the generated C message types: see msg_table.h. */
#include "msg_table.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "wakesteer_msgs/channels.h"
#include "wakesteer_msgs/check.h"

/* Per-type wrappers with one signature, so the table can hold them. */
#define CODEC(T, CHECK)                                                                         \
    static int T##_enc(void *b, int n, const void *m)                                           \
    {                                                                                           \
        return wakesteer_msgs_##T##_encode(b, 0, n, (const wakesteer_msgs_##T *)m);              \
    }                                                                                           \
    static int T##_dec(const void *b, int n, void *m)                                           \
    {                                                                                           \
        return wakesteer_msgs_##T##_decode(b, 0, n, (wakesteer_msgs_##T *)m);                    \
    }                                                                                           \
    static int T##_size(const void *m)                                                          \
    {                                                                                           \
        return wakesteer_msgs_##T##_encoded_size((const wakesteer_msgs_##T *)m);                 \
    }                                                                                           \
    static int T##_check(const void *m) { return wakesteer_check_##CHECK((const wakesteer_msgs_##T *)m); } \
    static int64_t T##_hash(void) { return __wakesteer_msgs_##T##_get_hash(); }

CODEC(header_t, header)
CODEC(farm_measurements_t, farm_measurements)
CODEC(inflow_truth_t, inflow_truth)
CODEC(inflow_estimate_t, inflow_estimate)
CODEC(yaw_command_t, yaw_command)
CODEC(yaw_rate_action_t, yaw_rate_action)
CODEC(sim_control_t, sim_control)
CODEC(sim_state_t, sim_state)
CODEC(controller_status_t, controller_status)
CODEC(flow_snapshot_t, flow_snapshot)

#define MEMBER(T, f) (((wakesteer_msgs_##T *)0)->f)
#define SCALAR(T, kind, f) {#f, kind, offsetof(wakesteer_msgs_##T, f), 0}
#define ARRAY(T, kind, f) \
    {#f, kind, offsetof(wakesteer_msgs_##T, f), (int)(sizeof(MEMBER(T, f)) / sizeof(MEMBER(T, f)[0]))}
#define HEADER(T) {"header", KIND_HEADER, offsetof(wakesteer_msgs_##T, header), 0}
#define COUNT(a) ((int)(sizeof(a) / sizeof((a)[0])))

const field_t header_fields[] = {
    SCALAR(header_t, KIND_I64, run_id), SCALAR(header_t, KIND_I32, env_id), SCALAR(header_t, KIND_I64, episode),
    SCALAR(header_t, KIND_I64, seq),    SCALAR(header_t, KIND_F64, t_s),
};
const int n_header_fields = COUNT(header_fields);

static const field_t farm_measurements_fields[] = {
    HEADER(farm_measurements_t),
    SCALAR(farm_measurements_t, KIND_I32, n_turbines),
    ARRAY(farm_measurements_t, KIND_F64, ws_mps),
    ARRAY(farm_measurements_t, KIND_F64, wd_deg),
    ARRAY(farm_measurements_t, KIND_F64, yaw_offset_deg),
    ARRAY(farm_measurements_t, KIND_F64, nacelle_heading_deg),
    ARRAY(farm_measurements_t, KIND_F64, power_w),
    ARRAY(farm_measurements_t, KIND_I32, status),
};
static const field_t inflow_truth_fields[] = {
    HEADER(inflow_truth_t),
    SCALAR(inflow_truth_t, KIND_F64, ws_mps),
    SCALAR(inflow_truth_t, KIND_F64, wd_deg),
    SCALAR(inflow_truth_t, KIND_F64, ti),
};
static const field_t inflow_estimate_fields[] = {
    HEADER(inflow_estimate_t),
    SCALAR(inflow_estimate_t, KIND_I64, meas_seq),
    SCALAR(inflow_estimate_t, KIND_I8, source),
    SCALAR(inflow_estimate_t, KIND_F64, ws_mps),
    SCALAR(inflow_estimate_t, KIND_F64, wd_deg),
    SCALAR(inflow_estimate_t, KIND_F64, ti),
};
static const field_t yaw_command_fields[] = {
    HEADER(yaw_command_t),
    SCALAR(yaw_command_t, KIND_I64, meas_seq),
    SCALAR(yaw_command_t, KIND_I8, mode),
    SCALAR(yaw_command_t, KIND_I32, n_turbines),
    ARRAY(yaw_command_t, KIND_F64, yaw_offset_deg),
    ARRAY(yaw_command_t, KIND_I8, valid),
};
static const field_t yaw_rate_action_fields[] = {
    HEADER(yaw_rate_action_t),
    SCALAR(yaw_rate_action_t, KIND_I64, meas_seq),
    SCALAR(yaw_rate_action_t, KIND_F64, period_s),
    SCALAR(yaw_rate_action_t, KIND_I32, n_turbines),
    ARRAY(yaw_rate_action_t, KIND_F64, yaw_rate_deg_per_s),
};
static const field_t sim_control_fields[] = {
    HEADER(sim_control_t),
    SCALAR(sim_control_t, KIND_I8, cmd),
    SCALAR(sim_control_t, KIND_I32, n_steps),
    SCALAR(sim_control_t, KIND_I64, seed),
    SCALAR(sim_control_t, KIND_I64, field),
    SCALAR(sim_control_t, KIND_I32, scenario_id),
    SCALAR(sim_control_t, KIND_F64, ws_mps),
    SCALAR(sim_control_t, KIND_F64, wd_deg),
    SCALAR(sim_control_t, KIND_F64, ti),
    SCALAR(sim_control_t, KIND_F64, duration_s),
    SCALAR(sim_control_t, KIND_I32, n_turbines),
    ARRAY(sim_control_t, KIND_F64, yaw_offset_init_deg),
    SCALAR(sim_control_t, KIND_I32, scenario_spec_len),
    ARRAY(sim_control_t, KIND_I8, scenario_spec),
    SCALAR(sim_control_t, KIND_I8, failure_kind),
    SCALAR(sim_control_t, KIND_I32, failure_turbine),
    SCALAR(sim_control_t, KIND_F64, failure_t_start_s),
    SCALAR(sim_control_t, KIND_F64, failure_duration_s),
    SCALAR(sim_control_t, KIND_F64, failure_magnitude),
};
static const field_t sim_state_fields[] = {
    HEADER(sim_state_t),
    SCALAR(sim_state_t, KIND_I64, ack_seq),
    SCALAR(sim_state_t, KIND_I8, ack_cmd),
    SCALAR(sim_state_t, KIND_I8, state),
    SCALAR(sim_state_t, KIND_I32, error),
    SCALAR(sim_state_t, KIND_I64, step),
    SCALAR(sim_state_t, KIND_I64, meas_seq),
    SCALAR(sim_state_t, KIND_F64, dt_s),
    SCALAR(sim_state_t, KIND_I32, n_turbines),
    SCALAR(sim_state_t, KIND_I64, n_late_cmds),
    SCALAR(sim_state_t, KIND_I64, n_rejected_cmds),
};
static const field_t controller_status_fields[] = {
    HEADER(controller_status_t),
    SCALAR(controller_status_t, KIND_I8, mode),
    SCALAR(controller_status_t, KIND_I8, inflow_source),
    SCALAR(controller_status_t, KIND_I32, fallback_flags),
    SCALAR(controller_status_t, KIND_I64, cmd_seq),
    SCALAR(controller_status_t, KIND_I64, n_solves),
    SCALAR(controller_status_t, KIND_I32, last_solve_evals),
    SCALAR(controller_status_t, KIND_F64, last_solve_time_ms),
    SCALAR(controller_status_t, KIND_F64, max_solve_time_ms),
    SCALAR(controller_status_t, KIND_I64, n_deadline_misses),
    SCALAR(controller_status_t, KIND_F64, mpc_ws_mps),
    SCALAR(controller_status_t, KIND_F64, mpc_wd_deg),
    SCALAR(controller_status_t, KIND_F64, mpc_ti),
    SCALAR(controller_status_t, KIND_I64, n_rejected_meas),
    SCALAR(controller_status_t, KIND_I64, n_rejected_truth),
    SCALAR(controller_status_t, KIND_I64, n_rejected_inflow),
    SCALAR(controller_status_t, KIND_I64, n_rejected_action),
    SCALAR(controller_status_t, KIND_I32, last_reject_reason),
    SCALAR(controller_status_t, KIND_I32, n_turbines),
    ARRAY(controller_status_t, KIND_I32, turbine_fault),
};
static const field_t flow_snapshot_fields[] = {
    HEADER(flow_snapshot_t),
    SCALAR(flow_snapshot_t, KIND_I64, ack_seq),
    SCALAR(flow_snapshot_t, KIND_I32, nx),
    SCALAR(flow_snapshot_t, KIND_I32, ny),
    SCALAR(flow_snapshot_t, KIND_F64, x0_m),
    SCALAR(flow_snapshot_t, KIND_F64, dx_m),
    SCALAR(flow_snapshot_t, KIND_F64, y0_m),
    SCALAR(flow_snapshot_t, KIND_F64, dy_m),
    SCALAR(flow_snapshot_t, KIND_F64, z_m),
    ARRAY(flow_snapshot_t, KIND_F64, ws_mps),
};

#define TYPE(T, fields, channel) \
    {#T, sizeof(wakesteer_msgs_##T), fields, COUNT(fields), channel, T##_enc, T##_dec, T##_size, T##_check, T##_hash}

const msg_type_t msg_types[] = {
    TYPE(header_t, header_fields, NULL),
    TYPE(farm_measurements_t, farm_measurements_fields, WAKESTEER_CHANNEL_MEAS),
    TYPE(inflow_truth_t, inflow_truth_fields, WAKESTEER_CHANNEL_TRUTH),
    TYPE(inflow_estimate_t, inflow_estimate_fields, WAKESTEER_CHANNEL_INFLOW_EST),
    TYPE(yaw_command_t, yaw_command_fields, WAKESTEER_CHANNEL_YAW_CMD),
    TYPE(yaw_rate_action_t, yaw_rate_action_fields, WAKESTEER_CHANNEL_YAW_RATE),
    TYPE(sim_control_t, sim_control_fields, WAKESTEER_CHANNEL_SIM_CTRL),
    TYPE(sim_state_t, sim_state_fields, WAKESTEER_CHANNEL_SIM_STATE),
    TYPE(controller_status_t, controller_status_fields, WAKESTEER_CHANNEL_CTRL_STATUS),
    TYPE(flow_snapshot_t, flow_snapshot_fields, WAKESTEER_CHANNEL_FLOW),
};
const int n_msg_types = COUNT(msg_types);

const msg_type_t *msg_type_find(const char *name)
{
    for (int i = 0; i < n_msg_types; ++i)
        if (strcmp(msg_types[i].name, name) == 0) return &msg_types[i];
    return NULL;
}

void *msg_header(const msg_type_t *t, void *msg)
{
    for (int k = 0; k < t->n_fields; ++k)
        if (t->fields[k].kind == KIND_HEADER) return (char *)msg + t->fields[k].offset;
    return NULL;
}

size_t field_elem_size(field_kind_t kind)
{
    switch (kind) {
    case KIND_I8: return 1;
    case KIND_I32: return 4;
    case KIND_I64: return 8;
    case KIND_F64: return 8;
    case KIND_HEADER: return sizeof(wakesteer_msgs_header_t);
    }
    return 0;
}

static void *elem(const field_t *f, const void *msg, int i)
{
    return (char *)msg + f->offset + (size_t)i * field_elem_size(f->kind);
}

double field_get_f64(const field_t *f, const void *msg, int i) { return *(const double *)elem(f, msg, i); }
void field_set_f64(const field_t *f, void *msg, int i, double v) { *(double *)elem(f, msg, i) = v; }

int64_t field_get_int(const field_t *f, const void *msg, int i)
{
    const void *p = elem(f, msg, i);
    switch (f->kind) {
    case KIND_I8: return *(const int8_t *)p;
    case KIND_I32: return *(const int32_t *)p;
    case KIND_I64: return *(const int64_t *)p;
    default: return 0;
    }
}

void field_set_int(const field_t *f, void *msg, int i, int64_t v)
{
    void *p = elem(f, msg, i);
    switch (f->kind) {
    case KIND_I8: *(int8_t *)p = (int8_t)v; break;
    case KIND_I32: *(int32_t *)p = (int32_t)v; break;
    case KIND_I64: *(int64_t *)p = v; break;
    default: break;
    }
}

static void print_element(FILE *out, const field_t *f, const void *msg, int i)
{
    if (f->kind != KIND_F64) {
        fprintf(out, "%lld", (long long)field_get_int(f, msg, i));
        return;
    }
    const double v = field_get_f64(f, msg, i);
    if (isnan(v))
        fputs("NaN", out);
    else if (isinf(v))
        fputs(v > 0 ? "Infinity" : "-Infinity", out);
    else
        fprintf(out, "%.17g", v);
}

static void print_fields(FILE *out, const field_t *fields, int n, const void *msg)
{
    fputc('{', out);
    for (int k = 0; k < n; ++k) {
        const field_t *f = &fields[k];
        fprintf(out, "%s\"%s\": ", k ? ", " : "", f->name);
        if (f->kind == KIND_HEADER) {
            print_fields(out, header_fields, n_header_fields, (const char *)msg + f->offset);
        } else if (f->len == 0) {
            print_element(out, f, msg, 0);
        } else {
            fputc('[', out);
            for (int i = 0; i < f->len; ++i) {
                if (i) fputs(", ", out);
                print_element(out, f, msg, i);
            }
            fputc(']', out);
        }
    }
    fputc('}', out);
}

void msg_print_json(FILE *out, const msg_type_t *t, const void *msg)
{
    print_fields(out, t->fields, t->n_fields, msg);
    fputc('\n', out);
}

static const field_t *find_field(const field_t *fields, int n, const char *name, size_t name_len)
{
    for (int k = 0; k < n; ++k)
        if (strlen(fields[k].name) == name_len && strncmp(fields[k].name, name, name_len) == 0) return &fields[k];
    return NULL;
}

/* Parse one number of field f's kind from s (up to ',' or the end); *end is set past it. */
static int parse_element(const field_t *f, void *msg, int i, const char *s, const char **end)
{
    char *e = NULL;
    errno = 0;
    if (f->kind == KIND_F64) {
        const double v = strtod(s, &e);
        if (e == s) return -1;
        field_set_f64(f, msg, i, v);
    } else {
        const long long v = strtoll(s, &e, 10);
        if (e == s || errno == ERANGE) return -1;
        if (f->kind == KIND_I8 && (v < INT8_MIN || v > INT8_MAX)) return -1;
        if (f->kind == KIND_I32 && (v < INT32_MIN || v > INT32_MAX)) return -1;
        field_set_int(f, msg, i, v);
    }
    *end = e;
    return (*e == ',' || *e == '\0') ? 0 : -1;
}

int msg_set_arg(const msg_type_t *t, void *msg, const char *arg, char *err, size_t err_len)
{
    const char *eq = strchr(arg, '=');
    if (!eq) {
        snprintf(err, err_len, "argument '%s' is not name=value", arg);
        return -1;
    }
    const field_t *fields = t->fields;
    int n = t->n_fields;
    const char *name = arg;
    void *base = msg;
    if (strncmp(arg, "header.", 7) == 0 && msg_header(t, msg)) {
        base = msg_header(t, msg);
        fields = header_fields;
        n = n_header_fields;
        name = arg + 7;
    }
    const field_t *f = find_field(fields, n, name, (size_t)(eq - name));
    if (!f || f->kind == KIND_HEADER) {
        snprintf(err, err_len, "%s has no field '%.*s'", t->name, (int)(eq - arg), arg);
        return -1;
    }
    const int max = f->len ? f->len : 1;
    const char *s = eq + 1;
    for (int i = 0;; ++i) {
        const char *end = NULL;
        if (i >= max || parse_element(f, base, i, s, &end) != 0) {
            snprintf(err, err_len, "bad value for %s: '%s' (%d value(s) of its type at most)", f->name, eq + 1, max);
            return -1;
        }
        if (*end == '\0') return 0;
        s = end + 1;
    }
}

static uint64_t next_random(uint64_t *state) /* xorshift64* */
{
    *state ^= *state >> 12;
    *state ^= *state << 25;
    *state ^= *state >> 27;
    return *state * 2685821657736338717ull;
}

static void fill_fields(const field_t *fields, int n, void *msg, uint64_t *state)
{
    for (int k = 0; k < n; ++k) {
        const field_t *f = &fields[k];
        if (f->kind == KIND_HEADER) {
            fill_fields(header_fields, n_header_fields, (char *)msg + f->offset, state);
            continue;
        }
        for (int i = 0; i < (f->len ? f->len : 1); ++i) {
            const uint64_t r = next_random(state);
            if (f->kind == KIND_F64) {
                const double unit = (double)(r >> 11) / 9007199254740992.0 - 0.5; /* [-0.5, 0.5) */
                field_set_f64(f, msg, i, unit * pow(10.0, (double)(r % 18) - 5.0));
            } else {
                field_set_int(f, msg, i, (int64_t)r); /* truncated to the field's width */
            }
        }
    }
}

void msg_fill_pattern(const msg_type_t *t, void *msg, uint32_t salt)
{
    uint64_t state = 0x9E3779B97F4A7C15ull ^ salt;
    fill_fields(t->fields, t->n_fields, msg, &state);
}
