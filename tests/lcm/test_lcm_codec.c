/* ctest lcm_codec: every generated C type encodes and decodes to the same message, rejects
 * truncated and foreign bytes, and the checks of wakesteer_msgs/check.h accept the documented
 * maxima and reject what lies beyond them (flow_snapshot_t: nx, ny, nx * ny <= MAX_POINTS). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "msg_table.h"
#include "test_check.h"
#include "wakesteer_msgs/check.h"

#define EXPECT_CODE(expr, code)                                                                       \
    do {                                                                                              \
        const int got_ = (expr);                                                                      \
        if (got_ != (code)) {                                                                         \
            fprintf(stderr, "%s:%d: FAILED: %s = %s, expected %s\n", __FILE__, __LINE__, #expr,        \
                    wakesteer_check_name(got_), wakesteer_check_name(code));                          \
            ++g_failures;                                                                               \
        }                                                                                             \
    } while (0)

enum {
    MAX_T = WAKESTEER_MSGS_FARM_MEASUREMENTS_T_MAX_TURBINES,
    MAX_P = WAKESTEER_MSGS_FLOW_SNAPSHOT_T_MAX_POINTS,
    OK = WAKESTEER_CHECK_OK
};

/* Bytes a message's fields take on the wire: LCM writes each field at its type's width. */
static size_t wire_size(const field_t *fields, int n)
{
    size_t bytes = 0;
    for (int k = 0; k < n; ++k)
        bytes += fields[k].kind == KIND_HEADER ? wire_size(header_fields, n_header_fields)
                                               : field_elem_size(fields[k].kind) * (size_t)(fields[k].len ? fields[k].len : 1);
    return bytes;
}

static void test_codec(const msg_type_t *t)
{
    void *a = calloc(1, t->size), *b = calloc(1, t->size);
    const int size = t->encoded_size(a);
    unsigned char *buf = malloc((size_t)size);
    /* The table covers every byte of the message: 8 bytes of fingerprint + the fields. */
    CHECK((size_t)size == 8 + wire_size(t->fields, t->n_fields));

    for (uint32_t salt = 1; salt <= 3; ++salt) {
        memset(a, 0, t->size);
        memset(b, 0, t->size);
        msg_fill_pattern(t, a, salt);
        CHECK(t->encode(buf, size, a) == size);
        CHECK(t->decode(buf, size, b) == size);
        CHECK(memcmp(a, b, t->size) == 0);
        CHECK(t->encode(buf, size - 1, a) < 0); /* no room: encode refuses */
    }
    /* Truncated at every length: decode returns an error, never reads past maxlen. */
    int truncated_ok = 1;
    for (int n = 0; n < size; ++n) {
        unsigned char *cut = malloc(n ? (size_t)n : 1); /* exact-size copy, so ASan sees overreads */
        memcpy(cut, buf, (size_t)n);
        truncated_ok &= t->decode(cut, n, b) < 0;
        free(cut);
    }
    CHECK(truncated_ok);
    /* Foreign bytes: a flipped fingerprint, and every other type's bytes. */
    buf[3] ^= 0x5a;
    CHECK(t->decode(buf, size, b) < 0);
    for (int j = 0; j < n_msg_types; ++j) {
        const msg_type_t *o = &msg_types[j];
        if (o == t) continue;
        CHECK(o->hash() != t->hash());
        void *m = calloc(1, o->size), *d = calloc(1, t->size);
        const int n = o->encoded_size(m);
        unsigned char *other = malloc((size_t)n);
        CHECK(o->encode(other, n, m) == n);
        CHECK(t->decode(other, n, d) < 0);
        free(other);
        free(d);
        free(m);
    }
    free(buf);
    free(b);
    free(a);
}

static wakesteer_msgs_header_t good_header(void)
{
    wakesteer_msgs_header_t h = {7, 3, 1, 42, 60.0};
    return h;
}

