// A turbine's power/thrust table from a CSV file, with one-line errors naming the file and line.
// Internal header (lw_turbine_load_csv and lw_turbine_from_spec use it).
#ifndef LIBWAKE_TURBINE_CSV_HPP
#define LIBWAKE_TURBINE_CSV_HPP

#include <string>

#include "libwake/libwake.h"

namespace libwake {

// Reads "ws_mps,power_w,ct" rows (header line first, '#' comments); on failure *error is
// "PATH:LINE: what" (or "PATH: what") and turbine_out is untouched.
lw_status load_turbine_csv(const char *path, double diameter_m, double hub_height_m, lw_turbine *turbine_out,
                           std::string *error);

}  // namespace libwake

#endif
