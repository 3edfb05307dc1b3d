// Farm evaluation: PyWake's PropagateDownwind, turbine by turbine in downwind order.
#include <algorithm>
#include <cmath>
#include <new>
#include <numeric>

#include "context.hpp"

namespace libwake {
namespace {

constexpr double kExpIsZeroBelow = -746.0;  // exp(-746) < half the smallest subnormal: rounds to 0
constexpr double kExpIsZeroSquaredRatio = 1500.0;  // hcw^2 > 1500 sigma^2: the exponent is below -746

// Deflection integration grid (DeflectionIntegrator.calc_deflection): s_k = (10^(1.1 k/(N-1)) - 1) /
// (10^1.1 - 1), and trapz weights so that trapz(f(dw s), dw s) = dw * sum_k weight_k f(dw s_k).
void set_deflection_grid(lw_context &c) {
  const int n = c.config.deflection_points;
  c.n_defl_points = n;
  const double top = std::pow(10.0, 1.1) - 1.0;
  for (int k = 0; k < n; ++k)
    c.s_grid[k] = (std::pow(10.0, 1.1 * k / (n - 1)) - 1.0) / top;
  for (int k = 0; k < n; ++k) {
    const double left = k > 0 ? c.s_grid[k] - c.s_grid[k - 1] : 0.0;
    const double right = k < n - 1 ? c.s_grid[k + 1] - c.s_grid[k] : 0.0;
    c.trapz_weight[k] = 0.5 * (left + right);
  }
}

// Jiménez moments of one pair at downwind distance dw (see context.hpp), for N integration points.
// N is a template parameter for PyWake's default (20), so the point loops unroll and vectorise.
template <int N>
inline void jimenez_moments_pair(const double *__restrict s_grid, const double *__restrict weight,
                                 int n_points, double beta_over_d, double dw, double *__restrict m) {
  const int n = N > 0 ? N : n_points;
  double term[LW_MAX_DEFLECTION_POINTS], w2[LW_MAX_DEFLECTION_POINTS];
  for (int k = 0; k < n; ++k) {
    const double base = 1.0 + beta_over_d * std::max(dw * s_grid[k], 0.0);
    const double w = 1.0 / (base * base);
    w2[k] = w * w;
    term[k] = weight[k] * w;  // weight_k * w_k^(2t+1), t = 0
  }
  for (int t = 0; t < kTanTerms; ++t) {
    // Four partial sums: one running sum would be a long chain of dependent additions.
    double sum[4] = {0.0, 0.0, 0.0, 0.0};
    int k = 0;
    for (; k + 4 <= n; k += 4)
      for (int lane = 0; lane < 4; ++lane) sum[lane] += term[k + lane];
    for (; k < n; ++k) sum[0] += term[k];
    m[t] = (sum[0] + sum[1]) + (sum[2] + sum[3]);
    for (k = 0; k < n; ++k) term[k] *= w2[k];
  }
}

// Fill the moments of source row p, once per geometry.
void fill_jimenez_moments(lw_context &c, int p) {
  const int n = c.n_turbines;
  const double beta_over_d = c.config.jimenez_beta / c.turbine.diameter_m;
  const double dw_src = c.dw_pos_m[c.order[p]];
  const int n_points = c.n_defl_points;
  for (int q = p + 1; q < n; ++q) {
    const double dw = c.dw_pos_m[c.order[q]] - dw_src;
    double *m = &c.jimenez_moments[pair_index(c.max_turbines, p, q) * kTanTerms];
    if (n_points == 20)
      jimenez_moments_pair<20>(c.s_grid, c.trapz_weight, n_points, beta_over_d, dw, m);
    else
      jimenez_moments_pair<0>(c.s_grid, c.trapz_weight, n_points, beta_over_d, dw, m);
  }
  c.moments_valid[p] = 1;
}

// Fill (dw/D)^c3 of source row p (zero where dw <= 0: no added TI there), once per geometry.
void fill_crespo_pow(lw_context &c, int p) {
  const int n = c.n_turbines;
  const double dw_src = c.dw_pos_m[c.order[p]];
  for (int q = p + 1; q < n; ++q) {
    const double dw = c.dw_pos_m[c.order[q]] - dw_src;
    c.crespo_dw_pow[pair_index(c.max_turbines, p, q)] =
        dw > 0.0 ? std::pow(dw / c.turbine.diameter_m, c.config.crespo_c[3]) : 0.0;
  }
  c.crespo_pow_valid[p] = 1;
}

// The Jiménez deflection at dw: dw * trapz_k tan(A w_k), by moments when A is small enough for the
// tan series, otherwise point by point.
double jimenez_deflection(const lw_context &c, double a, double dw, const double *moments) {
  if (a == 0.0) return 0.0;
  if (moments && std::fabs(a) <= kTanSeriesMax) {
    const double a2 = a * a;
    double a_power = a, sum = 0.0;
    for (int t = 0; t < kTanTerms; ++t) {
      sum += kTanCoeff[t] * a_power * moments[t];
      a_power *= a2;
    }
    return dw * sum;
  }
  const double beta_over_d = c.config.jimenez_beta / c.turbine.diameter_m;
  double sum = 0.0;
  for (int k = 0; k < c.n_defl_points; ++k) {
    const double base = 1.0 + beta_over_d * std::max(dw * c.s_grid[k], 0.0);
    sum += c.trapz_weight[k] * std::tan(a / (base * base));
  }
  return dw * sum;
}

// GCLHillDeflection: rate = 0.4 U_w sin(theta) / (WS_eff - 0.4 U_w cos(theta)), U_w the centre
// deficit of the wake model at each integration point.
double hill_deflection(const lw_context &c, const lw_source_state &s, double ws_ambient, double dw) {
  if (s.hill_sin == 0.0) return 0.0;
  double sum = 0.0;
  for (int k = 0; k < c.n_defl_points; ++k) {
    const double sigma = s.k * (dw * c.s_grid[k]) + s.eps_d_m;
    const double u_w = gaussian_centre_deficit(ws_ambient, s.ct_d2_over_8, sigma * sigma);
    sum += c.trapz_weight[k] * (0.4 * u_w * s.hill_sin) / (s.ws_eff_mps - 0.4 * u_w * s.hill_cos);
  }
  return dw * sum;
}

lw_source_state make_source(const lw_context &c, double ws_eff, double ct, double ti_ambient,
                            double ti_eff, double sin_yaw, double cos_yaw) {
  const lw_model_config &cfg = c.config;
  const double d = c.turbine.diameter_m;
  lw_source_state s{};
  s.ws_eff_mps = ws_eff;
  s.ct = ct;
  if (cfg.deficit == LW_DEFICIT_NIAYIFAR)
    s.k = cfg.niayifar_a[0] * (cfg.niayifar_use_effective_ti ? ti_eff : ti_ambient) + cfg.niayifar_a[1];
  else
    s.k = cfg.bastankhah_k;
  s.eps_d_m = gaussian_epsilon(ct, cfg.ceps, cfg.ct_limit) * d;
  s.ct_d2_over_8 = ct * d * d / 8.0;
  // PyWake integrates with theta = arcsin(|sin yaw|) and applies the sign of sin(yaw) afterwards;
  // for the Jiménez rate that is the same as the signed angle below.
  s.jimenez_a = cos_yaw * cos_yaw * sin_yaw * (ct / 2.0);
  s.hill_sin = sin_yaw;
  s.hill_cos = std::fabs(cos_yaw);
  if (cfg.turbulence == LW_TURBULENCE_CRESPO_HERNANDEZ) s.crespo_scale = crespo_source_scale(cfg.crespo_c, ct, ti_ambient);
  return s;
}

// The body of point_deficit(), inlined into the propagation's pair loop (its hot path).
[[gnu::always_inline]] inline double point_deficit_inline(const lw_context &c, const lw_source_state &s,
                                                          double ws_ambient, double dw_m, double hcw_m,
                                                          const double *moments, double *cw_out,
                                                          double *sigma_out) {
  double hcw = hcw_m;
  if (dw_m != 0.0) {  // hcw += sign(dw) * deflection(dw)
    double deflection = 0.0;
    if (c.config.deflection == LW_DEFLECTION_JIMENEZ && s.jimenez_a != 0.0)  // an unyawed rotor: none
      deflection = jimenez_deflection(c, s.jimenez_a, dw_m, moments);
    else if (c.config.deflection == LW_DEFLECTION_GCL_HILL)
      deflection = hill_deflection(c, s, ws_ambient, dw_m);
    hcw += dw_m > 0.0 ? deflection : -deflection;
  }
  const double sigma = s.k * dw_m + s.eps_d_m;  // BastankhahGaussianDeficit.sigma_ijlk
  const double sigma_sqr = sigma * sigma;
  if (cw_out) *cw_out = std::fabs(hcw);
  if (sigma_out) *sigma_out = sigma;
  // Wakes reach only points at dw > -1e-10 (PyWake's rotor_pos guard against round-off).
  if (!(dw_m > -1e-10)) return 0.0;
  // exp() of anything below about -745.13 is exactly 0 in double: the product is 0 without it. The
  // first test is the same bound without the division (conservative: 1500 / 2 > 746).
  if (hcw * hcw > kExpIsZeroSquaredRatio * sigma_sqr) return 0.0;
  const double exponent = -hcw * hcw / (2.0 * sigma_sqr);
  if (exponent < kExpIsZeroBelow) return 0.0;
  return gaussian_centre_deficit(ws_ambient, s.ct_d2_over_8, sigma_sqr) * std::exp(exponent);
}

}  // namespace

double jimenez_deflection_exact(const lw_context &c, double a, double dw) {
  return jimenez_deflection(c, a, dw, nullptr);
}

double point_deficit(const lw_context &c, const lw_source_state &s, double ws_ambient, double dw_m,
                     double hcw_m, const double *moments, double *cw_out, double *sigma_out) {
  return point_deficit_inline(c, s, ws_ambient, dw_m, hcw_m, moments, cw_out, sigma_out);
}

lw_status validate_case(const lw_context &c, const lw_inflow &inflow, const double *yaw_deg_i) {
  if (c.n_turbines <= 0) return LW_ERR_NO_LAYOUT;
  if (!std::isfinite(inflow.ws_mps) || !std::isfinite(inflow.wd_deg) || !std::isfinite(inflow.ti))
    return LW_ERR_NONFINITE;
  if (inflow.ws_mps < 0.0 || inflow.ti < 0.0 || inflow.ti > 1.0) return LW_ERR_RANGE;
  // TI^c2 with c2 < 0 is infinite at TI = 0.
  if (c.config.turbulence == LW_TURBULENCE_CRESPO_HERNANDEZ && !(inflow.ti > 0.0)) return LW_ERR_RANGE;
  if (yaw_deg_i) {
    for (int i = 0; i < c.n_turbines; ++i) {
      if (!std::isfinite(yaw_deg_i[i])) return LW_ERR_NONFINITE;
      if (std::fabs(yaw_deg_i[i]) > 360.0) return LW_ERR_RANGE;
    }
  }
  return LW_OK;
}

void ensure_geometry(lw_context &c, double wd_deg) {
  if (c.geometry_valid && c.geometry_wd_deg == wd_deg) return;
  const int n = c.n_turbines;
  const double theta = (90.0 - wd_deg) * kDegToRad;  // StraightDistance._cos_sin
  const double cos_t = std::cos(theta), sin_t = std::sin(theta);
  for (int i = 0; i < n; ++i) {
    c.dw_pos_m[i] = -cos_t * c.x_m[i] - sin_t * c.y_m[i];
    c.hcw_pos_m[i] = sin_t * c.x_m[i] - cos_t * c.y_m[i];
  }
  // Ties broken by index: the order of a stable sort (numpy's argsort for the small farms where
  // ties matter), without std::stable_sort's temporary buffer.
  std::iota(c.order.begin(), c.order.begin() + n, 0);
  std::sort(c.order.begin(), c.order.begin() + n, [&c](int a, int b) {
    return c.dw_pos_m[a] < c.dw_pos_m[b] || (c.dw_pos_m[a] == c.dw_pos_m[b] && a < b);
  });
  for (int p = 0; p < n; ++p) {
    c.position[c.order[p]] = p;
    c.dw_by_pos_m[p] = c.dw_pos_m[c.order[p]];
    c.hcw_by_pos_m[p] = c.hcw_pos_m[c.order[p]];
  }
  std::fill(c.moments_valid.begin(), c.moments_valid.begin() + n, 0);
  if (!c.crespo_pow_valid.empty()) std::fill(c.crespo_pow_valid.begin(), c.crespo_pow_valid.begin() + n, 0);
  c.geometry_valid = true;
  c.geometry_wd_deg = wd_deg;
}

void propagate(lw_context &c, const lw_inflow &inflow, int last_position) {
  for (int q = 0; q <= last_position; ++q) {
    c.deficit_acc[q] = 0.0;
    c.added_ti_max[q] = 0.0;
  }
  propagate_range(c, inflow, 0, last_position + 1, last_position);
}

namespace {

// The source at position p: its inflow from the wakes accumulated at p, its power and thrust (into
// the *_pos scratch). Its wake state into *s and true when it sheds a wake onto later positions;
// false at last_position (the receiver) or for a turbine out of service.
[[gnu::always_inline]] inline bool begin_source(lw_context &c, const lw_inflow &inflow, int p,
                                                int last_position, lw_source_state *s,
                                                const double **moments_row) {
  const lw_model_config &cfg = c.config;
  const bool squared = cfg.superposition == LW_SUPERPOSITION_SQUARED_SUM;
  const bool crespo = cfg.turbulence == LW_TURBULENCE_CRESPO_HERNANDEZ;
  const double ws = inflow.ws_mps, ti = inflow.ti;
  const int src = c.order[p];
  // This turbine's inflow from the wakes of everything upstream of it.
  const double ws_eff = ws - (squared ? std::sqrt(c.deficit_acc[p]) : c.deficit_acc[p]);
  const double ti_eff = crespo ? std::sqrt(ti * ti + c.added_ti_max[p] * c.added_ti_max[p]) : ti;
  double sin_yaw, cos_yaw;
  sincos_deg(c.yaw_pos_deg[p], &sin_yaw, &cos_yaw);
  double power = 0.0, ct = 0.0;
  const bool in_service = !c.out_of_service[src];
  if (in_service) c.table_index.power_ct(c.turbine, ws_eff * cos_yaw, &power, &ct);
  ct *= cos_yaw * cos_yaw;
  c.ws_eff_pos[p] = ws_eff;
  c.ct_pos[p] = ct;
  c.ti_eff_pos[p] = ti_eff;
  c.power_pos[p] = power;
  if (p == last_position) return false;
  if (!in_service) {  // a stopped rotor: no thrust, no wake (its tower's is neglected)
    c.source_pos[p] = lw_source_state{};
    return false;
  }
  *s = make_source(c, ws_eff, ct, ti, ti_eff, sin_yaw, cos_yaw);
  c.source_pos[p] = *s;
  const bool need_moments =
      cfg.deflection == LW_DEFLECTION_JIMENEZ && s->jimenez_a != 0.0 && std::fabs(s->jimenez_a) <= kTanSeriesMax;
  if (need_moments && !c.moments_valid[p]) fill_jimenez_moments(c, p);
  if (cfg.turbulence == LW_TURBULENCE_CRESPO_HERNANDEZ && !c.crespo_pow_valid[p]) fill_crespo_pow(c, p);
  *moments_row = need_moments ? c.jimenez_moments.data() : nullptr;
  return true;
}

// The wake of the source at position p (state s) at the later position q, into q's accumulators.
[[gnu::always_inline]] inline void add_wake(lw_context &c, const lw_inflow &inflow, const lw_source_state &s,
                                            const double *moments_base, int p, int q) {
  const lw_model_config &cfg = c.config;
  const double dw = c.dw_by_pos_m[q] - c.dw_by_pos_m[p];
  const double hcw = c.hcw_by_pos_m[q] - c.hcw_by_pos_m[p];
  const double *moments = moments_base ? moments_base + pair_index(c.max_turbines, p, q) * kTanTerms : nullptr;
  double cw = 0.0, sigma = 0.0;
  const double deficit = point_deficit_inline(c, s, inflow.ws_mps, dw, hcw, moments, &cw, &sigma);
  c.deficit_acc[q] += cfg.superposition == LW_SUPERPOSITION_SQUARED_SUM ? deficit * deficit : deficit;
  if (cfg.turbulence == LW_TURBULENCE_CRESPO_HERNANDEZ) {
    // Area-overlap average of a top-hat added-TI wake of radius 2 sigma (Niayifar). A rotor the
    // top hat misses gets nothing: its three powers are skipped (the max is unchanged by a zero).
    const double overlap = overlap_area_factor(2.0 * sigma, 0.5 * c.turbine.diameter_m, cw);
    if (overlap > 0.0) {
      // crespo_added_ti_scaled with the pair's power from the geometry's cache: the same value.
      const double added = (dw > 0.0 ? s.crespo_scale * c.crespo_dw_pow[pair_index(c.max_turbines, p, q)] : 0.0) *
                           overlap;
      c.added_ti_max[q] = std::max(c.added_ti_max[q], added);
    }
  }
}

}  // namespace

void propagate_range(lw_context &c, const lw_inflow &inflow, int first_source, int end_source,
                     int last_position) {
  for (int p = first_source; p < end_source; ++p) {
    lw_source_state s;
    const double *moments = nullptr;
    if (!begin_source(c, inflow, p, last_position, &s, &moments)) {
      if (p == last_position) break;
      continue;
    }
    for (int q = p + 1; q <= last_position; ++q) add_wake(c, inflow, s, moments, p, q);
  }
}

void propagate_subset(lw_context &c, const lw_inflow &inflow, const int *sources, int n_sources,
                      const int *targets, int n_targets, int last_position, const unsigned char *reach_ji) {
  const long n = c.n_turbines;
  int first_target = 0;  // the targets after the current source start here (both lists ascend)
  for (int a = 0; a < n_sources; ++a) {
    const int p = sources[a];
    lw_source_state s;
    const double *moments = nullptr;
    while (first_target < n_targets && targets[first_target] <= p) ++first_target;
    if (!begin_source(c, inflow, p, last_position, &s, &moments)) continue;
    const unsigned char *reach = reach_ji ? reach_ji + c.order[p] * n : nullptr;
    for (int b = first_target; b < n_targets; ++b)
      if (!reach || reach[c.order[targets[b]]]) add_wake(c, inflow, s, moments, p, targets[b]);
  }
}

}  // namespace libwake