static void test_check_header(void)
{
    wakesteer_msgs_header_t h = good_header();
    EXPECT_CODE(wakesteer_check_header(&h), OK);
    h.env_id = WAKESTEER_MSGS_HEADER_T_MAX_ENVS - 1;
    EXPECT_CODE(wakesteer_check_header(&h), OK);
    h.env_id = WAKESTEER_MSGS_HEADER_T_MAX_ENVS;
    EXPECT_CODE(wakesteer_check_header(&h), WAKESTEER_CHECK_BAD_HEADER);
    h.env_id = WAKESTEER_MSGS_HEADER_T_ENV_ALL;
    EXPECT_CODE(wakesteer_check_header(&h), WAKESTEER_CHECK_BAD_HEADER);
    h = good_header(), h.seq = -1;
    EXPECT_CODE(wakesteer_check_header(&h), WAKESTEER_CHECK_BAD_HEADER);
    h = good_header(), h.episode = -1;
    EXPECT_CODE(wakesteer_check_header(&h), WAKESTEER_CHECK_BAD_HEADER);
    h = good_header(), h.t_s = NAN;
    EXPECT_CODE(wakesteer_check_header(&h), WAKESTEER_CHECK_BAD_HEADER);
    h = good_header(), h.t_s = -5.0;
    EXPECT_CODE(wakesteer_check_header(&h), WAKESTEER_CHECK_BAD_HEADER);

    h = good_header();
    EXPECT_CODE(wakesteer_check_origin(&h, 7, 1), OK);
    EXPECT_CODE(wakesteer_check_origin(&h, 7, 0), OK); /* newer episode: the env was reset */
    EXPECT_CODE(wakesteer_check_origin(&h, 8, 1), WAKESTEER_CHECK_WRONG_RUN);
    EXPECT_CODE(wakesteer_check_origin(&h, 7, 2), WAKESTEER_CHECK_OLD_EPISODE);
    EXPECT_CODE(wakesteer_check_farm_measurements(NULL), WAKESTEER_CHECK_NULL);
    CHECK(strcmp(wakesteer_check_name(WAKESTEER_CHECK_BAD_COUNT), "BAD_COUNT") == 0);
    CHECK(strcmp(wakesteer_check_name(99), "UNKNOWN") == 0);
}

static void good_meas(wakesteer_msgs_farm_measurements_t *m, int n)
{
    memset(m, 0, sizeof *m);
    m->header = good_header();
    m->n_turbines = n;
    for (int i = 0; i < MAX_T; ++i) {
        m->ws_mps[i] = 10.0;
        m->wd_deg[i] = 270.0;
        m->yaw_offset_deg[i] = 20.0;
        m->nacelle_heading_deg[i] = 250.0;
        m->power_w[i] = 6.849e6;
        m->status[i] = WAKESTEER_MSGS_FARM_MEASUREMENTS_T_STATUS_OK;
    }
}

static void test_check_measurements(void)
{
    wakesteer_msgs_farm_measurements_t m;
    good_meas(&m, 3);
    EXPECT_CODE(wakesteer_check_farm_measurements(&m), OK);
    m.ws_mps[3] = NAN; /* beyond n_turbines: ignored */
    EXPECT_CODE(wakesteer_check_farm_measurements(&m), OK);
    good_meas(&m, MAX_T);
    EXPECT_CODE(wakesteer_check_farm_measurements(&m), OK);
    m.n_turbines = MAX_T + 1;
    EXPECT_CODE(wakesteer_check_farm_measurements(&m), WAKESTEER_CHECK_BAD_COUNT);
    m.n_turbines = 0;
    EXPECT_CODE(wakesteer_check_farm_measurements(&m), WAKESTEER_CHECK_BAD_COUNT);
    m.n_turbines = -1;
    EXPECT_CODE(wakesteer_check_farm_measurements(&m), WAKESTEER_CHECK_BAD_COUNT);

    good_meas(&m, 3);
    m.ws_mps[1] = NAN;
    EXPECT_CODE(wakesteer_check_farm_measurements(&m), WAKESTEER_CHECK_NOT_FINITE);
    m.status[1] = WAKESTEER_MSGS_FARM_MEASUREMENTS_T_STATUS_WS_FAULT; /* flagged: NaN allowed */
    EXPECT_CODE(wakesteer_check_farm_measurements(&m), OK);
    m.status[1] |= 64; /* unknown bit */
    EXPECT_CODE(wakesteer_check_farm_measurements(&m), WAKESTEER_CHECK_BAD_ENUM);
    good_meas(&m, 3);
    m.wd_deg[2] = 360.0;
    EXPECT_CODE(wakesteer_check_farm_measurements(&m), WAKESTEER_CHECK_OUT_OF_RANGE);
    m.wd_deg[2] = 0.0;
    m.yaw_offset_deg[2] = -181.0;
    EXPECT_CODE(wakesteer_check_farm_measurements(&m), WAKESTEER_CHECK_OUT_OF_RANGE);
    m.status[2] = WAKESTEER_MSGS_FARM_MEASUREMENTS_T_STATUS_YAW_FAULT;
    EXPECT_CODE(wakesteer_check_farm_measurements(&m), OK);
    m.ws_mps[0] = -0.1;
    EXPECT_CODE(wakesteer_check_farm_measurements(&m), WAKESTEER_CHECK_OUT_OF_RANGE);
    good_meas(&m, 3);
    m.power_w[0] = INFINITY;
    EXPECT_CODE(wakesteer_check_farm_measurements(&m), WAKESTEER_CHECK_NOT_FINITE);
    good_meas(&m, 3);
    m.header.env_id = -1;
    EXPECT_CODE(wakesteer_check_farm_measurements(&m), WAKESTEER_CHECK_BAD_HEADER);
}

