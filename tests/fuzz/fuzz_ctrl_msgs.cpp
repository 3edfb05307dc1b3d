#include "fuzz_ctrl_msgs.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "wakesteer/angles.h"

namespace fuzz {
namespace ctrl_msgs {
namespace {

namespace msg = wakesteer_msgs;
using dlim = std::numeric_limits<double>;

template <class T, size_t N>
T pick(Rng &rng, const T (&values)[N]) {
  return values[rng.below(N)];
}

double compass(double deg) { return wakesteer::wrap360_deg(deg); }

int turbine(Rng &rng) { return static_cast<int>(rng.chance(0.9) ? rng.below(kTurbines) : rng.below(128)); }
int mutations(Rng &rng) { return 1 + static_cast<int>(rng.below(3)); }

msg::header_t header(const Plant &p, int env, int64_t seq, double t_s) { return {kRunId, env, p.episode, seq, t_s}; }

}  // namespace

msg::farm_measurements_t measurement(Rng &rng, Plant *p, int env, double yaw_limit_deg) {
  const bool behind = p->episode < p->controller_episode;
  // No seq left (a fuzzed measurement far ahead moved the plant to the top): a new episode numbers
  // from 0 again (the controller orders by episode first).
  const bool exhausted = p->seq == std::numeric_limits<int64_t>::max();
  if (exhausted) p->seq = -1;
  if (p->seq < 0 || behind || exhausted || (p->steps >= 80 && rng.chance(0.2))) {
    if (behind) p->episode = p->controller_episode;  // a fuzzed measurement moved the controller on
    else if (p->episode < kEpisodeCeiling) ++p->episode;
    p->t_s = 0.0;
    p->steps = 0;
    p->ws_mps = rng.uniform(3.0, 25.0);
    p->wd_deg = rng.uniform(0.0, 360.0);
    p->ti = rng.uniform(0.02, 0.3);
    for (double &y : p->yaw_deg)  // some beyond the controller's limit: it must clip
      y = std::clamp(rng.uniform(-1.3 * yaw_limit_deg, 1.3 * yaw_limit_deg), -90.0, 90.0);
  } else {
    p->t_s += kDtS;
  }
  ++p->seq;
  ++p->steps;
  p->ws_mps = std::clamp(p->ws_mps + rng.uniform(-0.3, 0.3), 3.0, 25.0);
  p->wd_deg = compass(p->wd_deg + rng.uniform(-1.0, 1.0));
  msg::farm_measurements_t m{};
  m.header = header(*p, env, p->seq, p->t_s);
  m.n_turbines = kTurbines;
  for (int i = 0; i < kTurbines; ++i) {
    m.ws_mps[i] = p->ws_mps * rng.uniform(0.6, 1.0);
    m.wd_deg[i] = compass(p->wd_deg + rng.uniform(-3.0, 3.0));
    m.yaw_offset_deg[i] = p->yaw_deg[i];
    m.nacelle_heading_deg[i] = compass(m.wd_deg[i] - p->yaw_deg[i]);
    m.power_w[i] = rng.uniform(1e5, 1e7);
    m.status[i] = msg::farm_measurements_t::STATUS_OK;
    if (rng.chance(0.02)) {  // a faulty sensor: its field may hold anything
      const int32_t faults[] = {msg::farm_measurements_t::STATUS_WS_FAULT, msg::farm_measurements_t::STATUS_WD_FAULT,
                                msg::farm_measurements_t::STATUS_YAW_FAULT, msg::farm_measurements_t::STATUS_POWER_FAULT,
                                msg::farm_measurements_t::STATUS_TRIPPED, msg::farm_measurements_t::STATUS_YAW_STUCK};
      m.status[i] = pick(rng, faults);
      if (m.status[i] == msg::farm_measurements_t::STATUS_WS_FAULT) m.ws_mps[i] = nasty_double(rng, 0, 100);
      if (m.status[i] == msg::farm_measurements_t::STATUS_WD_FAULT) m.wd_deg[i] = nasty_double(rng, 0, 360);
      if (m.status[i] == msg::farm_measurements_t::STATUS_YAW_FAULT) m.yaw_offset_deg[i] = nasty_double(rng, -180, 180);
      if (m.status[i] == msg::farm_measurements_t::STATUS_POWER_FAULT) m.power_w[i] = nasty_double(rng, 0, 1e7);
    }
  }
  for (int i = kTurbines; i < 128; ++i) {  // beyond n_turbines: garbage that must not be read
    m.ws_mps[i] = nasty_double(rng, 0, 100);
    m.yaw_offset_deg[i] = nasty_double(rng, -180, 180);
    m.status[i] = static_cast<int32_t>(rng.next());
  }
  return m;
}

msg::inflow_truth_t truth(const Plant &p, int env, int64_t seq, double t_s) {
  msg::inflow_truth_t t{};
  t.header = header(p, env, seq, t_s);
  t.ws_mps = p.ws_mps;
  t.wd_deg = p.wd_deg;
  t.ti = p.ti;
  return t;
}

msg::inflow_estimate_t estimate(Rng &rng, const Plant &p, int env, int64_t seq) {
  msg::inflow_estimate_t e{};
  e.header = header(p, env, seq, p.t_s);
  e.meas_seq = std::max<int64_t>(0, p.seq);
  e.source = rng.chance(0.5) ? msg::inflow_estimate_t::SOURCE_TRAINER : msg::inflow_estimate_t::SOURCE_POLICY;
  e.ws_mps = p.ws_mps * rng.uniform(0.8, 1.2);
  e.wd_deg = compass(p.wd_deg + rng.uniform(-10.0, 10.0));
  e.ti = rng.uniform(0.01, 0.3);
  return e;
}

msg::yaw_rate_action_t rates(Rng &rng, const Plant &p, int env, int64_t seq) {
  msg::yaw_rate_action_t a{};
  a.header = header(p, env, seq, p.t_s);
  a.meas_seq = std::max<int64_t>(0, p.seq);
  a.period_s = 10.0;
  a.n_turbines = kTurbines;
  for (int i = 0; i < kTurbines; ++i) a.yaw_rate_deg_per_s[i] = rng.uniform(-0.6, 0.6);
  for (int i = kTurbines; i < 128; ++i) a.yaw_rate_deg_per_s[i] = nasty_double(rng, -0.5, 0.5);
  return a;
}

msg::sim_state_t sim_state(Rng &rng, const Plant &p, int env, int64_t seq) {
  msg::sim_state_t s{};
  s.header = header(p, env, seq, p.t_s);
  s.ack_seq = rng.between(-1, 100);
  s.ack_cmd = static_cast<int8_t>(rng.between(0, 4));
  // STATE_CLOSED ends the controller: rare, so that sessions last.
  s.state = static_cast<int8_t>(rng.chance(0.002) ? msg::sim_state_t::STATE_CLOSED : rng.between(0, 3));
  s.error = static_cast<int32_t>(rng.between(0, 4));
  s.step = p.steps;
  s.meas_seq = std::max<int64_t>(-1, p.seq);
  s.dt_s = kDtS;
  s.n_turbines = kTurbines;
  s.n_rejected_cmds = rng.between(0, 10);
  return s;
}

void mutate_measurement(Rng &rng, msg::farm_measurements_t *m) {
  for (int k = mutations(rng); k > 0; --k) {
    const int i = turbine(rng);
    switch (rng.below(11)) {
      case 0: mutate_header(rng, &m->header, kEnvs); break;
      case 1: {
        const int32_t n[] = {-1, 0, 1, 2, 4, 127, 128, 129};
        m->n_turbines = rng.chance(0.6) ? pick(rng, n) : nasty_int32(rng, 1, 128);
        break;
      }
      case 2: {
        const double v[] = {0.0, -0.0, 100.0, std::nextafter(100.0, 101.0), -1e-300};
        m->ws_mps[i] = rng.chance(0.5) ? pick(rng, v) : nasty_double(rng, 0, 100);
        break;
      }
      case 3: {
        const double v[] = {360.0, std::nextafter(360.0, 0.0), -0.0, -1e-300};
        m->wd_deg[i] = rng.chance(0.5) ? pick(rng, v) : nasty_double(rng, 0, 360);
        break;
      }
      case 4: {
        const double v[] = {180.0, -180.0, 180.0001, -180.0001, 90.0, -90.0, 33.0001, -89.9};
        m->yaw_offset_deg[i] = rng.chance(0.5) ? pick(rng, v) : nasty_double(rng, -180, 180);
        break;
      }
      case 5: m->nacelle_heading_deg[i] = nasty_double(rng, 0, 360); break;
      case 6: m->power_w[i] = nasty_double(rng, -1e8, 1e8); break;
      case 7: {
        const int32_t v[] = {64, -1, 63, 1 << 30, std::numeric_limits<int32_t>::min()};
        m->status[i] = rng.chance(0.5) ? pick(rng, v) : nasty_int32(rng, 0, 63);
        break;
      }
      case 8: {  // a valid fault flag with garbage in the flagged field
        const int32_t bit = 2 << rng.below(5);  // WS, WD, YAW, STUCK or POWER
        m->status[i] |= bit;
        if (bit == msg::farm_measurements_t::STATUS_WS_FAULT) m->ws_mps[i] = nasty_double(rng, 0, 100);
        if (bit == msg::farm_measurements_t::STATUS_WD_FAULT) m->wd_deg[i] = nasty_double(rng, 0, 360);
        if (bit == msg::farm_measurements_t::STATUS_YAW_FAULT) {
          m->yaw_offset_deg[i] = nasty_double(rng, -180, 180);
          m->nacelle_heading_deg[i] = nasty_double(rng, 0, 360);
        }
        if (bit == msg::farm_measurements_t::STATUS_POWER_FAULT) m->power_w[i] = nasty_double(rng, 0, 1e7);
        break;
      }
      case 9: {  // valid but contradictory times: back, far ahead, the same again
        const double t[] = {0.0, std::max(0.0, m->header.t_s - 600.0), m->header.t_s + 1e6, 1e300, m->header.t_s};
        m->header.t_s = pick(rng, t);
        break;
      }
      default: m->header.episode = nudge(m->header.episode, rng.chance(0.5) ? 1 : -1); break;
    }
  }
}

void mutate_truth(Rng &rng, msg::inflow_truth_t *t) {
  for (int k = mutations(rng); k > 0; --k) {
    switch (rng.below(4)) {
      case 0: mutate_header(rng, &t->header, kEnvs); break;
      case 1: {
        const double v[] = {0.0, -0.0, 1e-300, 100.0, std::nextafter(100.0, 101.0)};
        t->ws_mps = rng.chance(0.5) ? pick(rng, v) : nasty_double(rng, 0, 100);
        break;
      }
      case 2: t->wd_deg = rng.chance(0.3) ? std::nextafter(360.0, 0.0) : nasty_double(rng, 0, 360); break;
      default: t->ti = rng.chance(0.3) ? (rng.chance(0.5) ? 1.0 : 0.0) : nasty_double(rng, 0, 1); break;
    }
  }
}

void mutate_estimate(Rng &rng, msg::inflow_estimate_t *e) {
  for (int k = mutations(rng); k > 0; --k) {
    switch (rng.below(6)) {
      case 0: mutate_header(rng, &e->header, kEnvs); break;
      case 1: e->meas_seq = rng.chance(0.6) ? nudge(e->meas_seq, rng.between(-2, 2)) : nasty_int64(rng, 0, e->meas_seq); break;
      case 2: e->source = static_cast<int8_t>(rng.chance(0.5) ? rng.between(-1, 3) : static_cast<int64_t>(rng.next() % 256) - 128); break;
      case 3: {
        const double v[] = {0.0, -0.0, 1e-300, 100.0, std::nextafter(100.0, 101.0)};
        e->ws_mps = rng.chance(0.5) ? pick(rng, v) : nasty_double(rng, 0, 100);
        break;
      }
      case 4: e->wd_deg = rng.chance(0.3) ? std::nextafter(360.0, 0.0) : nasty_double(rng, 0, 360); break;
      default: e->ti = rng.chance(0.3) ? (rng.chance(0.5) ? 1.0 : 0.0) : nasty_double(rng, 0, 1); break;
    }
  }
}

void mutate_rates(Rng &rng, msg::yaw_rate_action_t *a) {
  for (int k = mutations(rng); k > 0; --k) {
    switch (rng.below(6)) {
      case 0: mutate_header(rng, &a->header, kEnvs); break;
      case 1: a->meas_seq = rng.chance(0.6) ? nudge(a->meas_seq, rng.between(-2, 2)) : nasty_int64(rng, 0, a->meas_seq); break;
      case 2: {
        const double v[] = {0.0, -0.0, dlim::denorm_min(), 1e308, -1.0, 1e-9};
        a->period_s = rng.chance(0.5) ? pick(rng, v) : nasty_double(rng, 1.0, 60.0);
        break;
      }
      case 3: {
        const int32_t n[] = {-1, 0, 1, 2, 4, 128, 129};
        a->n_turbines = rng.chance(0.6) ? pick(rng, n) : nasty_int32(rng, 1, 128);
        break;
      }
      case 4: {  // rates far beyond r_max, tiny, non-finite
        const double v[] = {1e308, -1e308, dlim::max(), -dlim::max(), dlim::denorm_min(), 5.0, -5.0};
        a->yaw_rate_deg_per_s[turbine(rng)] = rng.chance(0.5) ? pick(rng, v) : nasty_double(rng, -0.5, 0.5);
        break;
      }
      default:
        for (int i = 0; i < kTurbines; ++i) a->yaw_rate_deg_per_s[i] = rng.chance(0.5) ? 1e300 : -1e300;
        break;
    }
  }
}

void mutate_sim_state(Rng &rng, msg::sim_state_t *s) {
  for (int k = mutations(rng); k > 0; --k) {
    switch (rng.below(8)) {
      case 0: mutate_header(rng, &s->header, kEnvs); break;
      case 1: s->state = static_cast<int8_t>(rng.chance(0.5) ? rng.between(-1, 5) : static_cast<int64_t>(rng.next() % 256) - 128); break;
      case 2: s->ack_seq = nasty_int64(rng, -1, 100); break;
      case 3: s->ack_cmd = static_cast<int8_t>(rng.between(-1, 5)); break;
      case 4: s->error = nasty_int32(rng, 0, 4); break;
      case 5: s->dt_s = nasty_double(rng, 0.05, 60.0); break;
      case 6: s->n_turbines = nasty_int32(rng, 1, 128); break;
      default:
        s->step = nasty_int64(rng, 0, 100);
        s->n_late_cmds = nasty_int64(rng, 0, 100);
        break;
    }
  }
}

}  // namespace ctrl_msgs
}  // namespace fuzz