using namespace libwake;

extern "C" lw_context *lw_context_create(int max_turbines, const lw_turbine *turbine,
                                         const lw_model_config *config, lw_status *status_out) {
  auto fail = [status_out](lw_status s) -> lw_context * {
    if (status_out) *status_out = s;
    return nullptr;
  };
  if (max_turbines < 1 || max_turbines > 100000 || !turbine || !config) return fail(LW_ERR_ARGUMENT);
  if (lw_model_config_validate(config) != LW_OK) return fail(LW_ERR_ARGUMENT);
  if (turbine->n_rows < 2 || turbine->n_rows > LW_MAX_TABLE_ROWS || !(turbine->diameter_m > 0))
    return fail(LW_ERR_ARGUMENT);
  lw_context *c = new (std::nothrow) lw_context;
  if (!c) return fail(LW_ERR_NO_MEMORY);
  try {
    c->max_turbines = max_turbines;
    c->turbine = *turbine;
    c->table_index.build(c->turbine);
    c->config = *config;
    set_deflection_grid(*c);
    const size_t n = static_cast<size_t>(max_turbines);
    const size_t pairs = n * (n - 1) / 2;
    c->x_m.assign(n, 0.0);
    c->y_m.assign(n, 0.0);
    c->dw_pos_m.assign(n, 0.0);
    c->hcw_pos_m.assign(n, 0.0);
    c->dw_by_pos_m.assign(n, 0.0);
    c->hcw_by_pos_m.assign(n, 0.0);
    c->order.assign(n, 0);
    c->position.assign(n, 0);
    c->out_of_service.assign(n, 0);
    c->jimenez_moments.assign(pairs * kTanTerms, 0.0);
    c->moments_valid.assign(n, 0);
    c->crespo_dw_pow.assign(pairs, 0.0);
    c->crespo_pow_valid.assign(n, 0);
    for (auto *v : {&c->deficit_acc, &c->added_ti_max, &c->yaw_pos_deg, &c->ws_eff_pos, &c->ct_pos,
                    &c->ti_eff_pos, &c->power_pos})
      v->assign(n, 0.0);
    c->source_pos.assign(n, lw_source_state{});
    c->subset_pos.assign(n, 0);
  } catch (const std::bad_alloc &) {
    delete c;
    return fail(LW_ERR_NO_MEMORY);
  }
  if (status_out) *status_out = LW_OK;
  return c;
}

