// ctest lcm_cpp: the generated C++ types are the same messages as the C ones (fingerprint,
// constants, bytes), decoding them does not allocate, and check.hpp works on them.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <vector>

#include "msg_table.h"
#include "wakesteer_msgs/channels.h"
#include "wakesteer_msgs/check.hpp"
#include "wakesteer_msgs/controller_status_t.hpp"
#include "wakesteer_msgs/farm_measurements_t.hpp"
#include "wakesteer_msgs/flow_snapshot_t.hpp"
#include "wakesteer_msgs/header_t.hpp"
#include "wakesteer_msgs/inflow_estimate_t.hpp"
#include "wakesteer_msgs/inflow_truth_t.hpp"
#include "wakesteer_msgs/sim_control_t.hpp"
#include "wakesteer_msgs/sim_state_t.hpp"
#include "wakesteer_msgs/yaw_command_t.hpp"
#include "wakesteer_msgs/yaw_rate_action_t.hpp"

namespace ws = wakesteer_msgs;

// Count heap allocations, to show that decoding a message does none.
static long g_allocations = 0;
void* operator new(std::size_t n)
{
    ++g_allocations;
    if (void* p = std::malloc(n ? n : 1)) return p;
    throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

static int failures = 0;
#define EXPECT(cond)                                                                 \
    do {                                                                             \
        if (!(cond)) {                                                               \
            std::fprintf(stderr, "%s:%d: FAILED: %s\n", __FILE__, __LINE__, #cond); \
            ++failures;                                                              \
        }                                                                            \
    } while (0)

// C and C++ constants agree (the C++ ones are anonymous enums, one type per message: compare them
// through int; the C ones are macros of the same .lcm).
constexpr int kMaxTurbines = ws::farm_measurements_t::MAX_TURBINES;
static_assert(kMaxTurbines == WAKESTEER_MSGS_FARM_MEASUREMENTS_T_MAX_TURBINES, "");
static_assert(int(ws::yaw_command_t::MAX_TURBINES) == kMaxTurbines, "");
static_assert(int(ws::yaw_rate_action_t::MAX_TURBINES) == kMaxTurbines, "");
static_assert(int(ws::sim_control_t::MAX_TURBINES) == kMaxTurbines, "");
static_assert(ws::check::extent(ws::farm_measurements_t().ws_mps) == kMaxTurbines, "");
static_assert(ws::header_t::MAX_ENVS == WAKESTEER_MSGS_HEADER_T_MAX_ENVS, "");
static_assert(ws::farm_measurements_t::STATUS_MASK == WAKESTEER_MSGS_FARM_MEASUREMENTS_T_STATUS_MASK, "");
static_assert(ws::controller_status_t::FALLBACK_MASK == WAKESTEER_MSGS_CONTROLLER_STATUS_T_FALLBACK_MASK, "");
static_assert(ws::flow_snapshot_t::MAX_POINTS == WAKESTEER_MSGS_FLOW_SNAPSHOT_T_MAX_POINTS, "");
static_assert(ws::check::extent(ws::flow_snapshot_t().ws_mps) == ws::flow_snapshot_t::MAX_POINTS, "");
static_assert(ws::sim_control_t::CMD_SNAPSHOT == WAKESTEER_MSGS_SIM_CONTROL_T_CMD_SNAPSHOT, "");

// C fills and encodes a pattern; C++ decodes it, re-encodes it to the same bytes, and has the
// same fingerprint and type name.
template <class M>
static void same_as_c()
{
    const msg_type_t* t = msg_type_find(M::getTypeName());
    EXPECT(t != nullptr);
    if (!t) return;
    EXPECT(M::getHash() == t->hash());
    std::vector<unsigned char> c_msg(t->size), c_bytes, cpp_bytes;
    for (std::uint32_t salt = 1; salt <= 3; ++salt) {
        msg_fill_pattern(t, c_msg.data(), salt);
        c_bytes.assign(static_cast<std::size_t>(t->encoded_size(c_msg.data())), 0);
        const int n = static_cast<int>(c_bytes.size());
        EXPECT(t->encode(c_bytes.data(), n, c_msg.data()) == n);

        M m;
        const long before = g_allocations;
        EXPECT(m.decode(c_bytes.data(), 0, n) == n);
        EXPECT(g_allocations == before);  // fixed-length arrays: decoding never allocates
        EXPECT(m.getEncodedSize() == n);
        cpp_bytes.assign(c_bytes.size(), 0);
        EXPECT(m.encode(cpp_bytes.data(), 0, n) == n);
        EXPECT(cpp_bytes == c_bytes);
        EXPECT(m.decode(c_bytes.data(), 0, n - 1) < 0);  // truncated
    }
}

// LCM decodes doubles through int64_t pointers; built with strict aliasing, -O2/-O3 read back a
// value-initialised array's zeros instead of the decoded values (lcm_types/CMakeLists.txt turns
// strict aliasing off for everything that includes generated code). Read the fields directly.
static void decoded_doubles_are_seen()
{
    ws::yaw_command_t sent{};
    sent.n_turbines = 3;
    sent.yaw_offset_deg[0] = 10.0;
    sent.yaw_offset_deg[2] = -7.5;
    sent.header.t_s = 42.0;
    std::vector<unsigned char> bytes(static_cast<std::size_t>(sent.getEncodedSize()));
    const int n = static_cast<int>(bytes.size());
    EXPECT(sent.encode(bytes.data(), 0, n) == n);
    ws::yaw_command_t got{};  // zeros before the decode
    EXPECT(got.decode(bytes.data(), 0, n) == n);
    EXPECT(got.yaw_offset_deg[0] == 10.0);
    EXPECT(got.yaw_offset_deg[2] == -7.5);
    EXPECT(got.header.t_s == 42.0);
}

static void check_on_cpp_types()
{
    ws::farm_measurements_t m;
    std::memset(&m, 0, sizeof m);
    m.header.run_id = 1;
    m.n_turbines = ws::farm_measurements_t::MAX_TURBINES;
    for (int i = 0; i < m.n_turbines; ++i) {
        m.ws_mps[i] = 10.0;
        m.wd_deg[i] = 270.0;
        m.nacelle_heading_deg[i] = 270.0;
        m.power_w[i] = 6.849e6;
    }
    EXPECT(ws::check::farm_measurements(m) == WAKESTEER_CHECK_OK);
    m.n_turbines = ws::farm_measurements_t::MAX_TURBINES + 1;
    EXPECT(ws::check::farm_measurements(m) == WAKESTEER_CHECK_BAD_COUNT);
    m.n_turbines = 3;
    m.wd_deg[0] = std::nan("");
    EXPECT(ws::check::farm_measurements(m) == WAKESTEER_CHECK_NOT_FINITE);
    m.status[0] = ws::farm_measurements_t::STATUS_WD_FAULT;
    EXPECT(ws::check::farm_measurements(m) == WAKESTEER_CHECK_OK);
    EXPECT(ws::check::origin(m.header, 1, 0) == WAKESTEER_CHECK_OK);
    EXPECT(ws::check::origin(m.header, 2, 0) == WAKESTEER_CHECK_WRONG_RUN);

    ws::sim_control_t s;
    std::memset(&s, 0, sizeof s);
    s.header.env_id = ws::header_t::ENV_ALL;
    s.cmd = ws::sim_control_t::CMD_CLOSE;
    EXPECT(ws::check::sim_control(s) == WAKESTEER_CHECK_OK);
    s.cmd = ws::sim_control_t::CMD_SNAPSHOT;
    EXPECT(ws::check::sim_control(s) == WAKESTEER_CHECK_BAD_HEADER);  // ENV_ALL: CLOSE only
    s.header.env_id = 2;
    EXPECT(ws::check::sim_control(s) == WAKESTEER_CHECK_OK);
    s.cmd = ws::sim_control_t::CMD_FAILURE;
    s.failure_kind = ws::sim_control_t::FAILURE_TRIP;
    EXPECT(ws::check::sim_control(s) == WAKESTEER_CHECK_OK);
    s.failure_kind = -1;
    EXPECT(ws::check::sim_control(s) == WAKESTEER_CHECK_BAD_ENUM);
    s.cmd = ws::sim_control_t::CMD_FAILURE + 1;
    EXPECT(ws::check::sim_control(s) == WAKESTEER_CHECK_BAD_ENUM);
}

// A 32 x 128 snapshot: C++ encodes, C++ decodes without allocating, check.hpp and the C check
// agree on the C++ and the C struct, and the limits are enforced.
static void flow_snapshot_on_cpp_types()
{
    static ws::flow_snapshot_t f{}, g{};  // 32 kB each: not on the stack
    f.header.run_id = 3;
    f.header.seq = 7;
    f.header.t_s = 120.0;
    f.ack_seq = 12;
    f.nx = 32;
    f.ny = 128;
    f.x0_m = -378.0, f.dx_m = 50.0, f.y0_m = -700.0, f.dy_m = 11.0, f.z_m = 119.0;
    for (int j = 0; j < f.ny; ++j)
        for (int i = 0; i < f.nx; ++i) f.ws_mps[j * f.nx + i] = 10.0 - 0.05 * i + 0.01 * j;
    f.ws_mps[5] = -0.3;  // near wake
    EXPECT(ws::check::flow_snapshot(f) == WAKESTEER_CHECK_OK);

    std::vector<unsigned char> bytes(static_cast<std::size_t>(f.getEncodedSize()));
    const int n = static_cast<int>(bytes.size());
    EXPECT(n == 32868);
    EXPECT(f.encode(bytes.data(), 0, n) == n);
    const long before = g_allocations;
    EXPECT(g.decode(bytes.data(), 0, n) == n);
    EXPECT(g_allocations == before);
    EXPECT(g.nx == 32 && g.ny == 128 && g.dy_m == 11.0 && g.ws_mps[5] == -0.3);
    EXPECT(g.ws_mps[127 * 32 + 31] == f.ws_mps[127 * 32 + 31]);
    EXPECT(ws::check::flow_snapshot(g) == WAKESTEER_CHECK_OK);

    const msg_type_t* t = msg_type_find("flow_snapshot_t");
    EXPECT(t != nullptr);
    if (t) {
        std::vector<unsigned char> c_msg(t->size);
        EXPECT(t->decode(bytes.data(), n, c_msg.data()) == n);
        EXPECT(t->check(c_msg.data()) == WAKESTEER_CHECK_OK);
    }

    g.ny = 129;  // 32 * 129 > MAX_POINTS
    EXPECT(ws::check::flow_snapshot(g) == WAKESTEER_CHECK_BAD_COUNT);
    g.ny = 128, g.nx = ws::flow_snapshot_t::MAX_POINTS + 1;
    EXPECT(ws::check::flow_snapshot(g) == WAKESTEER_CHECK_BAD_COUNT);
    g.nx = 32, g.ws_mps[32 * 128 - 1] = std::nan("");
    EXPECT(ws::check::flow_snapshot(g) == WAKESTEER_CHECK_NOT_FINITE);
    g.nx = 31;  // that entry is now beyond nx * ny: ignored
    EXPECT(ws::check::flow_snapshot(g) == WAKESTEER_CHECK_OK);
    g.dx_m = 0.0;
    EXPECT(ws::check::flow_snapshot(g) == WAKESTEER_CHECK_OUT_OF_RANGE);
    g.dx_m = 50.0, g.ws_mps[0] = -21.0;
    EXPECT(ws::check::flow_snapshot(g) == WAKESTEER_CHECK_OUT_OF_RANGE);
}

int main()
{
    same_as_c<ws::header_t>();
    same_as_c<ws::farm_measurements_t>();
    same_as_c<ws::inflow_truth_t>();
    same_as_c<ws::inflow_estimate_t>();
    same_as_c<ws::yaw_command_t>();
    same_as_c<ws::yaw_rate_action_t>();
    same_as_c<ws::sim_control_t>();
    same_as_c<ws::sim_state_t>();
    same_as_c<ws::controller_status_t>();
    same_as_c<ws::flow_snapshot_t>();
    EXPECT(n_msg_types == 10);  // a new type needs a line above
    check_on_cpp_types();
    flow_snapshot_on_cpp_types();
    EXPECT(std::strcmp(WAKESTEER_CHANNEL_FLOW, "WAKESTEER_FLOW") == 0);
    EXPECT(std::strcmp(WAKESTEER_CHANNEL_MEAS, "WAKESTEER_MEAS") == 0);
    decoded_doubles_are_seen();
    if (failures) {
        std::fprintf(stderr, "%d check(s) failed\n", failures);
        return 1;
    }
    std::puts("lcm_cpp: C++ types match C, decode allocates nothing");
    return 0;
}
