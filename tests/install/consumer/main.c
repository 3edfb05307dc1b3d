/* Evaluates the paper's 3-turbine row (yaw 20/10/0, wd 270, TI 0.07: a case of
 * tests/data/pywake_row3_niayifar_jimenez.json) through an installed libwake; prints the farm power. */
#include <libwake/libwake.h>
#include <stdio.h>

int main(void) {
  lw_turbine turbine;
  lw_model_config config;
  lw_turbine_dtu10mw(&turbine);
  if (lw_model_config_by_name("niayifar-jimenez", &config) != LW_OK) return 1;
  lw_context *c = lw_context_create(3, &turbine, &config, NULL);
  const double x[3] = {0.0, 891.5, 1783.0}, y[3] = {0.0, 0.0, 0.0}, yaw[3] = {20.0, 10.0, 0.0};
  double power[3];
  const lw_farm_result r = {NULL, NULL, NULL, power};
  const lw_inflow inflow = {10.0, 270.0, 0.07};
  if (!c || lw_set_layout(c, 3, x, y) != LW_OK || lw_evaluate(c, &inflow, yaw, &r) != LW_OK) return 1;
  printf("farm_power_w %.6f\n", power[0] + power[1] + power[2]);
  lw_context_destroy(c);
  return 0;
}