extern "C" void lw_context_destroy(lw_context *context) { delete context; }

extern "C" int lw_context_max_turbines(const lw_context *context) {
  return context ? context->max_turbines : 0;
}

extern "C" const lw_turbine *lw_context_turbine(const lw_context *context) {
  return context ? &context->turbine : nullptr;
}

extern "C" lw_status lw_context_set_config(lw_context *context, const lw_model_config *config) {
  if (!context || !config) return LW_ERR_ARGUMENT;
  const lw_status s = lw_model_config_validate(config);
  if (s != LW_OK) return s;
  context->config = *config;
  set_deflection_grid(*context);
  context->geometry_valid = false;  // the moments depend on beta and the grid
  ++context->generation;
  return LW_OK;
}

extern "C" lw_status lw_set_layout(lw_context *context, int n_turbines, const double *x_m,
                                   const double *y_m) {
  if (!context || !x_m || !y_m || n_turbines < 1) return LW_ERR_ARGUMENT;
  if (n_turbines > context->max_turbines) return LW_ERR_CAPACITY;
  for (int i = 0; i < n_turbines; ++i)
    if (!std::isfinite(x_m[i]) || !std::isfinite(y_m[i])) return LW_ERR_NONFINITE;
  context->n_turbines = n_turbines;
  std::fill(context->out_of_service.begin(), context->out_of_service.end(), 0);
  std::copy(x_m, x_m + n_turbines, context->x_m.begin());
  std::copy(y_m, y_m + n_turbines, context->y_m.begin());
  context->geometry_valid = false;
  ++context->generation;
  return LW_OK;
}

