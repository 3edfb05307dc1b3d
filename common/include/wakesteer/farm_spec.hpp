// --turbine and --layout of the WakeSteer processes and benches: libwake's specifications
// (lw_turbine_from_spec, lw_layout_from_spec: the one place that knows the names and the file
// formats), with the processes' limits. Header-only; its users link libwake.
#ifndef WAKESTEER_FARM_SPEC_HPP
#define WAKESTEER_FARM_SPEC_HPP

#include <libwake/libwake.h>

#include <string>
#include <vector>

namespace wakesteer {
namespace cli {

// The messages' MAX_TURBINES (lcm_types/msg/*.lcm; the processes static_assert it).
constexpr int kMaxTurbines = 128;
constexpr const char *kDefaultTurbine = "dtu10mw";
constexpr const char *kDefaultLayout = "row3";

// "dtu10mw", "v80" or PATH:D=<m>:hub=<m>; false with one line in *error.
inline bool parse_turbine(const std::string &spec, lw_turbine *out, std::string *error) {
  char why[512];
  if (lw_turbine_from_spec(spec.c_str(), out, why, sizeof why) != LW_OK) {
    *error = std::string("--turbine: ") + why;
    return false;
  }
  return true;
}

// A name (row3 and grid4x4 in the turbine's diameters, hornsrev1), 'x,y;x,y;...' [m] or a CSV of
// x_m,y_m; 1 .. kMaxTurbines turbines, finite, none within one rotor diameter of another.
inline bool parse_layout(const std::string &spec, double diameter_m, std::vector<double> *x,
                         std::vector<double> *y, std::string *error) {
  std::vector<double> xs(kMaxTurbines), ys(kMaxTurbines);
  int n = 0;
  char why[512];
  if (lw_layout_from_spec(spec.c_str(), diameter_m, kMaxTurbines, &n, xs.data(), ys.data(), why, sizeof why) !=
      LW_OK) {
    *error = std::string("--layout: ") + why;
    return false;
  }
  x->assign(xs.begin(), xs.begin() + n);
  y->assign(ys.begin(), ys.begin() + n);
  return true;
}

// The farm of --turbine and --layout, given in either order: the turbine first (a named layout and
// the spacing check use its diameter), then the layout (the default row3 where only a turbine is
// given). Leaves *turbine, *x, *y alone when neither flag was given.
inline bool resolve_farm(const std::string &turbine_spec, const std::string &layout_spec, lw_turbine *turbine,
                         std::vector<double> *x, std::vector<double> *y, std::string *error) {
  if (turbine_spec.empty() && layout_spec.empty()) return true;
  if (!parse_turbine(turbine_spec.empty() ? kDefaultTurbine : turbine_spec, turbine, error)) return false;
  return parse_layout(layout_spec.empty() ? kDefaultLayout : layout_spec, turbine->diameter_m, x, y, error);
}

}  // namespace cli
}  // namespace wakesteer

#endif
