// Tests of simulator/core/ainslie.*: the Ainslie/Madsen wake profile against DYNAMIKS 0.0.7 /
// jDWM 0.8 reference numbers, its physics (momentum, recovery, monotonicity), and the table
// against direct marching. Plain main(): prints each failed check, returns non-zero on failure.
#include "simulator/core/ainslie.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include "test_check.h"

namespace {


// Deterministic uniform numbers in [0, 1) (splitmix64).
struct Rng {
  std::uint64_t s;
  double next() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return static_cast<double>(z >> 11) * (1.0 / 9007199254740992.0);
  }
};

// Linear interpolation of a profile in r (numpy.interp semantics, U = 1 beyond r_max).
double profile_u_at(const sim::AinslieProfile &p, double r) {
  const auto &rs = p.r_R();
  const auto &u = p.U();
  if (r >= rs.back()) return 1.0;
  const std::size_t j = std::min(static_cast<std::size_t>(r / (rs[1] - rs[0])), rs.size() - 2);
  const double w = (r - rs[j]) / (rs[j + 1] - rs[j]);
  return u[j] + w * (u[j + 1] - u[j]);
}

// Momentum deficit 2 int_0^rmax U (1 - U) r dr (trapezoidal), conserved by the thin-shear-layer
// equations while the wake stays inside the domain (no pressure term, U = 1 at r_max).
double momentum_deficit(const sim::AinslieProfile &p) {
  const auto &r = p.r_R();
  const auto &u = p.U();
  double s = 0.0;
  for (std::size_t i = 0; i + 1 < r.size(); ++i) {
    const double f0 = u[i] * (1.0 - u[i]) * r[i], f1 = u[i + 1] * (1.0 - u[i + 1]) * r[i + 1];
    s += 0.5 * (f0 + f1) * (r[i + 1] - r[i]);
  }
  return 2.0 * s;
}

// ---------------------------------------------------------------------------------------------
// Reference numbers. Source: tests/data/dynamiks_units.json, "ainslie_ws10_ti007" (DYNAMIKS
// 0.0.7 / jDWM 0.8 jDWMAinslieGenerator defaults, DTU 10 MW at 10 m/s: Ct 0.814, TI 0.07;
// r/R = 0, 0.06, ..., 3).
// ---------------------------------------------------------------------------------------------
const double kRefA[18] = {  // "a_r", indices 0..17 (0 beyond)
    0, 0.11948899465652378, 0.27458752729584046, 0.32278185426271044, 0.32813150870179059,
    0.32830633620859173, 0.32819944182185029, 0.32798983448964242, 0.32759369361695656,
    0.32684511311826014, 0.32543048822895615, 0.32275690227550952, 0.31770184598997403,
    0.30812991607318363, 0.28990786593636997, 0.25451266736187678, 0.17931502814045491, 0};
const double kRefU0[23] = {  // "U0_bc", indices 0..22 (1 beyond)
    1, 0.75044423662631776, 0.46153348274105122, 0.38313832276352788, 0.35019821645638888,
    0.34371337305278626, 0.34347234173929037, 0.3434851705351914, 0.34367119137346364,
    0.3439720088283772, 0.34450210852463664, 0.34531411558825775, 0.34649406964220458,
    0.34857274253177456, 0.35202090707682354, 0.35734858884364201, 0.36523923555494558,
    0.37988514490653641, 0.40500993929815782, 0.44841582711034578, 0.53070629262125035,
    0.72168243617689976, 1};

