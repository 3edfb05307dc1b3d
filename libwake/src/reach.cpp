// Which turbines' wakes can reach which (lw_wake_reach): bounds of the Gaussian wake's width and
// deflection over every yaw and thrust a turbine may have, for the MPC's reach sets.
#include <algorithm>
#include <cmath>

#include "context.hpp"

using namespace libwake;

namespace {

// max over |yaw| <= bound of cos^4(yaw) |sin(yaw)|: the Jiménez angle coefficient is
// cos^2 sin (Ct_tab cos^2) / 2; its maximum is at tan(yaw) = 1/2.
double jimenez_yaw_factor(double yaw_bound_deg) {
  const double peak_deg = std::atan(0.5) / kDegToRad;
  const double yaw_rad = std::min(yaw_bound_deg, peak_deg) * kDegToRad;
  const double c = std::cos(yaw_rad);
  return c * c * c * c * std::sin(yaw_rad);
}

// The largest wake expansion rate k any source can have at this inflow.
double expansion_bound(const lw_context &c, const lw_inflow &inflow, double ct_max) {
  const lw_model_config &cfg = c.config;
  if (cfg.deficit != LW_DEFICIT_NIAYIFAR) return cfg.bastankhah_k;
  double ti_max = inflow.ti;
  if (cfg.niayifar_use_effective_ti && cfg.turbulence == LW_TURBULENCE_CRESPO_HERNANDEZ) {
    // TI_eff = sqrt(TI^2 + max added^2); the added TI is monotone in a = ct2a(ct) (either end) and
    // in dw: the largest over the farm's pairs bounds it (overlap factor <= 1).
    double added_max = 0.0;
    const int n = c.n_turbines;
    for (int p = 0; p < n; ++p)
      for (int q = p + 1; q < n; ++q) {
        const double dw = c.dw_pos_m[c.order[q]] - c.dw_pos_m[c.order[p]];
        for (double ct : {ct_max, 0.0})
          added_max = std::max(added_max, crespo_added_ti(cfg.crespo_c, ct, inflow.ti, dw, c.turbine.diameter_m));
      }
    ti_max = std::sqrt(inflow.ti * inflow.ti + added_max * added_max);
  }
  return std::max(cfg.niayifar_a[0] * inflow.ti, cfg.niayifar_a[0] * ti_max) + cfg.niayifar_a[1];
}

}  // namespace

extern "C" lw_status lw_wake_reach(lw_context *context, const lw_inflow *inflow, double yaw_bound_deg,
                                   double rel_tolerance, unsigned char *reach_ji) {
  if (!context || !inflow || !reach_ji) return LW_ERR_ARGUMENT;
  lw_context &c = *context;
  const lw_status s = validate_case(c, *inflow, nullptr);
  if (s != LW_OK) return s;
  if (!std::isfinite(yaw_bound_deg) || !std::isfinite(rel_tolerance)) return LW_ERR_NONFINITE;
  if (yaw_bound_deg < 0.0 || yaw_bound_deg > 360.0 || !(rel_tolerance > 0.0 && rel_tolerance < 1.0))
    return LW_ERR_RANGE;
  ensure_geometry(c, inflow->wd_deg);
  const lw_model_config &cfg = c.config;
  const int n = c.n_turbines;
  const double d = c.turbine.diameter_m;
  // Yaw only lowers the thrust (Ct_tab cos^2): the table's largest Ct bounds every source's.
  const double ct_max = *std::max_element(c.turbine.ct, c.turbine.ct + c.turbine.n_rows);
  const double eps_d_max = gaussian_epsilon(ct_max, cfg.ceps, cfg.ct_limit) * d;  // increasing in ct
  const double k_max = expansion_bound(c, *inflow, ct_max);
  const double a_max = 0.5 * ct_max * jimenez_yaw_factor(std::min(yaw_bound_deg, 90.0));
  // deficit <= ws exp(-r^2 / (2 sigma^2)) (centre deficit <= ws, sigma <= sigma_max): below
  // rel_tolerance * ws for r > n_sigma sigma_max.
  const double n_sigma = std::sqrt(2.0 * std::log(1.0 / rel_tolerance));
  const bool crespo = cfg.turbulence == LW_TURBULENCE_CRESPO_HERNANDEZ;
  std::fill(reach_ji, reach_ji + static_cast<long>(n) * n, 0);
  for (int p = 0; p < n; ++p) {
    const int j = c.order[p];
    for (int q = p + 1; q < n; ++q) {  // a wake reaches only later positions
      const int i = c.order[q];
      const double dw = c.dw_pos_m[i] - c.dw_pos_m[j];
      const double sigma_max = k_max * dw + eps_d_max;
      double deflection = 0.0;  // |deflection| <= its value at the largest angle (tan is monotone)
      if (cfg.deflection == LW_DEFLECTION_JIMENEZ && dw > 0.0)
        deflection = jimenez_deflection_exact(c, a_max, dw) * (1.0 + 1e-9);  // the tan series: 1e-12
      // The Hill-vortex deflection has no bound here (it grows as the source's inflow drops).
      const bool unbounded = cfg.deflection == LW_DEFLECTION_GCL_HILL;
      // Crespo's added TI: a top hat of radius 2 sigma over the rotor.
      const double width = deflection + std::max(n_sigma * sigma_max, crespo ? 2.0 * sigma_max + 0.5 * d : 0.0);
      if (unbounded || std::fabs(c.hcw_pos_m[i] - c.hcw_pos_m[j]) <= width) reach_ji[static_cast<long>(j) * n + i] = 1;
    }
  }
  return LW_OK;
}
