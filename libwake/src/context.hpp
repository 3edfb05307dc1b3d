// The farm context: everything an evaluation needs, allocated once by lw_context_create().
#ifndef LIBWAKE_CONTEXT_HPP
#define LIBWAKE_CONTEXT_HPP

#include <vector>

#include "libwake/libwake.h"
#include "physics.hpp"

// One turbine acting as a wake source, after its own inflow is known (ordered position p).
struct lw_source_state {
  double ws_eff_mps;
  double ct;
  double k;                 // wake expansion rate
  double eps_d_m;           // epsilon * D: the wake width at the rotor
  double ct_d2_over_8;      // ct D^2 / 8, the numerator of the centre-deficit argument
  double jimenez_a;         // cos^2(yaw) sin(yaw) ct / 2: the Jiménez angle at the rotor
  double hill_sin;          // sin(theta) sign for GCL Hill (signed: +/-|sin yaw|)
  double hill_cos;          // cos(theta) = |cos yaw|
  double crespo_scale;      // c0 a^c1 TI^c2: the source's part of Crespo-Hernandez's added TI
};

struct lw_context {
  int max_turbines = 0;
  int n_turbines = 0;
  // Changes with every layout or configuration: saved delayed states of an earlier one are refused.
  unsigned long generation = 1;
  lw_turbine turbine{};
  libwake::TableIndex table_index;
  lw_model_config config{};

  // Deflection integral: x_k = dw * s_k and trapz(f, x) = dw * sum_k trapz_weight_k f(x_k).
  int n_defl_points = 0;
  double s_grid[LW_MAX_DEFLECTION_POINTS]{};
  double trapz_weight[LW_MAX_DEFLECTION_POINTS]{};

  // Layout [turbine].
  std::vector<double> x_m, y_m;

  // Geometry for the cached wind direction: PyWake's StraightDistance projections per turbine,
  // dw = -cos(t) x - sin(t) y, hcw = sin(t) x - cos(t) y with t = 90 - wd, and the downwind order.
  bool geometry_valid = false;
  double geometry_wd_deg = 0.0;
  std::vector<double> dw_pos_m, hcw_pos_m;   // [turbine]
  std::vector<double> dw_by_pos_m, hcw_by_pos_m;  // the same [position]: the pair loop reads them in order
  std::vector<int> order;                    // order[p] = turbine at downwind position p
  std::vector<int> position;                 // position[turbine] = p: order's inverse
  std::vector<unsigned char> out_of_service; // [turbine]: no power, no thrust, no wake
  // Jiménez moments per ordered pair p < q: M_n = sum_k w_k trapz_weight_k w_k^(2n+1) with
  // w_k = (1 + beta x_k / D)^-2, so deflection = dw sum_n tan_coeff_n A^(2n+1) M_n.
  // Filled lazily for a source row p the first time that source is yawed.
  std::vector<double> jimenez_moments;       // [pair(p, q)][kTanTerms]
  std::vector<unsigned char> moments_valid;  // [p]
  // Crespo-Hernandez's (dw/D)^c3 of every pair, per geometry (as the moments: a batch of speeds at one
  // wd computes them once); Crespo configurations only.
  std::vector<double> crespo_dw_pow;          // [pair(p, q)]
  std::vector<unsigned char> crespo_pow_valid;  // [p]

  // Scratch of one propagation, by ordered position.
  std::vector<double> deficit_acc;      // squared or linear sum of deficits reaching q
  std::vector<double> added_ti_max;     // max of added TI reaching q
  std::vector<double> yaw_pos_deg;      // yaw of the turbine at position p
  std::vector<double> ws_eff_pos, ct_pos, ti_eff_pos, power_pos;
  std::vector<lw_source_state> source_pos;
  std::vector<int> subset_pos;          // positions of a subset propagation's targets, ascending
};

namespace libwake {

// Index of the ordered pair (p, q), p < q < n, in a packed upper triangle of a max x max matrix.
inline long pair_index(int max_n, int p, int q) {
  return static_cast<long>(p) * (2L * max_n - p - 1) / 2 + (q - p - 1);
}

// Check an inflow and a yaw vector: LW_OK or the error that applies.
lw_status validate_case(const lw_context &c, const lw_inflow &inflow, const double *yaw_deg_i);

// Recompute the geometry cache when the wind direction differs from the cached one.
void ensure_geometry(lw_context &c, double wd_deg);

// Propagate downwind through positions 0..last_position with the yaws in yaw_pos_deg; fills the
// *_pos scratch arrays.
void propagate(lw_context &c, const lw_inflow &inflow, int last_position);

// The part of propagate() from source position first_source up to (not including) end_source
// (<= last_position + 1), their wakes reaching positions up to last_position: the accumulators of
// positions first_source..last_position must hold the sources before first_source (zero for none).
// Running [0, m) and then [m, last_position + 1) is propagate(), operation for operation.
void propagate_range(lw_context &c, const lw_inflow &inflow, int first_source, int end_source,
                     int last_position);

// propagate_range() over chosen positions only: the sources (ascending), each's wake reaching the
// targets (ascending) after it where reach_ji ([source][receiver] by turbine; null: everywhere)
// says it can; last_position ends the propagation (its power, no wake).
void propagate_subset(lw_context &c, const lw_inflow &inflow, const int *sources, int n_sources,
                      const int *targets, int n_targets, int last_position, const unsigned char *reach_ji);

// The Jiménez deflection [m] at dw for the angle coefficient a, point by point (tan, no series).
double jimenez_deflection_exact(const lw_context &c, double a, double dw);

// Wake deficit [m/s] that a source at position p with state s causes at a point dw downstream and
// hcw across (undeflected); also the deflected crosswind distance |hcw + deflection| via cw_out.
double point_deficit(const lw_context &c, const lw_source_state &s, double ws_ambient, double dw_m,
                     double hcw_m, const double *moments, double *cw_out, double *sigma_out);

}  // namespace libwake

#endif  // LIBWAKE_CONTEXT_HPP
