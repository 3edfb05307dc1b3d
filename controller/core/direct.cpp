// DIRECT with fixed storage (see direct.hpp). The order of every floating-point operation is
// NLopt's cdirect's, so that the two agree bit for bit.
#include "direct.hpp"

#include <cmath>
#include <cstring>
#include <stdexcept>

namespace ctrl {
namespace {

constexpr double kThird = 0.3333333333333333333333;
constexpr double kEqualSideTolerance = 5e-2;  // sides within 5 % of the longest count as longest
constexpr double kJonesEpsilon = 0.0;         // NLOPT_GN_DIRECT's: every hull point is a candidate
constexpr double kSameDiameter = 1e-13;       // diameters are floats: distinct ones differ by more

}  // namespace

Direct::Direct(int dims, int max_evaluations) : n_(dims), budget_(max_evaluations), stride_(2 * dims + 3) {
  if (dims < 1 || dims > kMaxDims || max_evaluations < 1)
    throw std::invalid_argument("DIRECT: 1 .. kMaxDims dimensions and a budget of >= 1 evaluations");
  // The first rectangle, then at most one more per evaluation.
  const size_t capacity = static_cast<size_t>(budget_) + 1;
  rects_.assign(capacity * static_cast<size_t>(stride_), 0.0);
  order_.assign(capacity, 0);
  hull_.assign(capacity, 0);
}

bool Direct::less(int a, int b) const {
  const double *x = rect(a), *y = rect(b);
  for (int k = 0; k < 3; ++k) {
    if (x[k] < y[k]) return true;
    if (x[k] > y[k]) return false;
  }
  return a < b;  // ages are unique: never reached
}

void Direct::insert(int id) {
  int lo = 0, hi = n_rects_;  // order_[0, n_rects_) holds the rectangles inserted so far
  while (lo < hi) {
    const int mid = (lo + hi) / 2;
    if (less(id, order_[mid])) hi = mid;
    else lo = mid + 1;
  }
  std::memmove(&order_[lo + 1], &order_[lo], sizeof(int) * static_cast<size_t>(n_rects_ - lo));
  order_[lo] = id;
  ++n_rects_;
}

void Direct::resort(int id) {
  int pos = 0;
  while (pos < n_rects_ && order_[pos] != id) ++pos;
  std::memmove(&order_[pos], &order_[pos + 1], sizeof(int) * static_cast<size_t>(n_rects_ - pos - 1));
  --n_rects_;
  insert(id);
}

int Direct::first_greater(double d, double f) const {
  int lo = 0, hi = n_rects_;
  while (lo < hi) {
    const int mid = (lo + hi) / 2;
    const double *r = rect(order_[mid]);
    if (r[0] > d || (r[0] == d && r[1] > f)) hi = mid;
    else lo = mid + 1;
  }
  return lo;
}

double Direct::diameter(const double *w) const {
  double sum = 0.0;
  for (int i = 0; i < n_; ++i) sum += w[i] * w[i];
  return static_cast<float>(std::sqrt(sum) * 0.5);  // centre to vertex, rounded to float
}

bool Direct::evaluate(double *centre, double *value) {
  for (int i = 0; i < n_; ++i) x_scaled_[i] = lb_[i] + centre[i] * (ub_[i] - lb_[i]);
  const double v = -f_(x_scaled_, data_);
  *value = v;
  if (v < min_value_) {
    min_value_ = v;
    std::memcpy(best_unit_, centre, sizeof(double) * static_cast<size_t>(n_));
  }
  ++evaluations_;
  return evaluations_ >= budget_;
}

double Direct::best_of_side(int i) const {
  const double a = side_values_[2 * i], b = side_values_[2 * i + 1];
  return a < b ? a : b;
}

void Direct::shrink_side(int id, int s) {
  double *r = rect(id), *w = r + 3 + n_;
  w[s] *= kThird;
  r[0] = diameter(w);
  r[2] = age_++;
  resort(id);
}

double *Direct::new_child(int parent, int s, int side) {
  const double *r = rect(parent);
  double *q = rect(n_rects_);
  std::memcpy(q, r, sizeof(double) * static_cast<size_t>(stride_));
  q[3 + s] += r[3 + n_ + s] * (2 * side - 1);  // the centre of the lower or the upper third
  return q;
}

bool Direct::divide(int id) {
  double *r = rect(id), *c = r + 3, *w = c + n_;
  double wmax = w[0];
  int imax = 0, nlongest = 0;
  for (int i = 1; i < n_; ++i)
    if (w[i] > wmax) wmax = w[imax = i];
  for (int i = 0; i < n_; ++i)
    if (wmax - w[i] <= wmax * kEqualSideTolerance) ++nlongest;
  if (nlongest < n_) {  // trisect the (first) longest side
    shrink_side(id, imax);
    for (int side = 0; side <= 1; ++side) {
      const int child = n_rects_;
      double *q = new_child(id, imax, side);
      if (evaluate(q + 3, &q[1])) return true;
      q[2] = age_++;
      insert(child);
    }
    return false;
  }
  // A cube: sample both thirds along every side, then trisect the sides in the order of their
  // best sample, so that the best samples end in the largest rectangles.
  for (int i = 0; i < n_; ++i) {
    const double saved = c[i];
    c[i] = saved - w[i] * kThird;
    if (evaluate(c, &side_values_[2 * i])) return true;
    c[i] = saved + w[i] * kThird;
    if (evaluate(c, &side_values_[2 * i + 1])) return true;
    c[i] = saved;
  }
  for (int i = 0; i < n_; ++i) {  // a stable insertion sort, as glibc's qsort_r sorts so few
    int k = i;
    const double key = best_of_side(i);
    for (; k > 0; --k) {
      const int prev = side_order_[k - 1];
      if (!(best_of_side(prev) > key)) break;
      side_order_[k] = prev;
    }
    side_order_[k] = i;
  }
  for (int k = 0; k < n_; ++k) {
    const int s = side_order_[k];
    shrink_side(id, s);
    for (int side = 0; side <= 1; ++side) {
      const int child = n_rects_;
      double *q = new_child(id, s, side);
      q[1] = side_values_[2 * s + side];
      q[2] = age_++;
      insert(child);
    }
  }
  return false;
}

// The lower convex hull of the rectangles' (diameter, value), Andrew's monotone chain over the
// sorted order, keeping points that are equal or lie on the hull's edges.
int Direct::lower_hull() {
  const int count = n_rects_;
  const double xmin = rect(order_[0])[0], yminmin = rect(order_[0])[1], xmax = rect(order_[count - 1])[0];
  int nhull = 0, pos = 0;
  do hull_[nhull++] = order_[pos++];
  while (pos < count && rect(order_[pos])[0] == xmin && rect(order_[pos])[1] == yminmin);
  if (xmin == xmax) return nhull;
  int nmax = first_greater(xmax * (1 - kSameDiameter), -HUGE_VAL);  // the least value at xmax
  const double ymaxmin = rect(order_[nmax])[1];
  const double minslope = (ymaxmin - yminmin) / (xmax - xmin);
  for (pos = first_greater(xmin * (1 + kSameDiameter), -HUGE_VAL); pos != nmax; ++pos) {
    const double *k = rect(order_[pos]);
    if (k[1] > yminmin + (k[0] - xmin) * minslope) continue;
    const double *last = rect(hull_[nhull - 1]);
    if (k[0] == last[0]) {  // the same diameter as the last hull point
      if (k[1] > last[1]) pos = first_greater(k[0] * (1 + kSameDiameter), -HUGE_VAL) - 1;  // skip the column
      else hull_[nhull++] = order_[pos];
      continue;
    }
    while (nhull > 1) {  // drop points until the turn to k is a left one
      const double *t1 = rect(hull_[nhull - 1]), *t2;
      int it2 = nhull - 2;
      do t2 = rect(hull_[it2--]);
      while (it2 >= 0 && t2[0] == t1[0] && t2[1] == t1[1]);
      if (it2 < 0) break;
      if ((t1[0] - t2[0]) * (k[1] - t2[1]) - (t1[1] - t2[1]) * (k[0] - t2[0]) >= 0) break;
      --nhull;
    }
    hull_[nhull++] = order_[pos];
  }
  do hull_[nhull++] = order_[nmax++];
  while (nmax < count && rect(order_[nmax])[0] == xmax && rect(order_[nmax])[1] == ymaxmin);
  return nhull;
}

bool Direct::divide_potentially_optimal() {
  const int nhull = lower_hull();
  bool divided_some = false;
  for (int i = 0; i < nhull; ++i) {
    const double *h = rect(hull_[i]);
    double k1 = -HUGE_VAL, k2 = -HUGE_VAL;
    int im = i - 1, ip = i + 1;
    while (im >= 0 && rect(hull_[im])[0] == h[0]) --im;
    while (ip < nhull && rect(hull_[ip])[0] == h[0]) ++ip;
    if (im >= 0) k1 = (h[1] - rect(hull_[im])[1]) / (h[0] - rect(hull_[im])[0]);
    if (ip < nhull) k2 = (h[1] - rect(hull_[ip])[1]) / (h[0] - rect(hull_[ip])[0]);
    const double slope = k1 > k2 ? k1 : k2;
    if (h[1] - slope * h[0] <= min_value_ - kJonesEpsilon * std::fabs(min_value_) || ip == nhull) {
      if (divide(hull_[i])) return true;
      divided_some = true;
    }
  }
  if (divided_some) return false;
  int largest = n_rects_ - 1;  // none was: the largest rectangle with the least value
  while (largest > 0 && rect(order_[largest - 1])[0] == rect(order_[n_rects_ - 1])[0]) --largest;
  return divide(order_[largest]);
}

bool Direct::maximise(Objective f, void *data, const double *lb, const double *ub, double *x, double *best) {
  for (int i = 0; i < n_; ++i)
    if (!std::isfinite(lb[i]) || !std::isfinite(ub[i]) || !(lb[i] < ub[i]) || x[i] < lb[i] || x[i] > ub[i])
      return false;
  f_ = f;
  data_ = data;
  lb_ = lb;
  ub_ = ub;
  for (int i = 0; i < n_; ++i) best_unit_[i] = (x[i] - lb[i]) / (ub[i] - lb[i]);
  min_value_ = HUGE_VAL;
  n_rects_ = age_ = evaluations_ = 0;
  double *r = rect(0);  // the unit cube
  for (int i = 0; i < n_; ++i) {
    r[3 + i] = 0.5 * (0.0 + 1.0);
    r[3 + n_ + i] = 1.0 - 0.0;
  }
  r[0] = diameter(r + 3 + n_);
  evaluate(r + 3, &r[1]);  // the budget is checked from the next evaluation on, as NLopt does
  r[2] = age_++;
  insert(0);
  // Every round divides at least one rectangle, i.e. evaluates at least twice.
  bool stop = divide(0);
  for (int round = 0; !stop && round < budget_; ++round) stop = divide_potentially_optimal();
  for (int i = 0; i < n_; ++i) x[i] = lb[i] + best_unit_[i] * (ub[i] - lb[i]);
  *best = -min_value_;
  return true;
}

}  // namespace ctrl
