#include "shared_tables.hpp"

#include <algorithm>
#include <cmath>
#include <list>
#include <map>
#include <mutex>
#include <tuple>

namespace sim {

std::shared_ptr<const AinslieTable> shared_ainslie_table(double ti_low, double ti_high, double x_max_R) {
  static std::mutex mutex;
  static std::map<std::tuple<int, int, long>, std::shared_ptr<const AinslieTable>> cache;
  const int lo = std::max(0, static_cast<int>(std::floor(ti_low * 100.0 + 1e-9)));
  const int hi = std::max(lo + 1, static_cast<int>(std::ceil(ti_high * 100.0 - 1e-9)));
  const auto key = std::make_tuple(lo, hi, std::lround(x_max_R * 1000.0));
  std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  std::vector<double> ti_nodes, ct_nodes;
  for (int k = lo; k <= hi; ++k) ti_nodes.push_back(0.01 * k);
  for (int k = 0; k <= 40; ++k) ct_nodes.push_back(0.025 * k);
  auto table = std::make_shared<const AinslieTable>(AinslieConfig{}, ti_nodes, ct_nodes, x_max_R);
  cache.emplace(key, table);
  return table;
}

namespace {

using BoxKey = std::tuple<int, int, int, double, double, double, double, double, uint64_t>;
struct BoxCache {
  std::mutex mutex;
  std::list<std::pair<BoxKey, std::shared_ptr<const TurbulenceBox>>> lru;  // most recent first
  int max_idle = kDefaultIdleBoxes;

  // Drop the least recently used boxes nobody else holds until at most max_idle are idle.
  void trim() {
    int idle = 0;
    for (auto it = lru.begin(); it != lru.end();) {
      const bool is_idle = it->second.use_count() == 1;
      if (is_idle && ++idle > max_idle) {
        it = lru.erase(it);
      } else {
        ++it;
      }
    }
  }
};

BoxCache &box_cache() {
  static BoxCache cache;
  return cache;
}

}  // namespace

std::shared_ptr<const TurbulenceBox> shared_turbulence_box(const TurbulenceConfig &config) {
  BoxCache &c = box_cache();
  const BoxKey key{config.nx, config.ny, config.nz, config.dx_m, config.dy_m, config.dz_m,
                   config.length_scale_m, config.gamma_shear, config.seed};
  std::lock_guard<std::mutex> lock(c.mutex);
  for (auto it = c.lru.begin(); it != c.lru.end(); ++it) {
    if (it->first == key) {
      c.lru.splice(c.lru.begin(), c.lru, it);
      return c.lru.front().second;
    }
  }
  c.trim();  // before the new one: the box a farm is about to let go of may be dropped too
  auto box = std::make_shared<const TurbulenceBox>(config);
  c.lru.emplace_front(key, box);
  return box;
}

void set_idle_turbulence_box_limit(int max_idle_boxes) {
  BoxCache &c = box_cache();
  std::lock_guard<std::mutex> lock(c.mutex);
  c.max_idle = std::max(0, max_idle_boxes);
  c.trim();
}

int cached_turbulence_boxes() {
  BoxCache &c = box_cache();
  std::lock_guard<std::mutex> lock(c.mutex);
  return static_cast<int>(c.lru.size());
}

}  // namespace sim
