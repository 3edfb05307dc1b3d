// The seeded input generator of the handler fuzz target: a splitmix64 stream, nasty values for
// doubles and integers (NaN, Inf, denormals, type limits, values just beyond a field's range), and
// byte-level damage of an encoded message (truncation, junk appended, flipped bits, a wrong
// fingerprint, random bytes). Same seed, same inputs.
#ifndef WAKESTEER_FUZZ_GEN_HPP
#define WAKESTEER_FUZZ_GEN_HPP

#include <cstdint>
#include <string>
#include <vector>

#include "wakesteer_msgs/header_t.hpp"

namespace fuzz {

class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t next() {  // splitmix64: full period, good enough for input generation
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  uint64_t below(uint64_t n) { return n ? next() % n : 0; }
  int64_t between(int64_t lo, int64_t hi) {  // inclusive; hi - lo must fit uint64_t
    return lo + static_cast<int64_t>(below(static_cast<uint64_t>(hi - lo) + 1));
  }
  double unit() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * unit(); }
  bool chance(double p) { return unit() < p; }

 private:
  uint64_t state_;
};

// x + d, saturated at the ends of int64_t (a mutated field may already sit there).
inline int64_t nudge(int64_t x, int64_t d) {
  constexpr int64_t kMax = INT64_MAX, kMin = INT64_MIN;
  if (d > 0 && x > kMax - d) return kMax;
  if (d < 0 && x < kMin - d) return kMin;
  return x + d;
}

// A value for a double field whose valid range is [lo, hi]: a special value (NaN, Inf, limits,
// denormals, -0), one at or just beyond the range's ends, or anything (random bits included).
double nasty_double(Rng &rng, double lo, double hi);
// An integer for a field valid in [lo, hi]: type limits, -1/0/1, the ends and one beyond, random.
int32_t nasty_int32(Rng &rng, int32_t lo, int32_t hi);
int64_t nasty_int64(Rng &rng, int64_t lo, int64_t hi);

// One header field made wrong or odd: another run, an env out of range (or ENV_ALL), an old,
// negative or huge episode or seq, a non-finite, negative or far time.
void mutate_header(Rng &rng, wakesteer_msgs::header_t *h, int n_envs);

// Byte-level damage of an encoded message, in place (the result may be empty or up to ~64 KiB longer).
void damage_bytes(Rng &rng, std::vector<uint8_t> *bytes);

// A well-formed message of some other type (its own fingerprint), with random fields: what a
// handler sees when something publishes the wrong type on its channel.
std::vector<uint8_t> foreign_message(Rng &rng);

template <class M>
std::vector<uint8_t> encode(const M &m) {
  std::vector<uint8_t> out(static_cast<size_t>(m.getEncodedSize()));
  m.encode(out.data(), 0, static_cast<int>(out.size()));
  return out;
}

// Byte damage or a foreign message instead of the encoding of `m`: rates of the handler runs.
struct Damage {
  double bytes = 0.15;    // damage_bytes() on the encoding
  double foreign = 0.04;  // another type on the channel
};
template <class M>
std::vector<uint8_t> maybe_damaged(Rng &rng, const M &m, const Damage &d, bool *damaged) {
  const double u = rng.unit();
  *damaged = u < d.bytes + d.foreign;
  if (u < d.foreign) return foreign_message(rng);
  std::vector<uint8_t> bytes = encode(m);
  if (u < d.bytes + d.foreign) damage_bytes(rng, &bytes);
  return bytes;
}

}  // namespace fuzz

#endif
