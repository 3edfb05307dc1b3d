#include "fuzz_sim_msgs.hpp"

#include <cmath>

namespace fuzz {
namespace {
namespace msg = wakesteer_msgs;
int8_t any_int8(Rng &rng) { return static_cast<int8_t>(static_cast<int64_t>(rng.next() % 256) - 128); }
}  // namespace

void mutate_control(Rng &rng, msg::sim_control_t *c, int n_envs, int n_turbines) {
  const int n = 1 + static_cast<int>(rng.below(3));
  for (int k = 0; k < n; ++k) {
    switch (rng.below(13)) {
      case 0: mutate_header(rng, &c->header, n_envs); break;
      case 1: c->cmd = static_cast<int8_t>(rng.chance(0.5) ? rng.between(-1, 6) : any_int8(rng)); break;
      case 2: c->n_steps = nasty_int32(rng, 1, 1000); break;
      case 3:  // a few fields only: every new one costs a box (about a second)
        c->seed = nasty_int64(rng, 0, 1000);
        c->field = rng.between(-3, 3);  // FIELD_OF_SEED, fields 0-3 and bad ids
        if (c->field == msg::sim_control_t::FIELD_OF_SEED) c->seed = rng.between(0, 3);
        break;
      case 4: c->scenario_id = rng.chance(0.5) ? static_cast<int32_t>(rng.between(-2, 6)) : nasty_int32(rng, 0, 3); break;
      case 5: {  // wind speeds the check lets through but a farm may not like, and worse
        const double ws[] = {0.0, 1e-9, 0.5, 30.0, 60.0, 99.999, 100.0};
        c->ws_mps = rng.chance(0.5) ? ws[rng.below(7)] : nasty_double(rng, 0.0, 100.0);
        break;
      }
      case 6: c->wd_deg = rng.chance(0.3) ? std::nextafter(360.0, 0.0) : nasty_double(rng, 0.0, 360.0); break;
      case 7: {
        const double ti[] = {0.0, 1e-12, 0.5, 1.0};
        c->ti = rng.chance(0.5) ? ti[rng.below(4)] : nasty_double(rng, 0.0, 1.0);
        break;
      }
      case 8: {
        const double d[] = {0.0, 1e-9, 4.999, 5.0, 1e308};
        c->duration_s = rng.chance(0.5) ? d[rng.below(5)] : nasty_double(rng, 0.0, 1e6);
        break;
      }
      case 10: {  // the failure fields (CMD_FAILURE)
        c->failure_kind = rng.chance(0.6) ? static_cast<int8_t>(rng.between(-1, 9)) : any_int8(rng);
        c->failure_turbine = rng.chance(0.6) ? static_cast<int32_t>(rng.between(-1, n_turbines)) : nasty_int32(rng, 0, 2);
        c->failure_t_start_s = nasty_double(rng, 0.0, 1e4);
        c->failure_duration_s = nasty_double(rng, 0.0, 1e3);
        c->failure_magnitude = nasty_double(rng, 0.0, 50.0);
        break;
      }
      case 11: {  // a scenario spec: real ones, cut ones, garbage bytes, lengths past the array
        const char *specs[] = {"wd-ramp:260:280:0:1000", "wd-wander:260:280", "ws-step:8:11:500,ti-step:0.05:0.1:500",
                               "wd-ramp:260", "csv:/nonexistent.csv", "ws-step:10:1e400:5", "constant"};
        const char *spec = specs[rng.below(7)];
        int len = 0;
        for (; spec[len] != 0 && len < 512; ++len) c->scenario_spec[len] = static_cast<int8_t>(spec[len]);
        if (rng.chance(0.3)) c->scenario_spec[rng.below(512)] = any_int8(rng);
        c->scenario_spec_len = rng.chance(0.7) ? len : nasty_int32(rng, 0, 512);
        if (rng.chance(0.7)) c->scenario_id = 0;
        break;
      }
      case 9: c->n_turbines = rng.chance(0.6) ? static_cast<int32_t>(rng.between(-1, 4)) : nasty_int32(rng, 0, 128); break;
      default: {  // initial offsets at and beyond the actuator's stops and the check's range
        const double y[] = {90.0, -90.0, std::nextafter(90.0, 91.0), -90.5, 180.0, -180.0, 180.5};
        double &v = c->yaw_offset_init_deg[rng.chance(0.8) ? rng.below(n_turbines) : rng.below(128)];
        v = rng.chance(0.5) ? y[rng.below(7)] : nasty_double(rng, -180.0, 180.0);
        if (rng.chance(0.5)) c->n_turbines = n_turbines;
        break;
      }
    }
  }
}

void mutate_yaw(Rng &rng, msg::yaw_command_t *y, int n_envs, int n_turbines) {
  const int n = 1 + static_cast<int>(rng.below(3));
  for (int k = 0; k < n; ++k) {
    switch (rng.below(7)) {
      case 0: mutate_header(rng, &y->header, n_envs); break;
      case 1: y->meas_seq = rng.chance(0.6) ? nudge(y->meas_seq, rng.between(-2, 2)) : nasty_int64(rng, 0, y->meas_seq); break;
      case 2: y->mode = static_cast<int8_t>(rng.chance(0.5) ? rng.between(-2, 6) : any_int8(rng)); break;
      case 3: {
        const int32_t n_t[] = {-1, 0, 1, 2, 4, 127, 128, 129};
        y->n_turbines = rng.chance(0.6) ? n_t[rng.below(8)] : nasty_int32(rng, 1, 128);
        break;
      }
      case 4: {  // offsets at and beyond the stops (within the check's +/-180 too), non-finite
        const double v[] = {90.0, -90.0, std::nextafter(90.0, 91.0), -90.000001, 179.9, -180.0, 180.0, 180.0001};
        double &x = y->yaw_offset_deg[rng.below(n_turbines)];
        x = rng.chance(0.5) ? v[rng.below(8)] : nasty_double(rng, -180.0, 180.0);
        break;
      }
      case 5: y->valid[rng.below(n_turbines)] = static_cast<int8_t>(rng.chance(0.5) ? rng.between(-2, 3) : any_int8(rng)); break;
      default:
        for (int i = 0; i < n_turbines; ++i) y->valid[i] = 0;
        break;
    }
  }
}

}  // namespace fuzz