struct RefStation {
  double x_D, x_R_evolved, centre_def, max_def, disc_def, width_R, visc;
};
// "downstream": x_over_D, evolved_x_over_R, centreline_deficit_1_minus_U0,
// max_deficit_1_minus_minU, rotor_avg_deficit_disc_R_exact, wake_width_95pct_over_R,
// eddy_visc_last_step.visc_nondim
const RefStation kRefStations[] = {
    {0.5, 0.99999999999999989, 0.13460270027130605, 0.65610009439384998, 0.64030978941097239, 1.11, 0.0015891843911643162},
    {1, 2, 0.34186977768954241, 0.65452561929085795, 0.63161517422446645, 1.11, 0.0028133877647934132},
    {2, 4, 0.55673081484785902, 0.63764102920941923, 0.58450402973056859, 1.17, 0.0052739461852715271},
    {3, 5.9999999999999929, 0.60274425554346456, 0.61235226630647732, 0.52424512099988518, 1.23, 0.0055788863240547795},
    {4, 7.9999999999999858, 0.60507373272546883, 0.60507373272546883, 0.47371732746167927, 1.29, 0.0059155673820461725},
    {5, 9.9999999999999787, 0.58520577281776798, 0.58520577281776798, 0.43133529243568391, 1.35, 0.006246140290510043},
    {6, 11.999999999999972, 0.55400874012438994, 0.55400874012438994, 0.39576326029084219, 1.41, 0.0065454594807541908},
    {8, 15.999999999999957, 0.48349976589392385, 0.48349976589392385, 0.33974053745316979, 1.53, 0.0074523819541208311},
    {10, 20, 0.41062682070161605, 0.41062682070161605, 0.29241614727455956, 1.65, 0.01034518596933255},
    {12, 24.000000000000004, 0.34787517400625134, 0.34787517400625134, 0.25412542542857575, 1.83, 0.0098443820316052449},
    {15, 29.999999999999996, 0.28515555890357502, 0.28515555890357502, 0.21591781530682486, 1.95, 0.0093614116995696731},
};
// "profiles_at_xD" U and V at grid indices kProfIdx, for x = 2, 5, 10 D.
const int kProfIdx[10] = {0, 4, 8, 12, 16, 17, 20, 25, 30, 40};
const double kProfXD[3] = {2, 5, 10};
const double kProfU[3][10] = {
    {0.44326918515214098, 0.39741648234129728, 0.36279946091835097, 0.38584988047849794, 0.5166295867390418,
     0.5757767983734362, 0.79613262449000455, 0.99110511982893224, 0.99996385123238751, 0.99999999998830869},
    {0.41479422718223197, 0.42979074771681031, 0.47794569410390675, 0.57206014407417383, 0.70823882281186368,
     0.7452202811045685, 0.84979945788257283, 0.9620976946406945, 0.9953446256536912, 0.99999169314837455},
    {0.58937317929838395, 0.6062457483024094, 0.65025502592225548, 0.71607514697322094, 0.7928636990748118,
     0.81218410591420465, 0.86698780660699792, 0.9381488149613566, 0.97800343862024153, 0.99884684793395262}};
const double kProfV[3][10] = {
    {0, 0.0024592314609557988, 2.9798996397056811e-06, -0.0043150779748667, -0.014018497335468352,
     -0.017072533992511491, -0.023037147507353417, -0.01800034311597527, -0.014533094994645052,
     -0.010896610193847231},
    {0, -0.0018164556869960352, -0.0043648826652993213, -0.0074147081890566773, -0.0096065965973332942,
     -0.0098314566836728064, -0.0095809960502720951, -0.0072669900692036585, -0.0053452911793363932,
     -0.0038453680716904739},
    {0, -0.0022033122284099028, -0.0041009586713620762, -0.0053927514077096303, -0.0058511448314688451,
     -0.0058274682896674824, -0.0054630833694611775, -0.0042281709976680851, -0.0029372947654775381,
     -0.0016397114022424254}};

// Two further release states, not in the JSON: computed with jDWM 0.8 (BoundaryCondition.madsen,
// EddyViscosityModel.madsen, Solvers.implicit) on DYNAMIKS 0.0.7's InductionMatch induction (tsr 7)
// and its marching rule, by the author of this test. Ct 1.1 exercises the 0.47 clip (a_hat 0.53).
// {x_R, 1 - U(0), 1 - U_min}
struct RefExtra {
  double ct, ti;
  double st[4][3];
};
const RefExtra kRefExtra[2] = {
    {1.1, 0.05,
     {{4, 0.84129869691052661, 0.90496354452986782},
      {10, 0.79651641262674344, 0.79651641262674344},
      {20, 0.55079290704046813, 0.55079290704046813},
      {40, 0.3050725285517647, 0.3050725285517647}}},
    {0.4, 0.14,
     {{4, 0.23194851643309755, 0.24920451143342914},
      {10, 0.22454558574478645, 0.22454558574478645},
      {20, 0.1578761063890598, 0.1578761063890598},
      {40, 0.090658135288231079, 0.090658135288231079}}},
};

// README: "the marching matches jDWM 0.8 to 2e-13, its boundary condition to 2e-12".
constexpr double kMarchingBound = 2e-13;
constexpr double kBoundaryConditionBound = 2e-12;

