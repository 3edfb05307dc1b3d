// Process-wide caches of the simulator's expensive, read-only inputs: Ainslie deficit tables (per TI
// node set) and turbulence boxes (per configuration and field). Built on first use, shared by every
// farm of a vector env; thread-safe. The box cache is bounded: a training draws its fields from a
// set and an evaluation may visit thousands, and a box of the default size is 48 MiB.
#ifndef WAKESTEER_SIM_SHARED_TABLES_HPP
#define WAKESTEER_SIM_SHARED_TABLES_HPP

#include <cstdint>
#include <memory>
#include <vector>

#include "ainslie.hpp"
#include "turbulence.hpp"

namespace sim {

// Table over TI nodes spaced 0.01 that bracket [ti_low, ti_high], Ct nodes 0 .. 1 step 0.025.
std::shared_ptr<const AinslieTable> shared_ainslie_table(double ti_low, double ti_high, double x_max_R);
std::shared_ptr<const TurbulenceBox> shared_turbulence_box(const TurbulenceConfig &config);

// Boxes no farm holds are kept, least recently used first out, up to this many (default
// kDefaultIdleBoxes); the boxes in use are never dropped, so the memory is bounded by (idle limit +
// farms) boxes. 0 keeps none.
constexpr int kDefaultIdleBoxes = 16;
void set_idle_turbulence_box_limit(int max_idle_boxes);
int cached_turbulence_boxes();  // held by the cache now (in use or idle)

}  // namespace sim

#endif
