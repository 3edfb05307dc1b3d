// Structural checks of decoded WakeSteer messages, header-only, for the C++ types of lcm-gen
// (wakesteer_msgs::farm_measurements_t, ...) and the C types alike: the generated C and C++ types
// have the same field names, so each check is a template over the message type. Codes, ranges
// and rules: wakesteer_msgs/check.h. No allocation, no exceptions.
//
//   wakesteer_msgs::farm_measurements_t msg;   // decoded by LCM
//   if (int rc = wakesteer_msgs::check::farm_measurements(msg)) { drop(rc); }
#ifndef WAKESTEER_MSGS_CHECK_HPP
#define WAKESTEER_MSGS_CHECK_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "wakesteer_msgs/check.h"   // codes and the constants of the generated C headers

namespace wakesteer_msgs {
namespace check {

// Number of elements of a fixed-length message array: the maximum, straight from the type.
template <class T, std::size_t N>
constexpr std::int32_t extent(const T (&)[N]) { return static_cast<std::int32_t>(N); }

// Finite and in [lo, hi].
inline int value(double x, double lo, double hi)
{
    if (!std::isfinite(x)) return WAKESTEER_CHECK_NOT_FINITE;
    return (x < lo || x > hi) ? WAKESTEER_CHECK_OUT_OF_RANGE : WAKESTEER_CHECK_OK;
}
// A compass direction: finite and in [0, 360).
inline int direction(double x)
{
    const int rc = value(x, 0.0, 360.0);
    return (rc == WAKESTEER_CHECK_OK && x >= 360.0) ? WAKESTEER_CHECK_OUT_OF_RANGE : rc;
}
inline int offset(double x) { return value(x, -180.0, 180.0); }      // yaw offsets [deg]
inline int speed(double x) { return value(x, 0.0, 100.0); }          // wind speeds [m/s]
inline int intensity(double x) { return value(x, 0.0, 1.0); }        // TI [-]
inline int flags(std::int32_t bits, std::int32_t mask)
{
    return (bits & ~mask) ? WAKESTEER_CHECK_BAD_ENUM : WAKESTEER_CHECK_OK;
}
inline int count(std::int32_t n, std::int32_t lo, std::int32_t max)
{
    return (n < lo || n > max) ? WAKESTEER_CHECK_BAD_COUNT : WAKESTEER_CHECK_OK;
}

#define WAKESTEER_CHECK_RETURN(expr) \
    do { const int rc_ = (expr); if (rc_ != WAKESTEER_CHECK_OK) return rc_; } while (0)

// allow_env_all: env_id may be ENV_ALL (only sim_control_t CMD_CLOSE passes true)
template <class H>
int header(const H& h, bool allow_env_all = false)
{
    const bool env_ok = (h.env_id >= 0 && h.env_id < WAKESTEER_MSGS_HEADER_T_MAX_ENVS) ||
                        (allow_env_all && h.env_id == WAKESTEER_MSGS_HEADER_T_ENV_ALL);
    if (!env_ok || h.episode < 0 || h.seq < 0 ||
        !std::isfinite(h.t_s) || h.t_s < 0.0)
        return WAKESTEER_CHECK_BAD_HEADER;
    return WAKESTEER_CHECK_OK;
}

template <class H>
int origin(const H& h, std::int64_t run_id, std::int64_t current_episode)
{
    if (h.run_id != run_id) return WAKESTEER_CHECK_WRONG_RUN;
    return h.episode < current_episode ? WAKESTEER_CHECK_OLD_EPISODE : WAKESTEER_CHECK_OK;
}

template <class M>
int farm_measurements(const M& m)
{
    WAKESTEER_CHECK_RETURN(header(m.header));
    WAKESTEER_CHECK_RETURN(count(m.n_turbines, 1, extent(m.ws_mps)));
    for (std::int32_t i = 0; i < m.n_turbines; ++i) {
        const std::int32_t s = m.status[i];
        WAKESTEER_CHECK_RETURN(flags(s, WAKESTEER_MSGS_FARM_MEASUREMENTS_T_STATUS_MASK));
        if (!(s & WAKESTEER_MSGS_FARM_MEASUREMENTS_T_STATUS_WS_FAULT)) WAKESTEER_CHECK_RETURN(speed(m.ws_mps[i]));
        if (!(s & WAKESTEER_MSGS_FARM_MEASUREMENTS_T_STATUS_WD_FAULT)) WAKESTEER_CHECK_RETURN(direction(m.wd_deg[i]));
        if (!(s & WAKESTEER_MSGS_FARM_MEASUREMENTS_T_STATUS_YAW_FAULT)) {
            WAKESTEER_CHECK_RETURN(offset(m.yaw_offset_deg[i]));
            WAKESTEER_CHECK_RETURN(direction(m.nacelle_heading_deg[i]));
        }
        if (!(s & WAKESTEER_MSGS_FARM_MEASUREMENTS_T_STATUS_POWER_FAULT) && !std::isfinite(m.power_w[i]))
            return WAKESTEER_CHECK_NOT_FINITE;
    }
    return WAKESTEER_CHECK_OK;
}

template <class M>
int inflow_truth(const M& m)
{
    WAKESTEER_CHECK_RETURN(header(m.header));
    WAKESTEER_CHECK_RETURN(speed(m.ws_mps));
    WAKESTEER_CHECK_RETURN(direction(m.wd_deg));
    return intensity(m.ti);
}

template <class M>
int inflow_estimate(const M& m)
{
    WAKESTEER_CHECK_RETURN(header(m.header));
    if (m.meas_seq < 0) return WAKESTEER_CHECK_BAD_HEADER;
    if (m.source == WAKESTEER_MSGS_INFLOW_ESTIMATE_T_SOURCE_CORRECTION) {  // (dws, dwd, dti)
        WAKESTEER_CHECK_RETURN(value(m.ws_mps, -20.0, 20.0));
        WAKESTEER_CHECK_RETURN(value(m.wd_deg, -45.0, 45.0));
        return value(m.ti, -0.5, 0.5);
    }
    if (m.source != WAKESTEER_MSGS_INFLOW_ESTIMATE_T_SOURCE_TRAINER &&
        m.source != WAKESTEER_MSGS_INFLOW_ESTIMATE_T_SOURCE_POLICY)
        return WAKESTEER_CHECK_BAD_ENUM;
    WAKESTEER_CHECK_RETURN(speed(m.ws_mps));
    WAKESTEER_CHECK_RETURN(direction(m.wd_deg));
    return intensity(m.ti);
}

template <class M>
int yaw_command(const M& m)
{
    WAKESTEER_CHECK_RETURN(header(m.header));
    if (m.meas_seq < 0) return WAKESTEER_CHECK_BAD_HEADER;
    if (m.mode < WAKESTEER_MSGS_YAW_COMMAND_T_MODE_GREEDY || m.mode > WAKESTEER_MSGS_YAW_COMMAND_T_MODE_HOLD)
        return WAKESTEER_CHECK_BAD_ENUM;
    WAKESTEER_CHECK_RETURN(count(m.n_turbines, 1, extent(m.yaw_offset_deg)));
    for (std::int32_t i = 0; i < m.n_turbines; ++i) {
        if (m.valid[i] != 0 && m.valid[i] != 1) return WAKESTEER_CHECK_BAD_ENUM;
        if (m.valid[i]) WAKESTEER_CHECK_RETURN(offset(m.yaw_offset_deg[i]));
    }
    return WAKESTEER_CHECK_OK;
}

template <class M>
int yaw_rate_action(const M& m)
{
    WAKESTEER_CHECK_RETURN(header(m.header));
    if (m.meas_seq < 0) return WAKESTEER_CHECK_BAD_HEADER;
    if (!std::isfinite(m.period_s)) return WAKESTEER_CHECK_NOT_FINITE;
    if (m.period_s <= 0.0) return WAKESTEER_CHECK_OUT_OF_RANGE;
    WAKESTEER_CHECK_RETURN(count(m.n_turbines, 1, extent(m.yaw_rate_deg_per_s)));
    for (std::int32_t i = 0; i < m.n_turbines; ++i)
        if (!std::isfinite(m.yaw_rate_deg_per_s[i])) return WAKESTEER_CHECK_NOT_FINITE;
    return WAKESTEER_CHECK_OK;
}

template <class M>
int sim_control(const M& m)
{
    WAKESTEER_CHECK_RETURN(header(m.header, m.cmd == WAKESTEER_MSGS_SIM_CONTROL_T_CMD_CLOSE));
    switch (m.cmd) {
    case WAKESTEER_MSGS_SIM_CONTROL_T_CMD_CLOSE: return WAKESTEER_CHECK_OK;
    case WAKESTEER_MSGS_SIM_CONTROL_T_CMD_SNAPSHOT: return WAKESTEER_CHECK_OK;  // reads header and cmd only
    case WAKESTEER_MSGS_SIM_CONTROL_T_CMD_STEP: return m.n_steps >= 1 ? WAKESTEER_CHECK_OK : WAKESTEER_CHECK_BAD_COUNT;
    case WAKESTEER_MSGS_SIM_CONTROL_T_CMD_RESET: break;
    case WAKESTEER_MSGS_SIM_CONTROL_T_CMD_FAILURE:  // the simulator checks turbine and magnitude for its farm
        if (m.failure_kind < WAKESTEER_MSGS_SIM_CONTROL_T_FAILURE_CLEAR ||
            m.failure_kind > WAKESTEER_MSGS_SIM_CONTROL_T_FAILURE_SILENT)
            return WAKESTEER_CHECK_BAD_ENUM;
        if (m.failure_turbine < 0 || m.failure_turbine >= WAKESTEER_MSGS_SIM_CONTROL_T_MAX_TURBINES)
            return WAKESTEER_CHECK_BAD_COUNT;
        WAKESTEER_CHECK_RETURN(value(m.failure_t_start_s, 0.0, HUGE_VAL));
        WAKESTEER_CHECK_RETURN(value(m.failure_duration_s, 0.0, HUGE_VAL));
        return std::isfinite(m.failure_magnitude) ? WAKESTEER_CHECK_OK : WAKESTEER_CHECK_NOT_FINITE;
    default: return WAKESTEER_CHECK_BAD_ENUM;
    }
    if (m.scenario_id < 0) return WAKESTEER_CHECK_BAD_ENUM;
    if (m.field < 0 && m.field != WAKESTEER_MSGS_SIM_CONTROL_T_FIELD_OF_SEED) return WAKESTEER_CHECK_OUT_OF_RANGE;
    WAKESTEER_CHECK_RETURN(count(m.scenario_spec_len, 0, extent(m.scenario_spec)));
    if (m.scenario_spec_len > 0 && m.scenario_id != WAKESTEER_MSGS_SIM_CONTROL_T_SCENARIO_CONSTANT)
        return WAKESTEER_CHECK_BAD_ENUM;  // a spec and a scenario id: which one?
    for (std::int32_t i = 0; i < m.scenario_spec_len; ++i)
        if (m.scenario_spec[i] < 32 || m.scenario_spec[i] > 126) return WAKESTEER_CHECK_OUT_OF_RANGE;
    WAKESTEER_CHECK_RETURN(speed(m.ws_mps));
    WAKESTEER_CHECK_RETURN(direction(m.wd_deg));
    WAKESTEER_CHECK_RETURN(intensity(m.ti));
    WAKESTEER_CHECK_RETURN(value(m.duration_s, 0.0, HUGE_VAL));
    WAKESTEER_CHECK_RETURN(count(m.n_turbines, 0, extent(m.yaw_offset_init_deg)));
    for (std::int32_t i = 0; i < m.n_turbines; ++i) WAKESTEER_CHECK_RETURN(offset(m.yaw_offset_init_deg[i]));
    return WAKESTEER_CHECK_OK;
}

template <class M>
int sim_state(const M& m)
{
    WAKESTEER_CHECK_RETURN(header(m.header));
    if (m.ack_seq < -1 || m.meas_seq < -1 || m.step < 0 || m.n_late_cmds < 0 || m.n_rejected_cmds < 0)
        return WAKESTEER_CHECK_OUT_OF_RANGE;
    if (m.ack_cmd < 0 || m.ack_cmd > WAKESTEER_MSGS_SIM_CONTROL_T_CMD_FAILURE ||
        m.state < WAKESTEER_MSGS_SIM_STATE_T_STATE_IDLE || m.state > WAKESTEER_MSGS_SIM_STATE_T_STATE_CLOSED ||
        m.error < WAKESTEER_MSGS_SIM_STATE_T_ERR_NONE || m.error > WAKESTEER_MSGS_SIM_STATE_T_ERR_TIMEOUT)
        return WAKESTEER_CHECK_BAD_ENUM;
    if (!std::isfinite(m.dt_s)) return WAKESTEER_CHECK_NOT_FINITE;
    if (m.dt_s <= 0.0) return WAKESTEER_CHECK_OUT_OF_RANGE;
    return count(m.n_turbines, 1, WAKESTEER_MSGS_FARM_MEASUREMENTS_T_MAX_TURBINES);
}

template <class M>
int controller_status(const M& m)
{
    WAKESTEER_CHECK_RETURN(header(m.header));
    if (m.mode < WAKESTEER_MSGS_YAW_COMMAND_T_MODE_GREEDY || m.mode > WAKESTEER_MSGS_YAW_COMMAND_T_MODE_HOLD ||
        m.inflow_source < WAKESTEER_MSGS_CONTROLLER_STATUS_T_INFLOW_NONE ||
        m.inflow_source > WAKESTEER_MSGS_CONTROLLER_STATUS_T_INFLOW_MEASURED)
        return WAKESTEER_CHECK_BAD_ENUM;
    WAKESTEER_CHECK_RETURN(flags(m.fallback_flags, WAKESTEER_MSGS_CONTROLLER_STATUS_T_FALLBACK_MASK));
    if (m.last_reject_reason < WAKESTEER_CHECK_OK || m.last_reject_reason > WAKESTEER_CHECK_NULL)
        return WAKESTEER_CHECK_BAD_ENUM;
    if (m.cmd_seq < 0 || m.n_solves < 0 || m.last_solve_evals < 0 || m.n_deadline_misses < 0 ||
        m.n_rejected_meas < 0 || m.n_rejected_truth < 0 || m.n_rejected_inflow < 0 || m.n_rejected_action < 0)
        return WAKESTEER_CHECK_OUT_OF_RANGE;
    WAKESTEER_CHECK_RETURN(value(m.last_solve_time_ms, 0.0, HUGE_VAL));
    WAKESTEER_CHECK_RETURN(value(m.mpc_ws_mps, 0.0, 100.0));
    WAKESTEER_CHECK_RETURN(value(m.mpc_ti, 0.0, 1.0));
    WAKESTEER_CHECK_RETURN(direction(m.mpc_wd_deg));
    WAKESTEER_CHECK_RETURN(count(m.n_turbines, 0, extent(m.turbine_fault)));
    for (std::int32_t i = 0; i < m.n_turbines; ++i)
        WAKESTEER_CHECK_RETURN(flags(m.turbine_fault[i], WAKESTEER_MSGS_CONTROLLER_STATUS_T_TFAULT_MASK));
    return value(m.max_solve_time_ms, 0.0, HUGE_VAL);
}

template <class M>
int flow_snapshot(const M& m)
{
    WAKESTEER_CHECK_RETURN(header(m.header));
    if (m.ack_seq < 0) return WAKESTEER_CHECK_BAD_HEADER;
    const std::int32_t max = extent(m.ws_mps);
    WAKESTEER_CHECK_RETURN(count(m.nx, 1, max));
    WAKESTEER_CHECK_RETURN(count(m.ny, 1, max));
    const std::int32_t n = m.nx * m.ny;  // both <= MAX_POINTS here: no overflow
    WAKESTEER_CHECK_RETURN(count(n, 1, max));
    if (!std::isfinite(m.x0_m) || !std::isfinite(m.dx_m) || !std::isfinite(m.y0_m) ||
        !std::isfinite(m.dy_m) || !std::isfinite(m.z_m))
        return WAKESTEER_CHECK_NOT_FINITE;
    if (m.dx_m <= 0.0 || m.dy_m <= 0.0) return WAKESTEER_CHECK_OUT_OF_RANGE;
    for (std::int32_t k = 0; k < n; ++k) WAKESTEER_CHECK_RETURN(value(m.ws_mps[k], -20.0, 100.0));
    return WAKESTEER_CHECK_OK;
}

#undef WAKESTEER_CHECK_RETURN

}  // namespace check
}  // namespace wakesteer_msgs

#endif
