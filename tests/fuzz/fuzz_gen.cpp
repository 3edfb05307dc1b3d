#include "fuzz_gen.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "wakesteer_msgs/controller_status_t.hpp"
#include "wakesteer_msgs/farm_measurements_t.hpp"
#include "wakesteer_msgs/flow_snapshot_t.hpp"
#include "wakesteer_msgs/inflow_estimate_t.hpp"
#include "wakesteer_msgs/inflow_truth_t.hpp"
#include "wakesteer_msgs/sim_control_t.hpp"
#include "wakesteer_msgs/sim_state_t.hpp"
#include "wakesteer_msgs/yaw_command_t.hpp"
#include "wakesteer_msgs/yaw_rate_action_t.hpp"

namespace fuzz {
namespace {

namespace msg = wakesteer_msgs;
using dlim = std::numeric_limits<double>;

template <class T, size_t N>
T pick(Rng &rng, const T (&values)[N]) {
  return values[rng.below(N)];
}

template <class T>
void fill_random(Rng &rng, T *values, int n, double lo, double hi) {
  for (int i = 0; i < n; ++i) values[i] = static_cast<T>(rng.uniform(lo, hi));
}

}  // namespace

double nasty_double(Rng &rng, double lo, double hi) {
  static const double kSpecial[] = {dlim::quiet_NaN(), -dlim::quiet_NaN(), dlim::signaling_NaN(), dlim::infinity(),
                                    -dlim::infinity(), dlim::max(),        -dlim::max(),          dlim::min(),
                                    dlim::denorm_min(), -dlim::denorm_min(), 0.0,                  -0.0,
                                    1e300,             -1e300,             9.3e18,                -9.3e18,
                                    2147483648.0,      -2147483649.0,      1e-300,                360.0};
  switch (rng.below(4)) {
    case 0: return pick(rng, kSpecial);
    case 1: {  // the range's ends, the next doubles beyond them, and a step beyond
      const double ends[] = {lo, hi, std::nextafter(lo, -dlim::infinity()), std::nextafter(hi, dlim::infinity()),
                             lo - 1.0, hi + 1.0, lo - std::fabs(lo), hi + std::fabs(hi)};
      return pick(rng, ends);
    }
    case 2: {  // any bit pattern: NaN payloads, denormals, huge exponents
      const uint64_t bits = rng.next();
      double v;
      std::memcpy(&v, &bits, sizeof v);
      return v;
    }
    default: {
      const double span = std::isfinite(hi - lo) ? hi - lo : 1e6;
      return rng.uniform(lo - 2.0 * span, hi + 2.0 * span);
    }
  }
}

int32_t nasty_int32(Rng &rng, int32_t lo, int32_t hi) {
  using lim = std::numeric_limits<int32_t>;
  switch (rng.below(3)) {
    case 0: {
      const int32_t v[] = {lim::min(), lim::max(), -1, 0, 1, lim::min() + 1, lim::max() - 1};
      return pick(rng, v);
    }
    case 1: {
      const int64_t v[] = {lo, hi, int64_t{lo} - 1, int64_t{hi} + 1};
      const int64_t x = pick(rng, v);
      return x < lim::min() || x > lim::max() ? lo : static_cast<int32_t>(x);
    }
    default: return static_cast<int32_t>(static_cast<uint32_t>(rng.next()));
  }
}

int64_t nasty_int64(Rng &rng, int64_t lo, int64_t hi) {
  using lim = std::numeric_limits<int64_t>;
  switch (rng.below(3)) {
    case 0: {
      const int64_t v[] = {lim::min(), lim::max(), -1, 0, 1, lim::min() + 1, lim::max() - 1};
      return pick(rng, v);
    }
    case 1: {
      const int64_t v[] = {lo, hi, lo == lim::min() ? lo : lo - 1, hi == lim::max() ? hi : hi + 1};
      return pick(rng, v);
    }
    default: return static_cast<int64_t>(rng.next());
  }
}

void mutate_header(Rng &rng, msg::header_t *h, int n_envs) {
  switch (rng.below(5)) {
    case 0: h->run_id = rng.chance(0.5) ? nudge(h->run_id, rng.between(-2, 2)) : nasty_int64(rng, h->run_id, h->run_id); break;
    case 1: {
      const int32_t envs[] = {msg::header_t::ENV_ALL, -2, n_envs, n_envs - 1, 0, msg::header_t::MAX_ENVS - 1,
                              msg::header_t::MAX_ENVS};
      h->env_id = rng.chance(0.6) ? envs[rng.below(7)] : nasty_int32(rng, 0, n_envs - 1);
      break;
    }
    case 2: h->episode = rng.chance(0.5) ? nudge(h->episode, rng.between(-3, 3)) : nasty_int64(rng, 0, h->episode); break;
    case 3: h->seq = rng.chance(0.5) ? nudge(h->seq, rng.between(-3, 3)) : nasty_int64(rng, 0, h->seq); break;
    default: h->t_s = rng.chance(0.3) ? h->t_s + rng.uniform(-600.0, 600.0) : nasty_double(rng, 0.0, 1e7); break;
  }
}

void damage_bytes(Rng &rng, std::vector<uint8_t> *bytes) {
  std::vector<uint8_t> &b = *bytes;
  switch (rng.below(7)) {
    case 0: b.resize(rng.below(b.size() + 1)); break;  // truncated (maybe to nothing)
    case 1: {  // oversized: junk after a whole message (mostly a little, sometimes 64 KiB)
      const size_t extra = rng.chance(0.9) ? 1 + rng.below(64) : 1 + rng.below(65536);
      for (size_t i = 0; i < extra; ++i) b.push_back(static_cast<uint8_t>(rng.next()));
      break;
    }
    case 2: {  // a few flipped bits
      const int flips = 1 + static_cast<int>(rng.below(8));
      for (int i = 0; i < flips && !b.empty(); ++i) b[rng.below(b.size())] ^= static_cast<uint8_t>(1u << rng.below(8));
      break;
    }
    case 3:  // a wrong fingerprint (the first 8 bytes)
      for (size_t i = 0; i < 8 && i < b.size(); ++i)
        if (rng.chance(0.4)) b[i] = static_cast<uint8_t>(rng.next());
      break;
    case 4: {  // bytes set to extremes (counts and lengths become huge or negative)
      const uint8_t v[] = {0x00, 0xFF, 0x7F, 0x80};
      const int n = 1 + static_cast<int>(rng.below(6));
      for (int i = 0; i < n && !b.empty(); ++i) b[rng.below(b.size())] = v[rng.below(4)];
      break;
    }
    case 5: {  // random bytes of a random length
      b.resize(rng.below(2 * b.size() + 16));
      for (uint8_t &x : b) x = static_cast<uint8_t>(rng.next());
      break;
    }
    default: {  // a chunk copied over another place
      if (b.size() < 2) break;
      const size_t from = rng.below(b.size()), to = rng.below(b.size());
      const size_t n = rng.below(b.size() - std::max(from, to)) + 1;
      std::memmove(&b[to], &b[from], std::min(n, b.size() - std::max(from, to)));
      break;
    }
  }
}

std::vector<uint8_t> foreign_message(Rng &rng) {
  msg::header_t h{static_cast<int64_t>(rng.below(5)), static_cast<int32_t>(rng.below(3)),
                  static_cast<int64_t>(rng.below(4)), static_cast<int64_t>(rng.below(100)), rng.uniform(0, 1000)};
  const int32_t n = static_cast<int32_t>(rng.between(-1, 129));
  switch (rng.below(10)) {
    case 0: { msg::header_t m = h; return encode(m); }
    case 1: {
      msg::farm_measurements_t m{};
      m.header = h;
      m.n_turbines = n;
      fill_random(rng, m.ws_mps, 128, 0, 20);
      return encode(m);
    }
    case 2: { msg::inflow_truth_t m{}; m.header = h; m.ws_mps = rng.uniform(0, 20); return encode(m); }
    case 3: { msg::inflow_estimate_t m{}; m.header = h; m.source = 1; m.ws_mps = 8; return encode(m); }
    case 4: {
      msg::yaw_command_t m{};
      m.header = h;
      m.n_turbines = n;
      fill_random(rng, m.yaw_offset_deg, 128, -200, 200);
      return encode(m);
    }
    case 5: { msg::yaw_rate_action_t m{}; m.header = h; m.n_turbines = n; m.period_s = 10; return encode(m); }
    case 6: { msg::sim_control_t m{}; m.header = h; m.cmd = static_cast<int8_t>(rng.below(6)); m.n_steps = n; return encode(m); }
    case 7: { msg::sim_state_t m{}; m.header = h; m.state = static_cast<int8_t>(rng.below(6)); m.n_turbines = n; return encode(m); }
    case 8: { msg::controller_status_t m{}; m.header = h; return encode(m); }
    default: { msg::flow_snapshot_t m{}; m.header = h; m.nx = n; m.ny = 2; return encode(m); }
  }
}

}  // namespace fuzz