// (1) Boundary condition for Ct 0.814 vs DYNAMIKS. Same formulas, so agreement is to round-off
// (measured: a 7.6e-14, U 1.06e-12; the U residue is scipy.quad's tolerance in DYNAMIKS' a_hat).
void test_boundary_condition() {
  const sim::AinslieConfig cfg;
  const sim::AinslieProfile p(cfg, 0.814, 0.07);
  CHECK(p.r_R().size() == 51);
  CHECK(p.U().size() == 51 && p.V().size() == 51);
  CHECK_NEAR(sim::AinslieProfile::ct2a_madsen(0.814), 0.28669700821519994, 1e-15);
  double da = 0.0, du = 0.0;
  for (std::size_t i = 0; i < 51; ++i) {
    const double ra = i < 18 ? kRefA[i] : 0.0;
    const double ru = i < 23 ? kRefU0[i] : 1.0;
    da = std::max(da, std::fabs(p.induction()[i] - ra));
    du = std::max(du, std::fabs(p.U()[i] - ru));
    CHECK(p.V()[i] == 0.0);
  }
  std::printf("(1) boundary condition Ct 0.814: max |a - a_ref| = %.2e, max |U0 - U0_ref| = %.2e\n", da, du);
  CHECK(da <= kMarchingBound);
  CHECK(du <= kBoundaryConditionBound);
  CHECK(p.induction()[0] == 0.0 && p.U()[0] == 1.0);  // root correction: no induction on the axis
  CHECK(p.x_R() == 0.0 && p.n_steps() == 0);
  // The area mean of the (continuous) corrected induction is a(Ct); the piecewise-linear grid
  // values fall slightly short (0.2852 vs 0.2867), as in jDWM. Trapezoid over a fine r grid:
  {
    double s = 0.0;
    const int n = 20000;
    for (int k = 0; k < n; ++k) {
      const double r0 = static_cast<double>(k) / n, r1 = static_cast<double>(k + 1) / n;
      auto a_at = [&](double r) {
        const std::size_t j = std::min(static_cast<std::size_t>(r / 0.06), std::size_t{49});
        const double w = (r - p.r_R()[j]) / 0.06;
        return p.induction()[j] + w * (p.induction()[j + 1] - p.induction()[j]);
      };
      s += 0.5 * (a_at(r0) * r0 + a_at(r1) * r1) * (r1 - r0);
    }
    CHECK_NEAR(2.0 * s, 0.28524, 2e-4);
  }
}

// (2) Downstream deficits vs DYNAMIKS at the JSON's stations (marched in increasing order as
// DYNAMIKS did). Measured |diff| <= 1.5e-13 for centreline/max deficit, width exact, viscosity
// 5e-16, full profiles 1.6e-13; disc average 5e-7 (DYNAMIKS' "exact" disc integral vs our exact
// piecewise-linear one: a different quadrature, not the marching).
void test_downstream_vs_dynamiks() {
  const sim::AinslieConfig cfg;
  sim::AinslieProfile p(cfg, 0.814, 0.07);
  double d_c = 0, d_m = 0, d_d = 0, d_w = 0, d_v = 0;
  std::printf("(2) x/D   1-U(0) ours        diff      disc-avg ours     diff\n");
  for (const RefStation &s : kRefStations) {
    p.march_to(s.x_D * 2.0);
    CHECK_NEAR(p.x_R(), s.x_R_evolved, 1e-12);
    const double c = 1.0 - p.U()[0], m = 1.0 - p.u_min(), dd = p.disc_average_deficit(1.0);
    std::printf("    %4.1f  %.12f  %+.1e  %.12f  %+.1e\n", s.x_D, c, c - s.centre_def, dd, dd - s.disc_def);
    d_c = std::max(d_c, std::fabs(c - s.centre_def));
    d_m = std::max(d_m, std::fabs(m - s.max_def));
    d_d = std::max(d_d, std::fabs(dd - s.disc_def));
    d_w = std::max(d_w, std::fabs(p.wake_width_R() - s.width_R));
    d_v = std::max(d_v, std::fabs(p.last_eddy_viscosity() - s.visc));
  }
  std::printf("    max |diff|: centreline %.1e, max deficit %.1e, disc avg %.1e, width %.1e, visc %.1e\n", d_c,
              d_m, d_d, d_w, d_v);
  CHECK(d_c <= kMarchingBound);
  CHECK(d_m <= kMarchingBound);
  CHECK(d_d < 1e-6);
  CHECK(d_w <= 1e-15);
  CHECK(d_v <= kMarchingBound);

  // Full profiles at 2, 5, 10 D (fresh profiles marched straight there).
  double du = 0, dv = 0;
  for (int k = 0; k < 3; ++k) {
    sim::AinslieProfile q(cfg, 0.814, 0.07);
    q.march_to(kProfXD[k] * 2.0);
    for (int m = 0; m < 10; ++m) {
      du = std::max(du, std::fabs(q.U()[kProfIdx[m]] - kProfU[k][m]));
      dv = std::max(dv, std::fabs(q.V()[kProfIdx[m]] - kProfV[k][m]));
    }
  }
  std::printf("    profiles 2/5/10 D: max |U - U_ref| %.1e, max |V - V_ref| %.1e\n", du, dv);
  CHECK(du <= kMarchingBound);
  CHECK(dv <= kMarchingBound);

  // Two more states computed with jDWM (see kRefExtra), incl. the clipped induction.
  double de = 0;
  for (const RefExtra &e : kRefExtra) {
    sim::AinslieProfile q(cfg, e.ct, e.ti);
    for (const auto &st : e.st) {
      q.march_to(st[0]);
      de = std::max(de, std::fabs(1.0 - q.U()[0] - st[1]));
      de = std::max(de, std::fabs(1.0 - q.u_min() - st[2]));
    }
  }
  std::printf("    jDWM Ct 1.1/TI 0.05 and Ct 0.4/TI 0.14: max |diff| %.1e\n", de);
  CHECK(de <= kMarchingBound);
}