extern "C" lw_status lw_set_out_of_service(lw_context *context, const unsigned char *out_i) {
  if (!context) return LW_ERR_ARGUMENT;
  if (context->n_turbines < 1) return LW_ERR_NO_LAYOUT;
  for (int i = 0; i < context->n_turbines; ++i) context->out_of_service[i] = out_i && out_i[i] ? 1 : 0;
  ++context->generation;
  return LW_OK;
}

extern "C" int lw_layout_size(const lw_context *context) { return context ? context->n_turbines : 0; }

namespace {

// Evaluate one case and scatter the ordered results back to turbine indices.
lw_status evaluate_one(lw_context &c, const lw_inflow &inflow, const double *yaw_deg_i,
                       double *ws_eff, double *ct, double *ti_eff, double *power) {
  const lw_status s = validate_case(c, inflow, yaw_deg_i);
  if (s != LW_OK) return s;
  ensure_geometry(c, inflow.wd_deg);
  const int n = c.n_turbines;
  for (int p = 0; p < n; ++p) c.yaw_pos_deg[p] = yaw_deg_i ? yaw_deg_i[c.order[p]] : 0.0;
  propagate(c, inflow, n - 1);
  for (int p = 0; p < n; ++p) {
    const int i = c.order[p];
    if (ws_eff) ws_eff[i] = c.ws_eff_pos[p];
    if (ct) ct[i] = c.ct_pos[p];
    if (ti_eff) ti_eff[i] = c.ti_eff_pos[p];
    if (power) power[i] = c.power_pos[p];
  }
  return LW_OK;
}

}  // namespace

