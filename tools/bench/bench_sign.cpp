// The message signatures' cost (common/include/wakesteer/signing.h): prints one JSON line with the
// microseconds to sign and to verify one message of each WakeSteer type at its encoded size, and
// per control cycle of one env (the controller verifies a measurement and a truth and signs a
// command and a status; the simulator signs the measurement and the truth and verifies the command:
// each message signed once and verified once by its receiver).
//   usage: wakesteer-bench-sign [--messages N]   (default 200000 a type)
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "wakesteer/signing.h"
#include "wakesteer_msgs/channels.h"
#include "wakesteer_msgs/controller_status_t.hpp"
#include "wakesteer_msgs/farm_measurements_t.hpp"
#include "wakesteer_msgs/inflow_truth_t.hpp"
#include "wakesteer_msgs/sim_control_t.hpp"
#include "wakesteer_msgs/yaw_command_t.hpp"

namespace {

using Clock = std::chrono::steady_clock;

struct Cost {
  double sign_us, verify_us;
};

// Sign and verify n messages of `bytes` bytes on `channel`; the mean microseconds of each.
Cost measure(const char *channel, int bytes, long n) {
  uint8_t key_bytes[WS_SIGN_KEY_BYTES];
  for (int i = 0; i < WS_SIGN_KEY_BYTES; ++i) key_bytes[i] = static_cast<uint8_t>(13 * i + 1);
  ws_sign_key_t key;
  ws_signer_t signer;
  ws_sign_guard_t guard;
  ws_sign_key_from_bytes(key_bytes, &key);
  ws_signer_init(&signer, &key);
  ws_sign_guard_init(&guard, ws_sign_now_us());
  std::vector<uint8_t> buf(bytes + WS_SIGN_TRAILER_BYTES, 7), copy(buf.size());
  size_t payload = 0;
  double sign_s = 0.0, verify_s = 0.0;
  for (long i = 0; i < n; ++i) {
    const auto t0 = Clock::now();
    const size_t len = ws_sign(&signer, channel, buf.data(), bytes, buf.size());
    const auto t1 = Clock::now();
    if (ws_verify(&key, &guard, channel, buf.data(), len, &payload) != WS_SIGN_OK) std::abort();
    sign_s += std::chrono::duration<double>(t1 - t0).count();
    verify_s += std::chrono::duration<double>(Clock::now() - t1).count();
  }
  const double count = static_cast<double>(n);
  return {1e6 * sign_s / count, 1e6 * verify_s / count};
}

template <class Msg>
int encoded_size() {
  Msg m{};
  return m.getEncodedSize();
}

}  // namespace

int main(int argc, char **argv) {
  long n = 200000;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--messages") == 0 && i + 1 < argc) {
      n = std::strtol(argv[++i], nullptr, 10);
    } else {
      std::fprintf(stderr, "usage: wakesteer-bench-sign [--messages N]\n");
      return 2;
    }
  }
  if (n < 1 || n > 100000000) {
    std::fprintf(stderr, "wakesteer-bench-sign: --messages in 1 .. 1e8\n");
    return 2;
  }
  namespace msg = wakesteer_msgs;
  struct Type {
    const char *name, *channel;
    int bytes;
    Cost cost;
  } types[] = {
      {"farm_measurements_t", WAKESTEER_CHANNEL_MEAS, encoded_size<msg::farm_measurements_t>(), {}},
      {"inflow_truth_t", WAKESTEER_CHANNEL_TRUTH, encoded_size<msg::inflow_truth_t>(), {}},
      {"yaw_command_t", WAKESTEER_CHANNEL_YAW_CMD, encoded_size<msg::yaw_command_t>(), {}},
      {"controller_status_t", WAKESTEER_CHANNEL_CTRL_STATUS, encoded_size<msg::controller_status_t>(), {}},
      {"sim_control_t", WAKESTEER_CHANNEL_SIM_CTRL, encoded_size<msg::sim_control_t>(), {}},
  };
  std::string out = "{\"benchmark\": \"sign\", \"messages_per_type\": " + std::to_string(n) + ", \"types\": {";
  double cycle_us = 0.0;
  for (size_t t = 0; t < sizeof types / sizeof types[0]; ++t) {
    Type &ty = types[t];
    ty.cost = measure(ty.channel, ty.bytes, n);
    if (t < 4) cycle_us += ty.cost.sign_us + ty.cost.verify_us;  // the cycle's four messages
    char line[256];
    std::snprintf(line, sizeof line, "%s\"%s\": {\"bytes\": %d, \"sign_us\": %.3f, \"verify_us\": %.3f}", t ? ", " : "",
                  ty.name, ty.bytes, ty.cost.sign_us, ty.cost.verify_us);
    out += line;
  }
  char tail[256];
  std::snprintf(tail, sizeof tail, "}, \"cycle_us\": %.3f, \"cycle_controller_us\": %.3f}", cycle_us,
                types[0].cost.verify_us + types[1].cost.verify_us + types[2].cost.sign_us + types[3].cost.sign_us);
  std::printf("%s%s\n", out.c_str(), tail);
  return 0;
}