// (3) Physics: momentum-deficit conservation in the far wake, recovery, TI dependence.
void test_momentum_and_recovery() {
  const sim::AinslieConfig cfg;
  // Momentum deficit M = 2 int U (1 - U) r dr: the thin-shear-layer equations conserve it while the
  // wake is inside the domain (measured: within 0.5 %); later the U = 1 condition at r_max = 3 R
  // absorbs it (M falls ~6 % by 30 R at TI 0.15, 12 % by 80 R at TI 0.07). The near-wake boundary
  // condition is not momentum-exact either: 2 M(0) = 0.766 for Ct 0.814 (the Madsen BC, f_w).
  {
    struct Case {
      double ti, x_to;
    };
    for (const Case cs : {Case{0.07, 30.0}, Case{0.15, 20.0}}) {
      sim::AinslieProfile p(cfg, 0.814, cs.ti);
      if (cs.ti == 0.07) CHECK_NEAR(2.0 * momentum_deficit(p), 0.766, 0.002);
      p.march_to(4.0);
      const double m0 = momentum_deficit(p);
      double worst = 0.0;
      for (double x = 5.0; x <= cs.x_to + 1e-9; x += 1.0) {
        p.march_to(x);
        worst = std::max(worst, std::fabs(momentum_deficit(p) / m0 - 1.0));
      }
      std::printf("(3) momentum deficit, Ct 0.814, TI %.2f, 4 R .. %.0f R: M(4 R) = %.4f, max rel change %.2e\n",
                  cs.ti, cs.x_to, m0, worst);
      CHECK(worst < 0.01);
    }
  }
  // Recovery: the maximum deficit never grows; the centreline deficit (small at first: the root
  // correction leaves a hole on the axis) rises to one peak and then only falls; U -> 1 far
  // downstream; the peak comes earlier at higher TI.
  for (double ct : {0.3, 0.814, 1.0}) {
    double prev_peak_x = 1e9;
    for (double ti : {0.03, 0.07, 0.15}) {
      sim::AinslieProfile p(cfg, ct, ti);
      double prev_max = 1.0 - p.u_min(), prev_c = 1.0 - p.U()[0], peak_x = 0.0;
      bool max_ok = true, centre_ok = true, falling = false;
      for (int k = 1; k <= 2000; ++k) {  // to 200 R = 100 D
        p.march_to(0.1 * k);
        const double m = 1.0 - p.u_min(), c = 1.0 - p.U()[0];
        if (m > prev_max + 1e-12) max_ok = false;
        if (c < prev_c && !falling) {
          falling = true;
          peak_x = p.x_R() - cfg.dx_R;
        }
        if (falling && c > prev_c + 1e-12) centre_ok = false;
        prev_max = m;
        prev_c = c;
      }
      if (!max_ok || !centre_ok)
        std::fprintf(stderr, "recovery not monotone for ct %g ti %g (max %d centre %d)\n", ct, ti, max_ok,
                     centre_ok);
      CHECK(max_ok);
      CHECK(centre_ok);
      CHECK(falling && peak_x < 25.0);
      CHECK(peak_x < prev_peak_x);
      prev_peak_x = peak_x;
      CHECK(1.0 - p.u_min() < 0.1);  // at 100 D
      CHECK(p.u_min() > 0.0 && *std::max_element(p.U().begin(), p.U().end()) <= 1.0 + 1e-9);
    }
  }
  // Higher TI recovers faster (beyond the near wake).
  for (double x : {6.0, 10.0, 20.0, 40.0}) {
    double prev = 2.0;
    for (double ti : {0.02, 0.05, 0.07, 0.10, 0.15, 0.25}) {
      sim::AinslieProfile p(cfg, 0.814, ti);
      p.march_to(x);
      const double d = p.disc_average_deficit(1.0);
      CHECK(d < prev);
      prev = d;
    }
  }
  {
    sim::AinslieProfile p(cfg, 0.814, 0.07);
    p.march_to(2000.0);  // 1000 D
    CHECK(1.0 - p.u_min() < 0.02);
  }
}

