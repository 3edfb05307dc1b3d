// Dynamic wake meandering farm (see farm.hpp): particles, actuators and CVODE.
#include "farm.hpp"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "rotor.hpp"
#include "shared_tables.hpp"

namespace sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

double wrap180(double deg) {
  double w = std::fmod(deg + 180.0, 360.0);
  if (w < 0) w += 360.0;
  if (w >= 360.0) w -= 360.0;  // -tiny + 360 rounds to 360: [-180, 180) as documented
  return w - 180.0;
}
double wrap360(double deg) {
  double w = std::fmod(deg, 360.0);
  if (w < 0) w += 360.0;
  if (w >= 360.0) w -= 360.0;  // -tiny + 360 rounds to 360 (a heading of 360 fails its check; the fuzz found it)
  return w;
}

// Portable standard normal from a 64-bit engine (Box–Muller on 53-bit uniforms): the same numbers
// with every standard library, unlike std::normal_distribution.
double normal(std::mt19937_64 &rng) {
  const double u1 = (static_cast<double>(rng() >> 11) + 0.5) * 0x1.0p-53;
  const double u2 = (static_cast<double>(rng() >> 11) + 0.5) * 0x1.0p-53;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

// Unit vectors of a meteorological direction: along the flow (e) and to its left (n).
struct Frame {
  double ex = 1.0, ey = 0.0, nx = 0.0, ny = 1.0;
};
Frame frame_of(double wd_deg) {
  const double theta = (270.0 - wd_deg) * kDeg;  // the direction the flow goes to
  Frame f;
  f.ex = std::cos(theta);
  f.ey = std::sin(theta);
  f.nx = -f.ey;
  f.ny = f.ex;
  return f;
}

}  // namespace

// One wake particle (Larsen et al. 2008): the emitting rotor's state when it was released.
struct Particle {
  int emitter = -1;
  double ct = 0.0;
  double cos_yaw = 1.0, sin_yaw = 0.0;  // release yaw (PyWake sign: + moves the wake to the right)
  double u_scale_mps = 0.0;             // rotor-averaged wind at the emitter at release
  double ti = 0.0;                      // ambient TI at release (feeds the eddy viscosity)
  Frame frame;                          // flow direction at release
  double release_t_s = 0.0;             // when it left the rotor (nominally: see release_and_retire)
};

// A rotor's state at a step boundary: what a particle released then carries.
struct RotorState {
  double t_s = 0.0;
  Particle carried;
};

struct Farm::Impl {
  FarmConfig cfg;
  int n = 0;
  double diameter_m = 0.0, radius_m = 0.0, hub_m = 0.0;

  // Scenario and inflow, piecewise constant over a step.
  std::unique_ptr<ScenarioClock> clock;
  InflowState inflow{10.0, 270.0, 0.07};
  Frame flow;
  double sigma_u_mps = 0.0;
  double omega_filter = 0.0;  // meandering low-pass [rad/s]
  double step_t0 = 0.0;       // start of the current step

  // Turbulence, frozen and advected: sampled at the box coordinates of (position - offset(t)).
  std::shared_ptr<const TurbulenceBox> box, small_box;
  Frame box_frame;
  double box_offset_x = 0.0, box_offset_y = 0.0;  // integral of U e dt up to step_t0 [m]
  double box_shift_x = 0.0, box_shift_y = 0.0;    // per-seed random start within the box [m]

  std::shared_ptr<const AinslieTable> table;

  // Turbines.
  std::vector<double> heading_target_deg;
  std::vector<double> heading_ref_deg;    // heading at the reset; the state holds the change
  std::vector<int> yaw_direction;         // -1, 0, +1: the actuator's motion
  std::vector<TurbineTruth> truth;
  std::vector<double> power_inst_w;       // power at the last step boundary, before any lag
  std::vector<double> rotor_lateral_mps;  // crosswind wind at the rotor centre (the vane sees it)

  // Particles: a pool of `capacity` slots, compacted at every step boundary so that slots
  // 0 .. n_active-1 hold the live particles in release order, turbine by turbine; ring[i] lists
  // turbine i's slots, oldest first. CVODE's problem holds the pool, resized when it fills up or
  // becomes mostly empty (so its vector operations do not run over dead slots).
  int capacity = 0;
  int n_active = 0;
  int max_per_turbine = 0;
  std::vector<Particle> particles;
  std::vector<std::vector<int>> ring;
  std::vector<std::vector<RotorState>> rotor_history;  // [turbine] last steps, newest last
  long steps_since_reset = 0;
  int release_every_steps = 1;
  bool needs_reinit = true;
  std::vector<double> pack_state;       // scratch of the compaction
  std::vector<Particle> pack_particles;

  // CVODE.
  SUNContext sun = nullptr;
  void *cvode = nullptr;
  N_Vector y = nullptr, abstol = nullptr;
  SUNNonlinearSolver nls = nullptr;
  long n_state = 0;
  double last_h_s = 0.0;  // CVODE's last internal step, the next step's first guess

  std::mt19937_64 sensor_rng;
  std::vector<TurbineMeasurement> measured;

  // Injected failures (failures.hpp): the list, their own random stream, and what they act on.
  std::vector<Failure> failures;            // capacity kMaxFailures, reserved once
  std::mt19937_64 failure_rng;
  std::vector<double> yaw_rate_scale;       // 1, or the failed actuator's factor (0: stuck)
  std::vector<double> stuck_ws_mps;         // an anemometer's value at its onset (NaN: not stuck yet)
  std::vector<TurbineMeasurement> last_sent;  // a silent turbine repeats these
  // The failure of this kind acting on turbine i at t (its magnitude), or null.
  const Failure *failing(FailureKind kind, int i, double t) const {
    for (const Failure &f : failures)
      if (f.kind == kind && f.turbine == i && f.active(t)) return &f;
    return nullptr;
  }
  // The actuators' factors for the step from t; true when one changed (the rhs jumps).
  bool update_actuator_failures(double t);