static void test_check_commands(void)
{
    wakesteer_msgs_yaw_command_t c;
    memset(&c, 0, sizeof c);
    c.header = good_header();
    c.mode = WAKESTEER_MSGS_YAW_COMMAND_T_MODE_MPC;
    c.n_turbines = MAX_T;
    for (int i = 0; i < MAX_T; ++i) c.yaw_offset_deg[i] = 25.0, c.valid[i] = 1;
    EXPECT_CODE(wakesteer_check_yaw_command(&c), OK);
    c.n_turbines = MAX_T + 1;
    EXPECT_CODE(wakesteer_check_yaw_command(&c), WAKESTEER_CHECK_BAD_COUNT);
    c.n_turbines = 2;
    c.yaw_offset_deg[1] = NAN;
    EXPECT_CODE(wakesteer_check_yaw_command(&c), WAKESTEER_CHECK_NOT_FINITE);
    c.valid[1] = 0; /* hold: value ignored */
    EXPECT_CODE(wakesteer_check_yaw_command(&c), OK);
    c.valid[1] = 2;
    EXPECT_CODE(wakesteer_check_yaw_command(&c), WAKESTEER_CHECK_BAD_ENUM);
    c.valid[1] = 1, c.yaw_offset_deg[1] = 0.0, c.mode = 5;
    EXPECT_CODE(wakesteer_check_yaw_command(&c), WAKESTEER_CHECK_BAD_ENUM);
    c.mode = WAKESTEER_MSGS_YAW_COMMAND_T_MODE_HOLD, c.meas_seq = -1;
    EXPECT_CODE(wakesteer_check_yaw_command(&c), WAKESTEER_CHECK_BAD_HEADER);

    wakesteer_msgs_yaw_rate_action_t r;
    memset(&r, 0, sizeof r);
    r.header = good_header();
    r.period_s = 10.0;
    r.n_turbines = MAX_T;
    r.yaw_rate_deg_per_s[MAX_T - 1] = -0.5;
    EXPECT_CODE(wakesteer_check_yaw_rate_action(&r), OK);
    r.n_turbines = MAX_T + 1;
    EXPECT_CODE(wakesteer_check_yaw_rate_action(&r), WAKESTEER_CHECK_BAD_COUNT);
    r.n_turbines = 1, r.period_s = 0.0;
    EXPECT_CODE(wakesteer_check_yaw_rate_action(&r), WAKESTEER_CHECK_OUT_OF_RANGE);

    wakesteer_msgs_inflow_estimate_t e = {good_header(), 42, WAKESTEER_MSGS_INFLOW_ESTIMATE_T_SOURCE_TRAINER, 10.0, 270.0, 0.07};
    EXPECT_CODE(wakesteer_check_inflow_estimate(&e), OK);
    e.source = 0;
    EXPECT_CODE(wakesteer_check_inflow_estimate(&e), WAKESTEER_CHECK_BAD_ENUM);
    e.source = WAKESTEER_MSGS_INFLOW_ESTIMATE_T_SOURCE_POLICY, e.ti = 1.5;
    EXPECT_CODE(wakesteer_check_inflow_estimate(&e), WAKESTEER_CHECK_OUT_OF_RANGE);

    wakesteer_msgs_inflow_truth_t u = {good_header(), 10.0, 359.9, 0.0};
    EXPECT_CODE(wakesteer_check_inflow_truth(&u), OK);
    u.wd_deg = -1.0;
    EXPECT_CODE(wakesteer_check_inflow_truth(&u), WAKESTEER_CHECK_OUT_OF_RANGE);
}