extern "C" lw_status lw_evaluate(lw_context *context, const lw_inflow *inflow,
                                 const double *yaw_deg_i, const lw_farm_result *result) {
  if (!context || !inflow) return LW_ERR_ARGUMENT;
  static const lw_farm_result none = {nullptr, nullptr, nullptr, nullptr};
  const lw_farm_result &r = result ? *result : none;
  return evaluate_one(*context, *inflow, yaw_deg_i, r.ws_eff_mps, r.ct, r.ti_eff, r.power_w);
}

extern "C" lw_status lw_evaluate_batch(lw_context *context, int n_cases, const lw_inflow *inflows,
                                       int n_inflows, const double *yaw_deg_ci,
                                       double *ws_eff_mps_ci, double *ct_ci, double *ti_eff_ci,
                                       double *power_w_ci) {
  if (!context || !inflows || n_cases < 0) return LW_ERR_ARGUMENT;
  if (n_inflows != 1 && n_inflows != n_cases) return LW_ERR_ARGUMENT;
  const long n = context->n_turbines;
  if (n <= 0) return LW_ERR_NO_LAYOUT;
  auto row = [n](double *base, int c) { return base ? base + c * n : nullptr; };
  for (int cs = 0; cs < n_cases; ++cs) {
    const lw_inflow &in = inflows[n_inflows == 1 ? 0 : cs];
    const lw_status s = evaluate_one(*context, in, yaw_deg_ci ? yaw_deg_ci + cs * n : nullptr,
                                     row(ws_eff_mps_ci, cs), row(ct_ci, cs), row(ti_eff_ci, cs),
                                     row(power_w_ci, cs));
    if (s != LW_OK) return s;
  }
  return LW_OK;
}