// (5) More thrust, more deficit (disc average and maximum, all x). Beyond Ct ~ 1.05 the induction
// is clipped at 0.47, so the boundary condition's maximum deficit (1 - 2 * 0.47) stops growing.
void test_monotone_in_ct() {
  const sim::AinslieConfig cfg;
  for (double ti : {0.04, 0.1}) {
    std::vector<sim::AinslieProfile> ps;
    for (int k = 0; k <= 12; ++k) ps.emplace_back(cfg, 0.1 * k, ti);
    for (double x : {0.0, 1.0, 4.0, 10.0, 20.0, 40.0}) {
      double prev_d = -1.0, prev_m = -1.0;
      for (std::size_t k = 0; k < ps.size(); ++k) {
        sim::AinslieProfile &p = ps[k];
        p.march_to(x);
        const double d = p.disc_average_deficit(1.0), m = 1.0 - p.u_min();
        CHECK(d > prev_d);
        if (k <= 10) CHECK(m > prev_m);
        else CHECK(m >= prev_m - 1e-15);
        prev_d = d;
        prev_m = m;
      }
    }
  }
  const sim::AinslieProfile clipped(cfg, 1.2, 0.07);
  CHECK_NEAR(1.0 - clipped.u_min(), 2.0 * 0.47, 1e-12);  // U_min = 1 - 2 * 0.47
  const sim::AinslieProfile p0(cfg, 0.0, 0.07);
  for (double u : p0.U()) CHECK(u == 1.0);  // no thrust, no wake
}

// (4) Table vs direct marching.
//
// At nodes the table holds exactly what march_to(k dx) gives, so lookups there are bitwise equal.
// Between nodes the error is that of linear interpolation of the discrete model, whose profiles
// are only piecewise smooth in Ct (kinks where an expanded boundary-condition radius crosses a grid
// radius, and where the 95 % width b steps by one grid annulus), and steep near Ct = 1 (the Madsen
// expansion (1 - a)/(1 - 2a) grows without bound as a -> 0.5). Bounds below are per region,
// about 1.5 x the maxima measured on this sample; the measured maxima are printed.
struct Region {
  const char *name;
  double ct_lo, ct_hi, x_lo, x_hi;
  double bound_point;  // max |U_table - U_direct| at any r
  double bound_disc;   // max |disc-average deficit difference| over a rotor at 0 or 1 R offset
  double worst_point = 0.0, worst_disc = 0.0;
};

template <class F>
double disc_average(F deficit_at_r, double y0) {
  double a = 0.0, wsum = 0.0;
  for (int i = 0; i < 16; ++i) {
    const double rr = (i + 0.5) / 16.0;
    for (int k = 0; k < 24; ++k) {
      const double th = 2.0 * 3.14159265358979323846 * (k + 0.5) / 24.0;
      const double y = y0 + rr * std::cos(th), z = rr * std::sin(th);
      a += rr * deficit_at_r(std::sqrt(y * y + z * z));
      wsum += rr;
    }
  }
  return a / wsum;
}

void sample_regions(const sim::AinslieTable &table, bool random_ti, Region *regions, int n_regions,
                    int n_samples, Rng &rng) {
  const sim::AinslieConfig &cfg = table.config();
  const auto &tis = table.ti_nodes();
  for (int n = 0; n < n_samples; ++n) {
    const double ti = random_ti ? tis.front() + (tis.back() - tis.front()) * rng.next() : tis.front();
    const double ct = rng.next(), x = table.x_max_R() * rng.next();
    sim::AinslieProfile p(cfg, ct, ti);
    p.march_to(x);
    Region *reg = nullptr;
    for (int k = 0; k < n_regions; ++k)
      if (ct > regions[k].ct_lo && ct <= regions[k].ct_hi && x >= regions[k].x_lo && x < regions[k].x_hi)
        reg = &regions[k];
    if (reg == nullptr) continue;
    for (int m = 0; m <= 64; ++m) {
      const double r = 0.05 * m;
      reg->worst_point = std::max(reg->worst_point, std::fabs(table.deficit(ti, ct, x, r) - (1.0 - profile_u_at(p, r))));
    }
    for (double y0 : {0.0, 1.0}) {
      const double a = disc_average([&](double r) { return table.deficit(ti, ct, x, r); }, y0);
      const double b = disc_average([&](double r) { return 1.0 - profile_u_at(p, r); }, y0);
      reg->worst_disc = std::max(reg->worst_disc, std::fabs(a - b));
    }
  }
  for (int k = 0; k < n_regions; ++k) {
    const Region &g = regions[k];
    std::printf("      %-28s max |dU| %.2e (bound %.0e), rotor average %.2e (bound %.0e)\n", g.name, g.worst_point,
                g.bound_point, g.worst_disc, g.bound_disc);
    CHECK(g.worst_point <= g.bound_point);
    CHECK(g.worst_disc <= g.bound_disc);
  }
}

