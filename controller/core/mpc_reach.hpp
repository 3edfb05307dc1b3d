// Reach sets of the MPC's sequential optimisation: whose power a turbine's yaw can
// change at one inflow. R(j) = j and every turbine that j's wake reaches, directly or through a
// turbine whose wake it changes (libwake's lw_wake_reach gives the direct reach, a conservative
// cone). Only R(j)'s receivers need re-evaluation while turbine j's parameters vary, and of each
// receiver i only the sources of R(j) that can reach i (i in R(t)) vary. Pure C++: the memory is
// sized by init(); build() allocates nothing.
#ifndef WAKESTEER_CTRL_MPC_REACH_HPP
#define WAKESTEER_CTRL_MPC_REACH_HPP

#include <cstddef>
#include <cstdint>
#include <vector>

namespace ctrl {

class ReachSets {
 public:
  void init(int n_turbines);
  // From the direct reach cone_ji ([source][receiver], only later positions of the order set) and
  // the downwind order (order[p] = turbine at position p).
  void build(const unsigned char *cone_ji, const int *order);
  bool reaches(int j, int i) const {  // i in R(j)
    return (bits_[static_cast<std::size_t>(j) * words_ + (i >> 6)] >> (i & 63)) & 1u;
  }
  int size(int j) const { return size_[j]; }  // |R(j)|, j included

 private:
  int n_ = 0, words_ = 0;
  std::vector<uint64_t> bits_;  // [turbine][word]
  std::vector<int> size_;
};

}  // namespace ctrl

#endif