static void test_check_simulator(void)
{
    wakesteer_msgs_sim_control_t s;
    memset(&s, 0, sizeof s);
    s.header = good_header();
    s.cmd = WAKESTEER_MSGS_SIM_CONTROL_T_CMD_RESET;
    s.scenario_id = WAKESTEER_MSGS_SIM_CONTROL_T_SCENARIO_CONSTANT;
    s.ws_mps = 10.0, s.wd_deg = 270.0, s.ti = 0.07, s.duration_s = 1000.0;
    EXPECT_CODE(wakesteer_check_sim_control(&s), OK); /* n_turbines 0: all initial offsets 0 */
    s.n_turbines = MAX_T;
    EXPECT_CODE(wakesteer_check_sim_control(&s), OK);
    s.n_turbines = MAX_T + 1;
    EXPECT_CODE(wakesteer_check_sim_control(&s), WAKESTEER_CHECK_BAD_COUNT);
    s.n_turbines = 1, s.yaw_offset_init_deg[0] = 190.0;
    EXPECT_CODE(wakesteer_check_sim_control(&s), WAKESTEER_CHECK_OUT_OF_RANGE);
    s.yaw_offset_init_deg[0] = 0.0; /* a scenario spec: bounded, printable, with scenario 0 only */
    memcpy(s.scenario_spec, "wd-ramp:260:280:0:1000", 22), s.scenario_spec_len = 22;
    EXPECT_CODE(wakesteer_check_sim_control(&s), OK);
    s.scenario_spec_len = WAKESTEER_MSGS_SIM_CONTROL_T_MAX_SCENARIO_SPEC + 1;
    EXPECT_CODE(wakesteer_check_sim_control(&s), WAKESTEER_CHECK_BAD_COUNT);
    s.scenario_spec_len = 23; /* the byte after the spec is 0: not printable */
    EXPECT_CODE(wakesteer_check_sim_control(&s), WAKESTEER_CHECK_OUT_OF_RANGE);
    s.scenario_spec_len = 22, s.scenario_id = 1;
    EXPECT_CODE(wakesteer_check_sim_control(&s), WAKESTEER_CHECK_BAD_ENUM);
    s.scenario_spec_len = 0, s.scenario_id = 0;
    s.yaw_offset_init_deg[0] = 0.0, s.header.env_id = WAKESTEER_MSGS_HEADER_T_ENV_ALL;
    EXPECT_CODE(wakesteer_check_sim_control(&s), WAKESTEER_CHECK_BAD_HEADER); /* ENV_ALL: CLOSE only */
    s.cmd = WAKESTEER_MSGS_SIM_CONTROL_T_CMD_CLOSE;
    EXPECT_CODE(wakesteer_check_sim_control(&s), OK);
    s.header.env_id = 0, s.cmd = WAKESTEER_MSGS_SIM_CONTROL_T_CMD_STEP, s.n_steps = 0;
    EXPECT_CODE(wakesteer_check_sim_control(&s), WAKESTEER_CHECK_BAD_COUNT);
    s.n_steps = 12;
    EXPECT_CODE(wakesteer_check_sim_control(&s), OK);
    s.cmd = 0;
    EXPECT_CODE(wakesteer_check_sim_control(&s), WAKESTEER_CHECK_BAD_ENUM);
    s.cmd = WAKESTEER_MSGS_SIM_CONTROL_T_CMD_SNAPSHOT, s.n_steps = 0; /* reads header and cmd only */
    EXPECT_CODE(wakesteer_check_sim_control(&s), OK);
    s.header.env_id = WAKESTEER_MSGS_HEADER_T_ENV_ALL; /* a snapshot is of one env */
    EXPECT_CODE(wakesteer_check_sim_control(&s), WAKESTEER_CHECK_BAD_HEADER);
    s.header.env_id = 0, s.cmd = WAKESTEER_MSGS_SIM_CONTROL_T_CMD_FAILURE; /* a failure injection */
    s.failure_kind = WAKESTEER_MSGS_SIM_CONTROL_T_FAILURE_YAW_STUCK, s.failure_turbine = 1, s.failure_t_start_s = 600.0;
    EXPECT_CODE(wakesteer_check_sim_control(&s), OK);
    s.failure_kind = WAKESTEER_MSGS_SIM_CONTROL_T_FAILURE_SILENT + 1;
    EXPECT_CODE(wakesteer_check_sim_control(&s), WAKESTEER_CHECK_BAD_ENUM);
    s.failure_kind = WAKESTEER_MSGS_SIM_CONTROL_T_FAILURE_CLEAR, s.failure_turbine = MAX_T;
    EXPECT_CODE(wakesteer_check_sim_control(&s), WAKESTEER_CHECK_BAD_COUNT);
    s.failure_turbine = 0, s.failure_duration_s = -1.0;
    EXPECT_CODE(wakesteer_check_sim_control(&s), WAKESTEER_CHECK_OUT_OF_RANGE);
    s.failure_duration_s = 0.0, s.failure_magnitude = NAN;
    EXPECT_CODE(wakesteer_check_sim_control(&s), WAKESTEER_CHECK_NOT_FINITE);
    s.failure_magnitude = 0.0, s.cmd = WAKESTEER_MSGS_SIM_CONTROL_T_CMD_FAILURE + 1;
    EXPECT_CODE(wakesteer_check_sim_control(&s), WAKESTEER_CHECK_BAD_ENUM);
    s.cmd = -1;
    EXPECT_CODE(wakesteer_check_sim_control(&s), WAKESTEER_CHECK_BAD_ENUM);

    wakesteer_msgs_sim_state_t st;
    memset(&st, 0, sizeof st);
    st.header = good_header();
    st.ack_seq = -1, st.meas_seq = -1, st.dt_s = 5.0, st.n_turbines = 3;
    st.state = WAKESTEER_MSGS_SIM_STATE_T_STATE_IDLE;
    EXPECT_CODE(wakesteer_check_sim_state(&st), OK);
    st.state = WAKESTEER_MSGS_SIM_STATE_T_STATE_CLOSED + 1;
    EXPECT_CODE(wakesteer_check_sim_state(&st), WAKESTEER_CHECK_BAD_ENUM);
    st.state = WAKESTEER_MSGS_SIM_STATE_T_STATE_READY, st.n_turbines = MAX_T + 1;
    EXPECT_CODE(wakesteer_check_sim_state(&st), WAKESTEER_CHECK_BAD_COUNT);
    st.n_turbines = 3, st.ack_seq = 9, st.ack_cmd = WAKESTEER_MSGS_SIM_CONTROL_T_CMD_SNAPSHOT; /* its reply */
    EXPECT_CODE(wakesteer_check_sim_state(&st), OK);
    st.ack_cmd = WAKESTEER_MSGS_SIM_CONTROL_T_CMD_FAILURE + 1;
    EXPECT_CODE(wakesteer_check_sim_state(&st), WAKESTEER_CHECK_BAD_ENUM);

    wakesteer_msgs_controller_status_t c;
    memset(&c, 0, sizeof c);
    c.header = good_header();
    c.mode = WAKESTEER_MSGS_YAW_COMMAND_T_MODE_MPC;
    c.inflow_source = WAKESTEER_MSGS_CONTROLLER_STATUS_T_INFLOW_ESTIMATE;
    c.fallback_flags = WAKESTEER_MSGS_CONTROLLER_STATUS_T_FALLBACK_MASK;
    c.last_reject_reason = WAKESTEER_CHECK_STALE;
    EXPECT_CODE(wakesteer_check_controller_status(&c), OK);
    c.fallback_flags = 128;
    EXPECT_CODE(wakesteer_check_controller_status(&c), WAKESTEER_CHECK_BAD_ENUM);
    c.fallback_flags = 0, c.n_turbines = 3, c.turbine_fault[2] = WAKESTEER_MSGS_CONTROLLER_STATUS_T_TFAULT_MASK;
    EXPECT_CODE(wakesteer_check_controller_status(&c), OK);
    c.turbine_fault[2] = 128; /* an unknown fault bit */
    EXPECT_CODE(wakesteer_check_controller_status(&c), WAKESTEER_CHECK_BAD_ENUM);
    c.turbine_fault[2] = 0, c.n_turbines = MAX_T + 1;
    EXPECT_CODE(wakesteer_check_controller_status(&c), WAKESTEER_CHECK_BAD_COUNT);
    c.n_turbines = 0;
    c.fallback_flags = 0, c.n_rejected_meas = -1;
    EXPECT_CODE(wakesteer_check_controller_status(&c), WAKESTEER_CHECK_OUT_OF_RANGE);
    c.n_rejected_meas = 0, c.mpc_ws_mps = 10.0, c.mpc_wd_deg = 270.0, c.mpc_ti = 0.07;
    EXPECT_CODE(wakesteer_check_controller_status(&c), OK);
    c.mpc_wd_deg = 360.0;
    EXPECT_CODE(wakesteer_check_controller_status(&c), WAKESTEER_CHECK_OUT_OF_RANGE);
    c.mpc_wd_deg = 270.0, c.mpc_ti = NAN;
    EXPECT_CODE(wakesteer_check_controller_status(&c), WAKESTEER_CHECK_NOT_FINITE);
}