void test_table() {
  const sim::AinslieConfig cfg;
  std::vector<double> cts;
  for (int k = 0; k <= 40; ++k) cts.push_back(0.025 * k);
  const std::vector<double> tis = {0.04, 0.08, 0.12, 0.16};
  const double x_max = 40.0;  // 20 D
  const auto t0 = std::chrono::steady_clock::now();
  const sim::AinslieTable table(cfg, tis, cts, x_max);
  const double build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const sim::AinslieTable table1(cfg, {0.07}, cts, x_max);  // one TI node: the scenario's TI
  std::printf("(4) table 4 TI x 41 Ct x %zu x x 51 r: %.1f MB, built in %.2f s; 1 TI node: %.1f MB\n", table.n_x(),
              static_cast<double>(table.memory_bytes()) / 1e6, build_s,
              static_cast<double>(table1.memory_bytes()) / 1e6);
  CHECK(table.n_x() == 401);
  CHECK(table.x_max_R() == 40.0);

  // Exactly equal at nodes: node (ti_i, ct_j, k dx, r_m) == fresh march_to(k dx); slices too.
  Rng rng{12345};
  int node_mismatch = 0;
  for (int n = 0; n < 60; ++n) {
    const std::size_t i = static_cast<std::size_t>(rng.next() * 4.0);
    const std::size_t j = static_cast<std::size_t>(rng.next() * 41.0);
    const std::size_t k = static_cast<std::size_t>(rng.next() * 401.0);
    sim::AinslieProfile p(cfg, cts[j], tis[i]);
    const double x = static_cast<double>(k) * cfg.dx_R;
    p.march_to(x);
    const sim::AinslieTable::Slice sl = table.slice(tis[i], cts[j], x);
    if (table.max_deficit(tis[i], cts[j], x) != 1.0 - p.u_min()) ++node_mismatch;
    if (sl.max_deficit() != 1.0 - p.u_min()) ++node_mismatch;
    for (std::size_t m = 0; m < p.r_R().size(); ++m) {
      if (table.deficit(tis[i], cts[j], x, p.r_R()[m]) != 1.0 - p.U()[m]) ++node_mismatch;
      if (m + 1 < p.r_R().size() && sl.deficit(p.r_R()[m]) != 1.0 - p.U()[m]) ++node_mismatch;
    }
  }
  CHECK(node_mismatch == 0);

  // Slices equal point lookups to round-off off-node.
  {
    double e = 0.0;
    for (int n = 0; n < 200; ++n) {
      const double ti = 0.04 + 0.12 * rng.next(), ct = rng.next(), x = 40.0 * rng.next(), r = 3.0 * rng.next();
      const sim::AinslieTable::Slice sl = table.slice(ti, ct, x);
      e = std::max(e, std::fabs(sl.deficit(r) - table.deficit(ti, ct, x, r)));
      e = std::max(e, std::fabs(sl.max_deficit() - table.max_deficit(ti, ct, x)));
      e = std::max(e, std::fabs(sl.deficit_dr(r) - table.deficit_dr(ti, ct, x, r)));
    }
    CHECK(e < 1e-13);
  }

  // Off-node in x only (on TI, Ct nodes): the x interpolation error alone.
  double worst_x_near = 0.0, worst_x_far = 0.0;
  for (int n = 0; n < 120; ++n) {
    const std::size_t i = static_cast<std::size_t>(rng.next() * 4.0);
    const std::size_t j = static_cast<std::size_t>(rng.next() * 41.0);
    const double x = (n % 2 == 0 ? 4.0 : 40.0) * rng.next();
    sim::AinslieProfile p(cfg, cts[j], tis[i]);
    p.march_to(x);
    double e = 0.0;
    for (std::size_t m = 0; m < p.r_R().size(); ++m)
      e = std::max(e, std::fabs(table.deficit(tis[i], cts[j], x, p.r_R()[m]) - (1.0 - p.U()[m])));
    e = std::max(e, std::fabs(table.max_deficit(tis[i], cts[j], x) - (1.0 - p.u_min())));
    (x < 4.0 ? worst_x_near : worst_x_far) = std::max(x < 4.0 ? worst_x_near : worst_x_far, e);
  }
  std::printf("    off-node in x only: max |dU| %.2e for x < 4 R (bound 3e-3), %.2e beyond (bound 5e-4)\n",
              worst_x_near, worst_x_far);
  CHECK(worst_x_near < 3e-3);
  CHECK(worst_x_far < 5e-4);

  // Off-node in every direction, by region.
  std::printf("    off-node, one TI node (0.07), Ct and x random:\n");
  Region one_ti[] = {
      {"ct <= 0.6, all x", -1.0, 0.6, 0.0, 41.0, 3e-3, 5e-4},
      {"0.6 < ct <= 0.85, x < 4 R", 0.6, 0.85, 0.0, 4.0, 3e-2, 3e-3},
      {"0.6 < ct <= 0.85, x >= 4 R", 0.6, 0.85, 4.0, 41.0, 5e-3, 3e-3},
      {"ct > 0.85, x >= 4 R", 0.85, 2.0, 4.0, 41.0, 3e-2, 2e-2},
  };
  sample_regions(table1, false, one_ti, 4, 700, rng);
  std::printf("    off-node, TI nodes 0.04 .. 0.16 step 0.04, TI, Ct, x random:\n");
  Region four_ti[] = {
      {"ct <= 0.85, x < 4 R", -1.0, 0.85, 0.0, 4.0, 3e-2, 5e-3},
      {"ct <= 0.85, x >= 4 R", -1.0, 0.85, 4.0, 41.0, 2e-2, 1e-2},
      {"ct > 0.85, x >= 4 R", 0.85, 2.0, 4.0, 41.0, 4e-2, 3e-2},
  };
  sample_regions(table, true, four_ti, 3, 700, rng);
  std::printf("    off-node, TI nodes 0.06, 0.07, 0.08 (shared_ainslie_table's 0.01 spacing), TI, Ct, x random:\n");
  const sim::AinslieTable table3(cfg, {0.06, 0.07, 0.08}, cts, x_max);
  Region three_ti[] = {
      {"ct <= 0.6, all x", -1.0, 0.6, 0.0, 41.0, 1e-2, 1e-3},
      {"0.6 < ct <= 0.85, x < 4 R", 0.6, 0.85, 0.0, 4.0, 3e-2, 3e-3},
      {"0.6 < ct <= 0.85, x >= 4 R", 0.6, 0.85, 4.0, 41.0, 6e-3, 3e-3},
      {"ct > 0.85, x >= 4 R", 0.85, 2.0, 4.0, 41.0, 3e-2, 2e-2},
  };
  sample_regions(table3, true, three_ti, 4, 700, rng);

  // Edges: beyond r_max 0, beyond x_max held, ct/ti clamped, x < 0 is the boundary condition.
  CHECK(table.deficit(0.08, 0.8, 10.0, 3.0) == 0.0);
  CHECK(table.deficit(0.08, 0.8, 10.0, 5.0) == 0.0);
  CHECK(table.deficit(0.08, 0.8, 55.0, 0.5) == table.deficit(0.08, 0.8, 40.0, 0.5));
  CHECK(table.max_deficit(0.08, 0.8, 55.0) == table.max_deficit(0.08, 0.8, 40.0));
  CHECK(table.deficit(0.01, 0.8, 10.0, 0.5) == table.deficit(0.04, 0.8, 10.0, 0.5));
  CHECK(table.deficit(0.08, 1.5, 10.0, 0.5) == table.deficit(0.08, 1.0, 10.0, 0.5));
  CHECK(table.deficit(0.08, 0.8, -1.0, 0.5) == table.deficit(0.08, 0.8, 0.0, 0.5));
  CHECK(table.deficit(0.08, 0.8, 10.0, -0.5) == table.deficit(0.08, 0.8, 10.0, 0.5));
  CHECK(std::fabs(table.deficit(0.08, 0.0, 10.0, 0.5)) < 1e-12);  // Ct 0: no wake (to round-off)

  // deficit_dr: numpy.gradient of the nodal deficits, interpolated in r^2 (DYNAMIKS); check at
  // nodes against the profile and against the slope of the deficit in between.
  {
    sim::AinslieProfile p(cfg, 0.8, 0.08);
    p.march_to(10.0);
    const auto &r = p.r_R();
    const auto &u = p.U();
    const double dr = r[1] - r[0];
    double e = 0.0;
    for (std::size_t m = 0; m < r.size(); ++m) {
      double g;
      if (m == 0) g = -(u[1] - u[0]) / dr;
      else if (m + 1 == r.size()) g = -(u[m] - u[m - 1]) / dr;
      else g = -(u[m + 1] - u[m - 1]) / (2 * dr);
      e = std::max(e, std::fabs(table.deficit_dr(0.08, 0.8, 10.0, r[m]) - g));
    }
    CHECK(e < 1e-12);
    double e2 = 0.0;
    for (double rr = 0.05; rr < 2.9; rr += 0.1) {
      const double fd = (table.deficit(0.08, 0.8, 10.0, rr + 1e-4) - table.deficit(0.08, 0.8, 10.0, rr - 1e-4)) / 2e-4;
      e2 = std::max(e2, std::fabs(table.deficit_dr(0.08, 0.8, 10.0, rr) - fd));
    }
    std::printf("    deficit_dr: at nodes %.1e from numpy.gradient; %.1e from the slope between nodes\n", e, e2);
    CHECK(e2 < 0.05);
    CHECK(table.deficit_dr(0.08, 0.8, 10.0, 3.5) == 0.0);
  }

  // Single-node axes and non-uniform nodes.
  {
    const sim::AinslieTable t1(cfg, {0.07}, {0.3, 0.6, 0.814, 0.9}, 4.0);
    sim::AinslieProfile p(cfg, 0.814, 0.07);
    p.march_to(3.0);
    CHECK(t1.deficit(0.2, 0.814, 3.0, p.r_R()[7]) == 1.0 - p.U()[7]);
    CHECK(t1.max_deficit(0.0, 0.814, 3.0) == 1.0 - p.u_min());
    CHECK(t1.x_max_R() == 4.0);
    sim::AinslieProfile p6(cfg, 0.6, 0.07), p8(cfg, 0.814, 0.07);
    p6.march_to(3.0);
    p8.march_to(3.0);
    const double w = (0.7 - 0.6) / (0.814 - 0.6);
    CHECK_NEAR(t1.deficit(0.07, 0.7, 3.0, p.r_R()[7]), (1 - w) * (1 - p6.U()[7]) + w * (1 - p8.U()[7]), 1e-15);
  }

  // Lookup time (printed, not asserted: it depends on the machine and build). Best of 5 passes.
  {
    constexpr int kN = 1 << 15;
    std::vector<double> q(4 * kN);
    for (int n = 0; n < kN; ++n) {
      q[4 * n] = 0.04 + 0.12 * rng.next();
      q[4 * n + 1] = rng.next();
      q[4 * n + 2] = 40.0 * rng.next();
      q[4 * n + 3] = 3.0 * rng.next();
    }
    double sink = 0.0;
    auto best_ns = [&](auto &&body) {
      double best = 1e30;
      for (int pass = 0; pass < 5; ++pass) {
        const auto a = std::chrono::steady_clock::now();
        for (int n = 0; n < kN; ++n) sink += body(n);
        const auto b = std::chrono::steady_clock::now();
        best = std::min(best, std::chrono::duration<double, std::nano>(b - a).count() / kN);
      }
      return best;
    };
    const double ns_random = best_ns([&](int n) { return table.deficit(q[4 * n], q[4 * n + 1], q[4 * n + 2], q[4 * n + 3]); });
    const double ns_particle = best_ns([&](int n) {
      const int b = (n / 64) * 4;  // one (ti, ct, x) per 64 radii
      return table.deficit(q[b], q[b + 1], q[b + 2], q[4 * n + 3]);
    });
    const double ns_max = best_ns([&](int n) { return table.max_deficit(q[4 * n], q[4 * n + 1], q[4 * n + 2]); });
    const double ns_dr = best_ns([&](int n) { return table.deficit_dr(q[4 * n], q[4 * n + 1], q[4 * n + 2], q[4 * n + 3]); });
    const sim::AinslieTable::Slice sl = table.slice(0.07, 0.8, 10.0);
    const double ns_slice_make = best_ns([&](int n) { return table.slice(q[4 * n], q[4 * n + 1], q[4 * n + 2]).max_deficit(); });
    const double ns_slice = best_ns([&](int n) { return sl.deficit(q[4 * n + 3]); });
    std::printf("    lookup [ns]: deficit %.1f (random over the table), %.1f (64 radii per (ti, ct, x)); "
                "max_deficit %.1f; deficit_dr %.1f; slice() %.1f, Slice::deficit %.1f  [%.3g]\n",
                ns_random, ns_particle, ns_max, ns_dr, ns_slice_make, ns_slice, sink);
  }
}

