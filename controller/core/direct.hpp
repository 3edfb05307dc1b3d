// DIRECT (Jones, Perttunen & Stuckman 1993), the global search the MPC runs per turbine (paper
// §2.4), with every array sized at construction: a search allocates nothing and is bounded by its
// evaluation budget.
//
// It follows NLopt 2.7's NLOPT_GN_DIRECT step for step: the box scaled to the unit cube, Jones'
// diameter (half the diagonal, rounded to float), all longest sides trisected in the order of
// their best new value, every lower-hull rectangle potentially optimal (Jones' epsilon 0), ties
// broken by age; the search stops after the budget's last evaluation. So the same objective gives
// the same evaluation points, the same best point and value, bit for bit, as nlopt_optimize (a
// unit test compares them), on every target, with no allocation.
#pragma once

#include <cstddef>
#include <vector>

namespace ctrl {

class Direct {
 public:
  static constexpr int kMaxDims = 4;
  using Objective = double (*)(const double *x, void *data);  // maximised

  // dims 1 .. kMaxDims; max_evaluations >= 1: the budget of every search.
  Direct(int dims, int max_evaluations);

  // Maximise f over [lb, ub]. x: in, a point in the box (only checked, as NLopt does: DIRECT
  // starts from the centre); out, the best point found. false (x, best untouched) when the box is
  // not finite, empty or does not hold x.
  bool maximise(Objective f, void *data, const double *lb, const double *ub, double *x, double *best);

  int evaluations() const { return evaluations_; }

 private:
  // A rectangle: [0] diameter, [1] value at the centre (negated: NLopt minimises), [2] age,
  // [3, 3 + n) centre, [3 + n, 3 + 2n) side widths; unit-cube coordinates.
  double *rect(int id) { return &rects_[static_cast<std::size_t>(id) * stride_]; }
  const double *rect(int id) const { return &rects_[static_cast<std::size_t>(id) * stride_]; }
  bool less(int a, int b) const;                // by (diameter, value, age)
  void insert(int id);                          // into order_, sorted
  void resort(int id);                          // after its key changed
  int first_greater(double d, double f) const;  // position of the first rect with key > (d, f)
  double diameter(const double *w) const;
  double best_of_side(int i) const;                // the lesser of side i's two samples (negated values)
  bool evaluate(double *centre, double *value);    // true: the budget is spent, stop
  void shrink_side(int id, int s);                 // side s to a third, the rectangle re-sorted
  double *new_child(int parent, int s, int side);  // parent moved a third along s, in slot n_rects_
  bool divide(int id);                             // true: stop
  bool divide_potentially_optimal();               // true: stop
  int lower_hull();                                // into hull_, returns its length

  int n_, budget_, stride_;
  Objective f_ = nullptr;
  void *data_ = nullptr;
  const double *lb_ = nullptr, *ub_ = nullptr;
  std::vector<double> rects_;      // (budget + 1) rectangles: one per evaluation at most
  std::vector<int> order_, hull_;  // rectangle ids; order_ sorted by less()
  int n_rects_ = 0, age_ = 0, evaluations_ = 0;
  double min_value_ = 0.0;
  double x_unit_[kMaxDims], x_scaled_[kMaxDims], best_unit_[kMaxDims], side_values_[2 * kMaxDims];
  int side_order_[kMaxDims];
};

}  // namespace ctrl