/* A valid nx x ny snapshot (64 x 64 = MAX_POINTS) with a slightly negative near-wake value. */
static void good_snapshot(wakesteer_msgs_flow_snapshot_t *f, int nx, int ny)
{
    memset(f, 0, sizeof *f);
    f->header = good_header();
    f->ack_seq = 41;
    f->nx = nx, f->ny = ny;
    f->x0_m = -500.0, f->dx_m = 40.0, f->y0_m = -600.0, f->dy_m = 20.0, f->z_m = 119.0;
    for (int k = 0; k < MAX_P; ++k) f->ws_mps[k] = 8.0 + 0.001 * k;
    f->ws_mps[1] = -0.4;
}

static void test_check_flow_snapshot(void)
{
    static wakesteer_msgs_flow_snapshot_t f; /* 32 kB: not on the stack */
    good_snapshot(&f, 64, 64);
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), OK);
    good_snapshot(&f, MAX_P, 1); /* one row of MAX_POINTS */
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), OK);
    good_snapshot(&f, 1, MAX_P);
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), OK);
    good_snapshot(&f, 1, 1);
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), OK);
    EXPECT_CODE(wakesteer_check_flow_snapshot(NULL), WAKESTEER_CHECK_NULL);

    /* Counts: each >= 1, each and the product <= MAX_POINTS. */
    good_snapshot(&f, MAX_P + 1, 1);
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_BAD_COUNT);
    good_snapshot(&f, 1, MAX_P + 1);
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_BAD_COUNT);
    good_snapshot(&f, 64, 65);
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_BAD_COUNT);
    good_snapshot(&f, MAX_P, MAX_P);
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_BAD_COUNT);
    good_snapshot(&f, 0, 64);
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_BAD_COUNT);
    good_snapshot(&f, 64, -1);
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_BAD_COUNT);
    good_snapshot(&f, -64, -64); /* product positive, counts not */
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_BAD_COUNT);

    /* Wind speeds: used entries finite and in [-20, 100]; unused ones ignored. */
    good_snapshot(&f, 10, 5);
    f.ws_mps[49] = NAN;
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_NOT_FINITE);
    f.ws_mps[49] = 8.0, f.ws_mps[50] = NAN, f.ws_mps[MAX_P - 1] = INFINITY; /* beyond nx * ny */
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), OK);
    f.ws_mps[0] = -INFINITY;
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_NOT_FINITE);
    f.ws_mps[0] = -20.0, f.ws_mps[1] = 100.0;
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), OK);
    f.ws_mps[0] = -20.5;
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_OUT_OF_RANGE);
    f.ws_mps[0] = 100.5;
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_OUT_OF_RANGE);

    /* Grid: spacings > 0, everything finite. */
    good_snapshot(&f, 64, 64);
    f.dx_m = 0.0;
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_OUT_OF_RANGE);
    f.dx_m = -40.0;
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_OUT_OF_RANGE);
    f.dx_m = NAN;
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_NOT_FINITE);
    f.dx_m = 40.0, f.dy_m = 0.0;
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_OUT_OF_RANGE);
    f.dy_m = INFINITY;
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_NOT_FINITE);
    good_snapshot(&f, 64, 64);
    f.x0_m = NAN;
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_NOT_FINITE);
    good_snapshot(&f, 64, 64);
    f.y0_m = -INFINITY;
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_NOT_FINITE);
    good_snapshot(&f, 64, 64);
    f.z_m = NAN;
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_NOT_FINITE);
    good_snapshot(&f, 64, 64);
    f.x0_m = -1e6, f.y0_m = 1e6, f.z_m = 0.0; /* any finite origin and height */
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), OK);

    /* Header and the quoted command. */
    good_snapshot(&f, 64, 64);
    f.ack_seq = -1;
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_BAD_HEADER);
    good_snapshot(&f, 64, 64);
    f.header.env_id = WAKESTEER_MSGS_HEADER_T_ENV_ALL;
    EXPECT_CODE(wakesteer_check_flow_snapshot(&f), WAKESTEER_CHECK_BAD_HEADER);
}

