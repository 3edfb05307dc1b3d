// What a handler run counts and the rules it breaks, shared by the simulator's and the
// controller's rigs; and the in-process LCM pump.
#ifndef WAKESTEER_FUZZ_REPORT_HPP
#define WAKESTEER_FUZZ_REPORT_HPP

#include <lcm/lcm-cpp.hpp>

#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <string>

namespace fuzz {

struct Report {
  std::string handler;
  uint64_t seed = 0;
  long inputs = 0;            // fuzz inputs published on the handler's channel
  long mutated = 0;           // of them: fields mutated or bytes damaged
  long rejected = 0;          // rejections the process logged (all channels, driver's included)
  long commands_checked = 0;  // yaw commands checked (controller: published; simulator: applied)
  double max_abs_yaw_deg = 0.0;
  double yaw_limit_deg = 0.0;  // the bound checked against (the largest, where sessions differ)
  double max_yaw_over_limit = 0.0;  // max |yaw| / the limit of its session: <= 1 is the rule
  long sessions = 0;           // processes built (a fresh one after CLOSE and every few thousand inputs)
  long mpc_solves = 0;         // controller: MPC solves the fuzzed inputs led to (its status says)
  long violations = 0;

  // A broken rule: counted, the first few printed (one line each, to stderr).
  void violation(const char *format, ...) __attribute__((format(printf, 2, 3))) {
    if (++violations > 20) return;
    std::va_list args;
    va_start(args, format);
    std::fprintf(stderr, "wakesteer-fuzz-handlers: %s: VIOLATION after input %ld: ", handler.c_str(), inputs);
    std::vfprintf(stderr, format, args);
    std::fputc('\n', stderr);
    va_end(args);
  }
};

// Dispatches what the in-process LCM holds: handlers publish replies, which queue again. Bounded;
// a process that keeps publishing past the bound is itself a violation (a message storm).
inline void drain(lcm::LCM &lcm, Report *report) {
  constexpr int kMaxMessages = 20000;
  for (int n = 0; n < kMaxMessages; ++n)
    if (lcm.handleTimeout(0) <= 0) return;
  report->violation("more than %d messages from one input (a message storm)", kMaxMessages);
}

}  // namespace fuzz

#endif