void test_errors() {
  const sim::AinslieConfig cfg;
  auto throws = [](auto f) {
    try {
      f();
    } catch (const std::invalid_argument &) {
      return true;
    }
    return false;
  };
  CHECK(throws([&] { sim::AinslieProfile p(cfg, -0.1, 0.07); }));
  CHECK(throws([&] { sim::AinslieProfile p(cfg, 0.8, -0.01); }));
  CHECK(throws([&] { sim::AinslieProfile p(cfg, NAN, 0.07); }));
  CHECK(throws([&] { sim::AinslieTable t(cfg, {0.1, 0.05}, {0.5}, 4.0); }));
  CHECK(throws([&] { sim::AinslieTable t(cfg, {}, {0.5}, 4.0); }));
  CHECK(throws([&] { sim::AinslieTable t(cfg, {0.1}, {0.5}, 0.0); }));
  sim::AinslieConfig bad = cfg;
  bad.n_r = 2;
  CHECK(throws([&] { sim::AinslieProfile p(bad, 0.8, 0.07); }));
  // march_to never goes back
  sim::AinslieProfile p(cfg, 0.8, 0.07);
  p.march_to(5.0);
  const double u0 = p.U()[0], x0 = p.x_R();
  CHECK_NEAR(x0, 5.0, 1e-12);
  p.march_to(3.0);
  CHECK(p.x_R() == x0 && p.U()[0] == u0);
}

}  // namespace

int main() {
  test_boundary_condition();
  test_downstream_vs_dynamiks();
  test_momentum_and_recovery();
  test_monotone_in_ct();
  test_table();
  test_errors();
  if (g_failures == 0) {
    std::printf("test_ainslie: all checks passed\n");
    return 0;
  }
  std::fprintf(stderr, "test_ainslie: %d check(s) failed\n", g_failures);
  return 1;
}