/* A snapshot survives the codec exactly, NaN/-0 in unused entries included, and is ~33 kB. */
static void test_flow_snapshot_codec(void)
{
    static wakesteer_msgs_flow_snapshot_t a, b;
    static unsigned char buf[40000];
    good_snapshot(&a, 64, 64);
    a.ws_mps[5] = -0.0;
    const int size = wakesteer_msgs_flow_snapshot_t_encoded_size(&a);
    CHECK(size == 8 + 36 + 8 + 2 * 4 + 5 * 8 + MAX_P * 8); /* 32868 bytes */
    CHECK(size < 65499); /* one unfragmented LCM UDP datagram (Linux) */
    CHECK(wakesteer_msgs_flow_snapshot_t_encode(buf, 0, (int)sizeof buf, &a) == size);
    memset(&b, 0, sizeof b); /* and the struct's padding, which decode does not write */
    CHECK(wakesteer_msgs_flow_snapshot_t_decode(buf, 0, size, &b) == size);
    CHECK(memcmp(&a, &b, sizeof a) == 0);
    CHECK(signbit(b.ws_mps[5]) && b.ws_mps[1] == -0.4);
    EXPECT_CODE(wakesteer_check_flow_snapshot(&b), OK);
    a.nx = MAX_P + 1; /* encodes (the count is just a field), decodes, fails its check */
    CHECK(wakesteer_msgs_flow_snapshot_t_encode(buf, 0, (int)sizeof buf, &a) == size);
    CHECK(wakesteer_msgs_flow_snapshot_t_decode(buf, 0, size, &b) == size);
    EXPECT_CODE(wakesteer_check_flow_snapshot(&b), WAKESTEER_CHECK_BAD_COUNT);
}

