// The processes' LCM with signatures (signing.h): every message published is signed, every one
// received is verified before its handler decodes it, and what fails is dropped and counted per
// channel and verdict. Without a key it is LCM as it was (said once on stderr). The cores know
// nothing of it: only the processes' LCM layers use it.
#ifndef WAKESTEER_SIGNED_LCM_HPP
#define WAKESTEER_SIGNED_LCM_HPP

#include <lcm/lcm-cpp.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "wakesteer/signing.h"

namespace wakesteer {

// The key file of a process: its --key, else WAKESTEER_KEY_FILE, else "" (unsigned).
std::string default_key_path();

class SignedLcm {
 public:
  using Handler = std::function<void(const lcm::ReceiveBuffer *, const std::string &)>;

  // who: the process's name in its stderr lines.
  SignedLcm(lcm::LCM &lcm, const char *who);
  ~SignedLcm();
  SignedLcm(const SignedLcm &) = delete;
  SignedLcm &operator=(const SignedLcm &) = delete;

  // Signs from now on with the key in path ("": unsigned, said once). False, with why, for a key
  // file that is refused (ws_sign_key_load).
  bool use_key(const std::string &path, std::string *why);
  bool signing() const { return signing_; }

  // Encodes m into the buffer sized at construction (no allocation for the processes' messages)
  // and publishes it signed. 0 on success, as lcm_publish.
  template <class Msg>
  int publish(const char *channel, const Msg *m) {
    const int n = m->getEncodedSize();
    if (n < 0) return -1;
    if (static_cast<size_t>(n) + WS_SIGN_TRAILER_BYTES > buf_.size()) buf_.resize(n + WS_SIGN_TRAILER_BYTES);
    if (m->encode(buf_.data(), 0, n) < 0) return -1;
    return publish_bytes(channel, static_cast<size_t>(n));
  }

  // handler gets the messages of channel that pass, without their trailer (a ReceiveBuffer of the
  // message's own bytes), as it got them from LCM before; at most queue_capacity wait unhandled.
  // Subscribed through LCM's C core: a message costs no allocation (the C++ API builds a
  // std::string of the channel's name for each). Throws std::runtime_error when LCM refuses it.
  void subscribe(const char *channel, Handler handler, int queue_capacity);
  template <class H>
  void subscribe(const char *channel, void (H::*fn)(const lcm::ReceiveBuffer *, const std::string &), H *h,
                 int queue_capacity) {
    subscribe(
        channel, [h, fn](const lcm::ReceiveBuffer *rb, const std::string &ch) { (h->*fn)(rb, ch); }, queue_capacity);
  }

  // Messages dropped, all channels and verdicts.
  uint64_t n_dropped() const;
  // {"CHANNEL": {"bad_mac": n, "no_signature": n, "replayed": n, "unknown_sender": n, "ok": n}, ...}
  std::string counts_json() const;
  // One stderr line with counts_json() (when signing): what a run's log shows at its end.
  void report() const;

 private:
  struct Route;
  int publish_bytes(const char *channel, size_t n);
  void on_raw(Route *route, const lcm::ReceiveBuffer *rbuf);

  lcm::LCM &lcm_;
  const char *who_;
  bool signing_ = false;
  ws_sign_key_t key_{};
  ws_signer_t signer_{};
  std::vector<uint8_t> buf_;
  std::vector<std::unique_ptr<Route>> routes_;
  uint64_t n_logged_ = 0;
};

}  // namespace wakesteer

#endif  // WAKESTEER_SIGNED_LCM_HPP