extern "C" lw_status lw_flow_field(lw_context *context, const lw_inflow *inflow,
                                   const double *yaw_deg_i, int n_points, const double *x_m,
                                   const double *y_m, double *ws_mps_out) {
  if (!context || !inflow || n_points < 0 || (n_points > 0 && (!x_m || !y_m || !ws_mps_out)))
    return LW_ERR_ARGUMENT;
  lw_context &c = *context;
  const lw_status s = evaluate_one(c, *inflow, yaw_deg_i, nullptr, nullptr, nullptr, nullptr);
  if (s != LW_OK) return s;
  const int n = c.n_turbines;
  // The last turbine's source state was not needed by the propagation: make it now.
  const int last = n - 1;
  const double yaw_last_rad = c.yaw_pos_deg[last] * kDegToRad;
  c.source_pos[last] = make_source(c, c.ws_eff_pos[last], c.ct_pos[last], inflow->ti,
                                   c.ti_eff_pos[last], std::sin(yaw_last_rad), std::cos(yaw_last_rad));
  const bool squared = c.config.superposition == LW_SUPERPOSITION_SQUARED_SUM;
  const double theta = (90.0 - inflow->wd_deg) * kDegToRad;
  const double cos_t = std::cos(theta), sin_t = std::sin(theta);
  for (int k = 0; k < n_points; ++k) {
    if (!std::isfinite(x_m[k]) || !std::isfinite(y_m[k])) {
      ws_mps_out[k] = NAN;  // a point that is not a point gets no value
      continue;
    }
    const double dw_pt = -cos_t * x_m[k] - sin_t * y_m[k];
    const double hcw_pt = sin_t * x_m[k] - cos_t * y_m[k];
    double acc = 0.0;
    for (int p = 0; p < n; ++p) {
      const int src = c.order[p];
      const double d = point_deficit(c, c.source_pos[p], inflow->ws_mps, dw_pt - c.dw_pos_m[src],
                                     hcw_pt - c.hcw_pos_m[src], nullptr, nullptr, nullptr);
      acc += squared ? d * d : d;
    }
    ws_mps_out[k] = inflow->ws_mps - (squared ? std::sqrt(acc) : acc);
  }
  return LW_OK;
}