int main(void)
{
    /* Every per-turbine array has the same MAX_TURBINES, and it is the arrays' length; the two
     * others: flow_snapshot_t.ws_mps has MAX_POINTS, sim_control_t.scenario_spec MAX_SCENARIO_SPEC. */
    CHECK(WAKESTEER_MSGS_YAW_COMMAND_T_MAX_TURBINES == MAX_T);
    CHECK(WAKESTEER_MSGS_YAW_RATE_ACTION_T_MAX_TURBINES == MAX_T);
    CHECK(WAKESTEER_MSGS_SIM_CONTROL_T_MAX_TURBINES == MAX_T);
    CHECK(MAX_P == 4096);
    CHECK(n_msg_types == 10); /* a new type needs its checks below */
    for (int i = 0; i < n_msg_types; ++i) {
        const int is_flow = strcmp(msg_types[i].name, "flow_snapshot_t") == 0;
        for (int k = 0; k < msg_types[i].n_fields; ++k) {
            const field_t *f = &msg_types[i].fields[k];
            if (strcmp(f->name, "scenario_spec") == 0)
                CHECK(f->len == WAKESTEER_MSGS_SIM_CONTROL_T_MAX_SCENARIO_SPEC);
            else
                CHECK(f->len == 0 || f->len == (is_flow ? MAX_P : MAX_T));
        }
    }

    for (int i = 0; i < n_msg_types; ++i) test_codec(&msg_types[i]);
    test_check_header();
    test_check_measurements();
    test_check_commands();
    test_check_simulator();
    test_check_flow_snapshot();
    test_flow_snapshot_codec();
    if (g_failures) {
        fprintf(stderr, "%d check(s) failed\n", g_failures);
        return 1;
    }
    printf("lcm_codec: %d types OK\n", n_msg_types);
    return 0;
}
