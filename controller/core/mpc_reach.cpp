// Reach sets (see mpc_reach.hpp).
#include "mpc_reach.hpp"

namespace ctrl {

void ReachSets::init(int n_turbines) {
  n_ = n_turbines;
  words_ = (n_turbines + 63) / 64;
  bits_.assign(static_cast<std::size_t>(n_) * words_, 0);
  size_.assign(n_, 0);
}

// Back to front over the order: a wake reaches only later positions, so R of every turbine that j
// reaches directly is complete when j's is formed (n^2 words: bounded by the farm).
void ReachSets::build(const unsigned char *cone_ji, const int *order) {
  for (int p = n_ - 1; p >= 0; --p) {
    const int j = order[p];
    uint64_t *row = &bits_[static_cast<std::size_t>(j) * words_];
    for (int w = 0; w < words_; ++w) row[w] = 0;
    row[j >> 6] |= uint64_t{1} << (j & 63);
    for (int q = p + 1; q < n_; ++q) {
      const int i = order[q];
      if (!cone_ji[static_cast<std::size_t>(j) * n_ + i]) continue;
      const uint64_t *other = &bits_[static_cast<std::size_t>(i) * words_];
      for (int w = 0; w < words_; ++w) row[w] |= other[w];
    }
    int count = 0;
    for (int w = 0; w < words_; ++w) count += __builtin_popcountll(row[w]);
    size_[j] = count;
  }
}

}  // namespace ctrl