  long heading_index(int i) const { return i; }
  long power_index(int i) const { return n + i; }
  long slot_index(int slot) const { return 2L * n + 6L * slot; }
  double *state() const { return N_VGetArrayPointer(y); }

  void ambient(double x, double yv, double z, double t, double out[3]) const;
  double small_scale(double x, double yv, double z, double t) const;
  double particle_distance(int slot, const double *s) const;
  double wake_deficit(int j, double px, double py, double pz, double *ddr) const;
  double point_wind(double px, double py, double pz, double t, int skip_emitter, double *lateral) const;
  void rhs(double t, const double *s, double *ds) const;
  void update_truth();
  void release_and_retire();
  void record_rotor_states(double t);
  void sample_measurements();
  void build_cvode(int new_capacity);
  double heading_error_deg(int i, const double *s) const {
    return wrap180(heading_target_deg[i] - (heading_ref_deg[i] + s[heading_index(i)]));
  }
  // Start or stop each actuator for its target; true when any motion changed (the rhs jumps).
  bool update_yaw_motion();
  void compact();
};

namespace {

int cvode_rhs(sunrealtype t, N_Vector y, N_Vector ydot, void *user) {
  static_cast<const Farm::Impl *>(user)->rhs(t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
  return 0;
}

// Roots: a moving actuator's remaining error in its direction of motion reaches zero.
int yaw_roots(sunrealtype, N_Vector y, sunrealtype *g, void *user) {
  const Farm::Impl *m = static_cast<const Farm::Impl *>(user);
  const double *s = N_VGetArrayPointer(y);
  for (int i = 0; i < m->n; ++i) g[i] = m->yaw_direction[i] != 0 ? m->yaw_direction[i] * m->heading_error_deg(i, s) : 1.0;
  return 0;
}

void silent_errors(int, const char *, const char *, char *, void *) {}

}  // namespace

void Farm::Impl::ambient(double x, double yv, double z, double t, double out[3]) const {
  double uvw[3] = {0.0, 0.0, 0.0};
  if (box && sigma_u_mps > 0.0) {
    const double dt = t - step_t0;
    const double qx = x - (box_offset_x + inflow.ws_mps * flow.ex * dt);
    const double qy = yv - (box_offset_y + inflow.ws_mps * flow.ey * dt);
    box->sample(qx * box_frame.ex + qy * box_frame.ey + box_shift_x,
                qx * box_frame.nx + qy * box_frame.ny + box_shift_y, z - hub_m, uvw);
  }
  out[0] = inflow.ws_mps * flow.ex + sigma_u_mps * (uvw[0] * box_frame.ex + uvw[1] * box_frame.nx);
  out[1] = inflow.ws_mps * flow.ey + sigma_u_mps * (uvw[0] * box_frame.ey + uvw[1] * box_frame.ny);
  out[2] = sigma_u_mps * uvw[2];
}

double Farm::Impl::small_scale(double x, double yv, double z, double t) const {
  if (!small_box) return 0.0;
  const double dt = t - step_t0;
  const double qx = x - (box_offset_x + inflow.ws_mps * flow.ex * dt);
  const double qy = yv - (box_offset_y + inflow.ws_mps * flow.ey * dt);
  double uvw[3];
  small_box->sample(qx * box_frame.ex + qy * box_frame.ey, qx * box_frame.nx + qy * box_frame.ny,
                    z - hub_m, uvw);
  return uvw[0];
}

double Farm::Impl::particle_distance(int slot, const double *s) const {
  const Particle &p = particles[slot];
  const double *q = s + slot_index(slot);
  return (q[0] - cfg.x_m[p.emitter]) * p.frame.ex + (q[1] - cfg.y_m[p.emitter]) * p.frame.ey;
}

void Farm::Impl::rhs(double t, const double *s, double *ds) const {
  for (int i = 0; i < n; ++i) {
    // Yaw actuator: turns at the rate limit towards its target and stops there (the stop is a root
    // of yaw_roots(), where CVODE halts and the motion is switched off).
    ds[heading_index(i)] = yaw_direction[i] * cfg.yaw_rate_max_deg_s * yaw_rate_scale[i];
    // Power lag towards the power at the last step boundary (inflow held over the step).
    ds[power_index(i)] = cfg.power_lag_s > 0.0 ? (power_inst_w[i] - s[power_index(i)]) / cfg.power_lag_s : 0.0;
  }
  // Dead slots of the pool do not move.
  std::fill(ds + slot_index(n_active), ds + slot_index(capacity), 0.0);
  for (int slot = 0; slot < n_active; ++slot) {
    double *d = ds + slot_index(slot);
    const Particle &p = particles[slot];
    const double *q = s + slot_index(slot);
    const double x_R = std::max(0.0, particle_distance(slot, s)) / radius_m;
    // Hill-vortex self-induced velocity (Larsen et al. 2020): 0.4 dU_w (-cos(yaw) e - sin(yaw) n),
    // dU_w the particle's largest deficit: it slows every wake and drifts yawed ones crosswind.
    const double hill = p.ct > 0.0 ? cfg.hill_coefficient * p.u_scale_mps * table->max_deficit(p.ti, p.ct, x_R) : 0.0;
    d[0] = q[3] + hill * (-p.cos_yaw * p.frame.ex - p.sin_yaw * p.frame.nx);
    d[1] = q[4] + hill * (-p.cos_yaw * p.frame.ey - p.sin_yaw * p.frame.ny);
    d[2] = q[5];
    // The particle is a passive tracer of the low-pass filtered ambient wind (Larsen et al. 2008).
    double amb[3];
    ambient(q[0], q[1], q[2], t, amb);  // C1: CVODE takes long steps
    d[3] = omega_filter * (amb[0] - q[3]);
    d[4] = omega_filter * (amb[1] - q[4]);
    d[5] = omega_filter * (amb[2] - q[5]);
  }
}

// Deficit of turbine j's wake at a point: the two particles that bracket the point's downstream
// distance, each profile at its own travelled distance, blended linearly; the wake centre between
// them interpolated linearly (Madsen et al. 2010's particle model).
double Farm::Impl::wake_deficit(int j, double px, double py, double pz, double *ddr) const {
  if (ddr) *ddr = 0.0;
  const std::vector<int> &r = ring[j];
  if (r.empty()) return 0.0;
  const double *s = state();
  const double x0 = cfg.x_m[j], y0 = cfg.y_m[j];
  const double d_point = (px - x0) * flow.ex + (py - y0) * flow.ey;  // along the present flow
  if (d_point < 0.0) return 0.0;
  auto along = [&](int slot) {
    const double *q = s + slot_index(slot);
    return (q[0] - x0) * flow.ex + (q[1] - y0) * flow.ey;
  };
  // Newest particle last; find the first (from the newest) whose distance exceeds the point's.
  int newer = -1, older = -1;
  for (int k = static_cast<int>(r.size()) - 1; k >= 0; --k) {
    if (along(r[k]) > d_point) {
      older = r[k];
      newer = k + 1 < static_cast<int>(r.size()) ? r[k + 1] : -1;
      break;
    }
  }
  if (older < 0) return 0.0;  // beyond the oldest particle: the wake has not reached (or has left)
  // Centre and blend weight between `newer` (or the rotor) and `older`.
  const double *qo = s + slot_index(older);
  double d_new = 0.0, cx_new = x0, cy_new = y0, cz_new = hub_m;
  if (newer >= 0) {
    const double *qn = s + slot_index(newer);
    d_new = along(newer);
    cx_new = qn[0];
    cy_new = qn[1];
    cz_new = qn[2];
  }
  const double d_old = along(older);
  const double f = d_old > d_new ? std::clamp((d_point - d_new) / (d_old - d_new), 0.0, 1.0) : 1.0;
  const double cx = cx_new + f * (qo[0] - cx_new), cy = cy_new + f * (qo[1] - cy_new),
               cz = cz_new + f * (qo[2] - cz_new);
  // Radial distance in the crosswind plane.
  const double dx = px - cx, dy = py - cy;
  const double lateral = dx * flow.nx + dy * flow.ny;
  const double vertical = pz - cz;
  const double r_R = std::sqrt(lateral * lateral + vertical * vertical) / radius_m;
  double deficit = 0.0, slope = 0.0;
  auto add = [&](int slot, double weight) {
    if (slot < 0 || weight <= 0.0) return;
    const Particle &p = particles[slot];
    if (p.ct <= 0.0) return;  // released by a tripped (stopped) rotor: no deficit
    const double x_R = std::max(0.0, particle_distance(slot, s)) / radius_m;
    // A yawed rotor's axial deficit is reduced by cos(yaw) (DWM_FACTS; Larsen et al. 2020).
    const double scale = weight * p.u_scale_mps * p.cos_yaw;
    deficit += scale * table->deficit(p.ti, p.ct, x_R, r_R);
    if (ddr) slope += scale * table->deficit_dr(p.ti, p.ct, x_R, r_R);
  };
  if (newer >= 0) {
    add(newer, 1.0 - f);
    add(older, f);
  } else {
    add(older, 1.0);
  }
  if (ddr) *ddr = std::fabs(slope);
  return deficit;
}

// Wind speed along the flow at a point: ambient (with turbulence) minus the wakes of all turbines
// but skip_emitter, plus wake-added small-scale turbulence scaled by the local deficit and its
// gradient (0.6 (|dU| + 0.35 |d dU/dr|), as DYNAMIKS). `lateral` gets the crosswind component.
double Farm::Impl::point_wind(double px, double py, double pz, double t, int skip_emitter,
                              double *lateral) const {
  double amb[3];
  ambient(px, py, pz, t, amb);
  const double along = amb[0] * flow.ex + amb[1] * flow.ey;
  if (lateral) *lateral = amb[0] * flow.nx + amb[1] * flow.ny;
  double deficit = 0.0, slope = 0.0;
  for (int j = 0; j < n; ++j) {
    if (j == skip_emitter) continue;
    double ddr = 0.0;
    deficit += wake_deficit(j, px, py, pz, cfg.added_turbulence ? &ddr : nullptr);
    slope += ddr;
  }
  // Madsen et al. (2010): the small-scale box scaled by k_mt = 0.6 |dU| + 0.35 |d dU / dr| with the
  // deficit in units of the inflow (here / U) and the box at the ambient turbulence level sigma_u.
  const double added = cfg.added_turbulence && deficit > 0.0
                           ? 0.6 * (deficit + 0.35 * slope) / std::max(inflow.ws_mps, 1e-6) * sigma_u_mps *
                                 small_scale(px, py, pz, t)
                           : 0.0;
  return along - deficit + added;
}

// Rotor-averaged inflow, power and thrust of every turbine from the present state.
void Farm::Impl::update_truth() {
  const RotorNode *nodes = cgi7_nodes();
  const double *s = state();
  const double t = step_t0;
  for (int i = 0; i < n; ++i) {
    double ws = 0.0;
    for (int k = 0; k < kRotorNodes; ++k) {
      const double px = cfg.x_m[i] + radius_m * nodes[k].a * flow.nx;
      const double py = cfg.y_m[i] + radius_m * nodes[k].a * flow.ny;
      const double pz = hub_m + radius_m * nodes[k].b;
      ws += nodes[k].weight * point_wind(px, py, pz, t, i, k == 0 ? &rotor_lateral_mps[i] : nullptr);
    }
    ws = std::max(0.0, ws);
    const double yaw = wrap180(inflow.wd_deg - (heading_ref_deg[i] + s[heading_index(i)]));
    double power = 0.0, ct = 0.0;
    lw_turbine_power_ct(&cfg.turbine, ws, yaw, &power, &ct);
    if (failing(FailureKind::kTrip, i, t)) power = ct = 0.0;  // stopped: no power, no thrust, no wake
    truth[i].rotor_ws_mps = ws;
    truth[i].yaw_offset_deg = yaw;
    truth[i].ct = ct;
    // With a power lag the lag state is what the turbine delivers; it chases this power.
    power_inst_w[i] = power;
    truth[i].power_w = cfg.power_lag_s > 0.0 ? s[power_index(i)] : power;
  }
}

// Keep each rotor's state of the last steps: particles released late (at the next release event)
// carry the state of the time they nominally left the rotor.
void Farm::Impl::record_rotor_states(double t) {
  for (int i = 0; i < n; ++i) {
    RotorState rs;
    rs.t_s = t;
    Particle &p = rs.carried;
    p.emitter = i;
    p.ct = truth[i].ct;
    const double yaw = truth[i].yaw_offset_deg * kDeg;
    p.cos_yaw = std::cos(yaw);
    p.sin_yaw = std::sin(yaw);
    p.u_scale_mps = truth[i].rotor_ws_mps;
    p.ti = inflow.ti;
    p.frame = flow;
    p.release_t_s = t;
    auto &h = rotor_history[i];
    if (static_cast<int>(h.size()) > release_every_steps + 1) h.erase(h.begin());
    h.push_back(rs);
  }
}

// Release events (every release_interval_s): particles at their exact 0.2 D spacing behind the
// newest one, each with the rotor state of its nominal release time; far particles retire.
void Farm::Impl::release_and_retire() {
  double *s = state();
  int next_free = n_active;  // slots beyond the live ones are free until compact()
  const double spacing_m = cfg.particle_spacing_D * diameter_m;
  for (int i = 0; i < n; ++i) {
    std::vector<int> &r = ring[i];
    // Retire: beyond the farm's last turbine downstream of i (present flow) plus the margin.
    double reach_m = 0.0;
    for (int j = 0; j < n; ++j)
      reach_m = std::max(reach_m, (cfg.x_m[j] - cfg.x_m[i]) * flow.ex + (cfg.y_m[j] - cfg.y_m[i]) * flow.ey);
    const double limit_m = std::min(reach_m + cfg.retire_margin_D * diameter_m, cfg.wake_length_D * diameter_m);
    size_t n_old = 0;
    while (n_old < r.size() && particle_distance(r[n_old], s) > limit_m) ++n_old;
    r.erase(r.begin(), r.begin() + static_cast<long>(n_old));  // their slots are reclaimed by compact()
    // Release: the newest particle has travelled d; new ones go at d - spacing, d - 2 spacing, ...
    const double t_now = rotor_history[i].back().t_s;
    double t_newest = t_now;
    double d_newest = 0.0, nx = cfg.x_m[i], ny = cfg.y_m[i], nz = hub_m;
    double fu = inflow.ws_mps * flow.ex, fv = inflow.ws_mps * flow.ey, fw = 0.0;
    bool release_at_rotor = r.empty();
    if (!r.empty()) {
      const double *q = s + slot_index(r.back());
      d_newest = particle_distance(r.back(), s);
      t_newest = particles[r.back()].release_t_s;
      nx = q[0];
      ny = q[1];
      nz = q[2];
      fu = q[3];
      fv = q[4];
      fw = q[5];
    }
    std::vector<double> release_d;
    if (release_at_rotor) release_d.push_back(0.0);
    for (double d = d_newest - spacing_m; d >= 0.0 && release_d.size() < 64; d -= spacing_m)
      release_d.push_back(d);
    for (double d : release_d) {  // farthest first, so the ring stays ordered oldest first
      if (static_cast<int>(r.size()) >= max_per_turbine) break;
      if (next_free >= capacity) {  // grow the pool (keeps the state), then go on
        build_cvode(capacity + 16 + 4 * n);
        s = state();
      }
      const int slot = next_free++;
      // Nominal release time: the particles between the rotor and the newest one left at times
      // spread in proportion to their distance; they carry the rotor state nearest to it.
      const double t_nominal = d_newest > 0.0 ? t_now - (d / d_newest) * (t_now - t_newest) : t_now;
      const RotorState *best = &rotor_history[i].back();
      for (const RotorState &h : rotor_history[i])
        if (std::fabs(h.t_s - t_nominal) < std::fabs(best->t_s - t_nominal)) best = &h;
      particles[slot] = best->carried;
      particles[slot].release_t_s = t_nominal;
      double *q = s + slot_index(slot);
      const double frac = d_newest > 0.0 ? d / d_newest : 0.0;
      q[0] = cfg.x_m[i] + frac * (nx - cfg.x_m[i]);
      q[1] = cfg.y_m[i] + frac * (ny - cfg.y_m[i]);
      q[2] = hub_m + frac * (nz - hub_m);
      q[3] = fu;
      q[4] = fv;
      q[5] = fw;
      r.push_back(slot);
    }
  }
}

void Farm::Impl::sample_measurements() {
  for (int i = 0; i < n; ++i) {
    TurbineMeasurement &m = measured[i];
    const double heading = heading_ref_deg[i] + state()[heading_index(i)];
    m.ws_mps = std::max(0.0, truth[i].rotor_ws_mps + cfg.ws_bias_mps + cfg.ws_noise_std_mps * normal(sensor_rng));
    const double vane = -std::atan2(rotor_lateral_mps[i], std::max(truth[i].rotor_ws_mps, 1e-6)) / kDeg;
    m.wd_deg = wrap360(inflow.wd_deg + vane + cfg.wd_bias_deg + cfg.wd_noise_std_deg * normal(sensor_rng));
    m.yaw_offset_deg = truth[i].yaw_offset_deg;
    m.nacelle_heading_deg = wrap360(heading);
    m.power_w = truth[i].power_w;
    // Injected sensor failures, on top of the values above (whose random draws they leave alone).
    const double t = step_t0;
    if (failing(FailureKind::kAnemometerStuck, i, t)) {
      if (std::isnan(stuck_ws_mps[i])) stuck_ws_mps[i] = m.ws_mps;
      m.ws_mps = stuck_ws_mps[i];
    } else {
      stuck_ws_mps[i] = std::nan("");
    }
    if (const Failure *f = failing(FailureKind::kAnemometerNoisy, i, t))
      m.ws_mps = std::clamp(m.ws_mps + failure_magnitude(*f) * normal(failure_rng), 0.0, 100.0);
    if (const Failure *f = failing(FailureKind::kAnemometerGarbage, i, t))
      m.ws_mps = failure_magnitude(*f) * (static_cast<double>(failure_rng() >> 11) * 0x1.0p-53);
    if (const Failure *f = failing(FailureKind::kVaneBias, i, t)) m.wd_deg = wrap360(m.wd_deg + failure_magnitude(*f));
    if (failing(FailureKind::kSilent, i, t) && steps_since_reset > 0) m = last_sent[i];
    last_sent[i] = m;
  }
}

bool Farm::Impl::update_actuator_failures(double t) {
  bool changed = false;
  for (int i = 0; i < n; ++i) {
    double scale = 1.0;
    if (failing(FailureKind::kYawStuck, i, t)) scale = 0.0;
    else if (const Failure *f = failing(FailureKind::kYawSlow, i, t)) scale = failure_magnitude(*f);
    if (scale != yaw_rate_scale[i]) changed = true;
    yaw_rate_scale[i] = scale;
  }
  return changed;
}

bool Farm::Impl::update_yaw_motion() {
  bool changed = false;
  const double *s = state();
  for (int i = 0; i < n; ++i) {
    const double err = heading_error_deg(i, s);
    const int dir = std::fabs(err) < 1e-9 ? 0 : (err > 0 ? 1 : -1);
    if (dir != yaw_direction[i]) {
      yaw_direction[i] = dir;
      changed = true;
    }
  }
  return changed;
}

// (Re)create CVODE for a pool of new_capacity slots, keeping the turbine states and the first
// min(old, new) slots. Only at step boundaries: CVODE is re-initialised there anyway.
void Farm::Impl::build_cvode(int new_capacity) {
  const long new_n_state = 2L * n + 6L * new_capacity;
  N_Vector new_y = N_VNew_Serial(new_n_state, sun);
  N_Vector new_tol = N_VNew_Serial(new_n_state, sun);
  if (!new_y || !new_tol) throw std::runtime_error("CVODE vectors: out of memory");
  // Fused vector operations: CVODE's Nordsieck updates run as one pass over the state instead of
  // one per term (the integrator's own overhead dominates this small, cheap problem).
  N_VEnableFusedOps_Serial(new_y, SUNTRUE);
  N_VConst(0.0, new_y);
  if (y) {
    const long keep = std::min(n_state, new_n_state);
    std::copy(state(), state() + keep, N_VGetArrayPointer(new_y));
  }
  double *tol = N_VGetArrayPointer(new_tol);
  for (int i = 0; i < n; ++i) {
    tol[heading_index(i)] = 1e-3;  // deg
    tol[power_index(i)] = 1.0;     // W
  }
  for (int slot = 0; slot < new_capacity; ++slot) {
    double *t6 = tol + 2L * n + 6L * slot;
    for (int k = 0; k < 3; ++k) t6[k] = cfg.atol_m;
    for (int k = 3; k < 6; ++k) t6[k] = cfg.atol_mps;
  }
  if (cvode) CVodeFree(&cvode);
  if (nls) SUNNonlinSolFree(nls);
  if (y) N_VDestroy(y);
  if (abstol) N_VDestroy(abstol);
  y = new_y;
  abstol = new_tol;
  n_state = new_n_state;
  capacity = new_capacity;
  particles.resize(static_cast<size_t>(new_capacity));
  // Adams–Moulton with fixed-point iteration: nothing is stiff (the meandering filter's rate
  // U / (4 D) is slow, the actuator moves at a constant rate), so no Jacobian and no linear solver.
  // The actuator's stops are events (root finding), not a high-gain feedback.
  cvode = CVodeCreate(CV_ADAMS, sun);
  nls = SUNNonlinSol_FixedPoint(y, 0, sun);
  if (!cvode || !nls || CVodeInit(cvode, cvode_rhs, 0.0, y) != CV_SUCCESS ||
      CVodeSetUserData(cvode, this) != CV_SUCCESS || CVodeSVtolerances(cvode, cfg.rtol, abstol) != CV_SUCCESS ||
      CVodeSetNonlinearSolver(cvode, nls) != CV_SUCCESS || CVodeRootInit(cvode, n, yaw_roots) != CV_SUCCESS)
    throw std::runtime_error("CVODE set-up failed");
  std::vector<int> falling(static_cast<size_t>(n), -1);
  CVodeSetRootDirection(cvode, falling.data());
  CVodeSetNoInactiveRootWarn(cvode);
  // A looser corrector convergence test than the default 0.1 saves fixed-point iterations; the
  // local error test still bounds the error (measured: mean powers move by < 0.05 %).
  CVodeSetNonlinConvCoef(cvode, 0.5);
  CVodeSetMaxNumSteps(cvode, 20000);
  CVodeSetErrHandlerFn(cvode, silent_errors, nullptr);
  needs_reinit = true;
}

// Renumber the live particles 0 .. n_active-1 in ring order; shrink the pool when mostly empty.
void Farm::Impl::compact() {
  const double *s = state();
  int total = 0;
  for (const auto &r : ring) total += static_cast<int>(r.size());
  pack_state.resize(6 * static_cast<size_t>(total));
  pack_particles.resize(static_cast<size_t>(total));
  int k = 0;
  for (auto &r : ring) {
    for (int &slot : r) {
      std::copy(s + slot_index(slot), s + slot_index(slot) + 6, pack_state.begin() + 6L * k);
      pack_particles[k] = particles[slot];
      slot = k++;
    }
  }
  // Shrink when a third of the pool is dead: CVODE's vector work scales with the pool.
  if (capacity > 32 && total + 8 + 4 * n < (2 * capacity) / 3) build_cvode(total + 8 + 4 * n);
  double *sw = state();
  std::copy(pack_state.begin(), pack_state.end(), sw + slot_index(0));
  std::fill(sw + slot_index(total), sw + slot_index(capacity), 0.0);
  std::copy(pack_particles.begin(), pack_particles.end(), particles.begin());
  n_active = total;
}

Farm::Farm(const FarmConfig &config) : config_(config), impl_(std::make_unique<Impl>()) {
  Impl &m = *impl_;
  m.cfg = config;
  if (m.cfg.turbine.diameter_m <= 0.0) lw_turbine_dtu10mw(&m.cfg.turbine);
  config_ = m.cfg;
  n_ = m.n = static_cast<int>(m.cfg.x_m.size());
  if (n_ < 1 || m.cfg.y_m.size() != m.cfg.x_m.size()) throw std::invalid_argument("layout: x and y differ in length or are empty");
  if (!(m.cfg.dt_s > 0.0) || !(m.cfg.yaw_rate_max_deg_s > 0.0) || !(m.cfg.particle_spacing_D > 0.0))
    throw std::invalid_argument("dt, yaw rate and particle spacing must be positive");
  m.diameter_m = m.cfg.turbine.diameter_m;
  m.radius_m = 0.5 * m.diameter_m;
  m.hub_m = m.cfg.turbine.hub_height_m;
  m.max_per_turbine = static_cast<int>(std::ceil(m.cfg.wake_length_D / m.cfg.particle_spacing_D)) + 8;
  m.ring.assign(m.n, {});
  for (auto &r : m.ring) r.reserve(m.max_per_turbine);
  m.release_every_steps = std::max(1, static_cast<int>(std::lround(m.cfg.release_interval_s / m.cfg.dt_s)));
  m.rotor_history.assign(m.n, {});
  m.heading_target_deg.assign(m.n, 0.0);
  m.heading_ref_deg.assign(m.n, 0.0);
  m.yaw_direction.assign(m.n, 0);
  m.truth.assign(m.n, TurbineTruth{});
  m.power_inst_w.assign(m.n, 0.0);
  m.rotor_lateral_mps.assign(m.n, 0.0);
  m.measured.assign(m.n, TurbineMeasurement{});
  m.failures.reserve(kMaxFailures);
  m.yaw_rate_scale.assign(m.n, 1.0);
  m.stuck_ws_mps.assign(m.n, std::nan(""));
  m.last_sent.assign(m.n, TurbineMeasurement{});
  if (SUNContext_Create(nullptr, &m.sun) != 0) throw std::runtime_error("SUNContext_Create failed");
  m.build_cvode(64 + 8 * m.n);
}

Farm::~Farm() {
  Impl &m = *impl_;
  if (m.cvode) CVodeFree(&m.cvode);
  if (m.nls) SUNNonlinSolFree(m.nls);
  if (m.y) N_VDestroy(m.y);
  if (m.abstol) N_VDestroy(m.abstol);
  if (m.sun) SUNContext_Free(&m.sun);
}

bool Farm::reset(uint64_t seed, uint64_t field, const Scenario &scenario, const double *initial_yaw_offset_deg,
                 std::string *error) {
  std::string why;
  if (!validate_scenario(scenario, &why)) {
    if (error) *error = "impossible scenario: " + why;
    return false;
  }
  if (initial_yaw_offset_deg) {
    for (int i = 0; i < n_; ++i) {
      if (!std::isfinite(initial_yaw_offset_deg[i]) || std::fabs(initial_yaw_offset_deg[i]) > 90.0) {
        if (error) *error = "initial yaw offset of turbine " + std::to_string(i) + " is not within +/-90 deg";
        return false;
      }
    }
  }
  Impl &m = *impl_;
  m.clock = std::make_unique<ScenarioClock>(scenario, splitmix64(seed ^ 0x5CE7A210ULL));
  m.clock->advance_to(0.0);
  m.inflow = m.clock->current();
  m.flow = frame_of(m.inflow.wd_deg);
  m.box_frame = m.flow;
  m.sigma_u_mps = m.inflow.ti * m.inflow.ws_mps;
  m.omega_filter = 2.0 * 3.14159265358979323846 * m.inflow.ws_mps / (m.cfg.meander_cutoff_D * m.diameter_m);
  m.step_t0 = 0.0;
  m.box_offset_x = m.box_offset_y = 0.0;

  // Turbulence: the field's own box (shared by the envs of this process that run the same field,
  // kept in a bounded cache), entered at a seeded random place.
  TurbulenceConfig tc = m.cfg.turbulence;
  tc.seed = splitmix64(field);
  m.box = m.cfg.ambient_turbulence ? shared_turbulence_box(tc) : nullptr;
  if (m.cfg.added_turbulence && m.cfg.ambient_turbulence) {
    TurbulenceConfig small;
    small.nx = 256;
    small.ny = 16;
    small.nz = 16;
    small.dx_m = small.dy_m = small.dz_m = 8.0;
    small.length_scale_m = 8.0;
    small.gamma_shear = 0.0;
    small.seed = tc.seed ^ 0xADDED;
    m.small_box = shared_turbulence_box(small);
  } else {
    m.small_box.reset();
  }
  std::mt19937_64 place(splitmix64(seed ^ 0xB0C5ULL));
  m.box_shift_x = (static_cast<double>(place() >> 11) * 0x1.0p-53) * tc.nx * tc.dx_m;
  m.box_shift_y = (static_cast<double>(place() >> 11) * 0x1.0p-53) * tc.ny * tc.dy_m;
  m.sensor_rng.seed(splitmix64(seed ^ 0x5E5508ULL));
  m.failure_rng.seed(splitmix64(seed ^ 0xFA11ED5ULL));
  std::fill(m.stuck_ws_mps.begin(), m.stuck_ws_mps.end(), std::nan(""));
  m.update_actuator_failures(0.0);

  // Deficit tables for the scenario's TI range.
  double ti_low = m.inflow.ti, ti_high = m.inflow.ti;
  for (const auto *sch : {&scenario.ti}) {
    ti_low = std::min({ti_low, sch->value, sch->kind == Schedule::Kind::Constant ? sch->value : sch->value_after});
    ti_high = std::max({ti_high, sch->value, sch->kind == Schedule::Kind::Constant ? sch->value : sch->value_after});
    if (sch->kind == Schedule::Kind::Wander) {
      ti_low = std::min(ti_low, sch->low);
      ti_high = std::max(ti_high, sch->high);
    }
    for (double v : sch->series_value) {
      ti_low = std::min(ti_low, v);
      ti_high = std::max(ti_high, v);
    }
  }
  m.table = shared_ainslie_table(ti_low, ti_high, 2.0 * m.cfg.wake_length_D);

  // State: headings at wd - offset, no particles.
  N_VConst(0.0, m.y);
  double *s = m.state();
  for (int i = 0; i < n_; ++i) {
    const double offset = initial_yaw_offset_deg ? initial_yaw_offset_deg[i] : 0.0;
    // The state is the heading's change since the reset: CVODE's relative tolerance then acts on
    // the yaw movement, not on a compass value of ~270 deg.
    m.heading_ref_deg[i] = wrap360(m.inflow.wd_deg - offset);
    s[m.heading_index(i)] = 0.0;
    m.heading_target_deg[i] = m.heading_ref_deg[i];
    m.yaw_direction[i] = 0;
    m.ring[i].clear();
  }
  m.n_active = 0;
  // Nothing of an earlier episode may reach this one: the integrator starts from its canonical
  // pool size (its error norm averages over the pool) and without the last episode's step size.
  m.build_cvode(64 + 8 * n_);
  s = m.state();
  for (int i = 0; i < n_; ++i) s[m.heading_index(i)] = 0.0;
  m.last_h_s = 0.0;
  t_s_ = 0.0;
  m.update_truth();
  if (m.cfg.power_lag_s > 0.0) {  // start in equilibrium
    for (int i = 0; i < n_; ++i) s[m.power_index(i)] = m.power_inst_w[i];
    m.update_truth();
  }
  for (auto &h : m.rotor_history) h.clear();
  m.record_rotor_states(0.0);
  m.release_and_retire();
  m.compact();
  m.steps_since_reset = 0;
  m.needs_reinit = true;
  m.sample_measurements();
  if (error) error->clear();
  return true;
}

bool Farm::set_yaw_command(const double *yaw_offset_deg, const int8_t *valid, std::string *error) {
  if (!yaw_offset_deg) {
    if (error) *error = "no yaw command";
    return false;
  }
  for (int i = 0; i < n_; ++i) {
    if (valid && !valid[i]) continue;
    if (!std::isfinite(yaw_offset_deg[i]) || std::fabs(yaw_offset_deg[i]) > 90.0) {
      if (error) *error = "yaw command of turbine " + std::to_string(i) + " is not a finite offset within +/-90 deg";
      return false;
    }
  }
  Impl &m = *impl_;
  for (int i = 0; i < n_; ++i)
    if (!valid || valid[i]) m.heading_target_deg[i] = wrap360(m.inflow.wd_deg - yaw_offset_deg[i]);
  if (m.update_yaw_motion()) m.needs_reinit = true;  // the actuator rates jump
  return true;
}

bool Farm::step(std::string *error) {
  Impl &m = *impl_;
  if (!m.clock) {
    if (error) *error = "step before reset";
    return false;
  }
  const double t0 = t_s_, t1 = t_s_ + m.cfg.dt_s;
  if (m.update_actuator_failures(t0)) m.needs_reinit = true;  // an actuator failed or recovered
  // CVODE restarts only after a release event changed the state; between events it carries on
  // (yaw commands and scenario changes only make the right-hand side jump at a stop time).
  if (m.needs_reinit && CVodeReInit(m.cvode, t0, m.y) != CV_SUCCESS) {
    if (error) *error = "CVODE re-initialisation failed";
    return false;
  }
  m.needs_reinit = false;
  CVodeSetStopTime(m.cvode, t1);
  // Start from the last step size instead of CVODE's estimate (a restart costs extra RHS calls).
  if (m.last_h_s > 0.0) CVodeSetInitStep(m.cvode, std::min(m.last_h_s, m.cfg.dt_s));
  sunrealtype t_reached = t0;
  int flag = CV_SUCCESS;
  // At most one stop per actuator and a few spare: each root switches a motion off.
  for (int stops = 0; stops <= 2 * n_ + 4; ++stops) {
    flag = CVode(m.cvode, t1, m.y, &t_reached, CV_NORMAL);
    if (flag != CV_ROOT_RETURN) break;
    std::vector<int> roots(static_cast<size_t>(n_), 0);
    CVodeGetRootInfo(m.cvode, roots.data());
    for (int i = 0; i < n_; ++i)
      if (roots[i]) m.yaw_direction[i] = 0;  // arrived: hold
    m.needs_reinit = true;  // the rates jumped
    if (t_reached >= t1 - 1e-9 * m.cfg.dt_s) {
      flag = CV_SUCCESS;
      break;
    }
    if (CVodeReInit(m.cvode, t_reached, m.y) != CV_SUCCESS) break;
    m.needs_reinit = false;
    CVodeSetStopTime(m.cvode, t1);
  }
  sunrealtype h_last = 0.0;
  if (CVodeGetLastStep(m.cvode, &h_last) == CV_SUCCESS && h_last > 0.0) m.last_h_s = h_last;
  if (flag < 0) {
    if (error) *error = "CVODE failed (flag " + std::to_string(flag) + ") at t = " + std::to_string(t_reached);
    return false;
  }
  t_s_ = t1;
  // Step boundary: the box offset advances, then the scenario may change the inflow.
  m.box_offset_x += m.inflow.ws_mps * m.flow.ex * m.cfg.dt_s;
  m.box_offset_y += m.inflow.ws_mps * m.flow.ey * m.cfg.dt_s;
  m.step_t0 = t1;
  m.clock->advance_to(t1);
  m.inflow = m.clock->current();
  m.flow = frame_of(m.inflow.wd_deg);
  m.sigma_u_mps = m.inflow.ti * m.inflow.ws_mps;
  m.omega_filter = 2.0 * 3.14159265358979323846 * m.inflow.ws_mps / (m.cfg.meander_cutoff_D * m.diameter_m);
  m.update_truth();
  m.record_rotor_states(t1);
  if (++m.steps_since_reset % m.release_every_steps == 0) {
    m.release_and_retire();
    m.compact();
    m.needs_reinit = true;
  }
  m.sample_measurements();
  return true;
}

bool Farm::add_failure(const Failure &failure, std::string *error) {
  std::string why;
  if (!validate_failure(failure, n_, &why)) {
    if (error) *error = why;
    return false;
  }
  if (static_cast<int>(impl_->failures.size()) >= kMaxFailures) {
    if (error) *error = "at most " + std::to_string(kMaxFailures) + " failures per env";
    return false;
  }
  impl_->failures.push_back(failure);  // within the reserved capacity
  return true;
}

void Farm::clear_failures() { impl_->failures.clear(); }

int Farm::n_failures() const { return static_cast<int>(impl_->failures.size()); }

InflowState Farm::truth() const { return impl_->inflow; }

void Farm::measurements(TurbineMeasurement *out) const {
  std::copy(impl_->measured.begin(), impl_->measured.end(), out);
}

void Farm::turbine_truth(TurbineTruth *out) const { std::copy(impl_->truth.begin(), impl_->truth.end(), out); }

int Farm::n_particles() const {
  int count = 0;
  for (const auto &r : impl_->ring) count += static_cast<int>(r.size());
  return count;
}

void Farm::flow_field(int n_points, const double *x_m, const double *y_m, double *ws_out) const {
  const Impl &m = *impl_;
  for (int k = 0; k < n_points; ++k) ws_out[k] = m.point_wind(x_m[k], y_m[k], m.hub_m, t_s_, -1, nullptr);
}

void Farm::wake_path(int turbine, std::vector<double> *downstream_m, std::vector<double> *crosswind_m) const {
  const Impl &m = *impl_;
  downstream_m->clear();
  crosswind_m->clear();
  if (turbine < 0 || turbine >= n_) return;
  const double *s = m.state();
  for (int slot : m.ring[turbine]) {
    const double *q = s + m.slot_index(slot);
    const double dx = q[0] - m.cfg.x_m[turbine], dy = q[1] - m.cfg.y_m[turbine];
    downstream_m->push_back(dx * m.flow.ex + dy * m.flow.ey);
    crosswind_m->push_back(dx * m.flow.nx + dy * m.flow.ny);
  }
}

}  // namespace sim
