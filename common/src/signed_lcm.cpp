#include "wakesteer/signed_lcm.hpp"

#include <stdexcept>

#include <cstdio>
#include <cstdlib>

namespace wakesteer {

// The largest message the processes publish is a flow snapshot; sized once here.
constexpr size_t kBufferBytes = 1 << 20;

struct SignedLcm::Route {
  SignedLcm *bus;
  std::string channel;
  Handler handler;
  ws_sign_guard_t guard;
  static void on_message(const lcm_recv_buf_t *rbuf, const char *, void *self) {
    lcm::ReceiveBuffer rb;
    rb.data = rbuf->data;
    rb.data_size = rbuf->data_size;
    rb.recv_utime = rbuf->recv_utime;
    auto *route = static_cast<Route *>(self);
    route->bus->on_raw(route, &rb);
  }
};

std::string default_key_path() {
  const char *env = std::getenv("WAKESTEER_KEY_FILE");
  return env ? env : "";
}

SignedLcm::SignedLcm(lcm::LCM &lcm, const char *who) : lcm_(lcm), who_(who), buf_(kBufferBytes) {}
SignedLcm::~SignedLcm() = default;

bool SignedLcm::use_key(const std::string &path, std::string *why) {
  if (path.empty()) {
    static bool said = false;  // once a process, however many buses it makes (the fuzz rig makes many)
    if (!said)
      std::fprintf(stderr, "%s: unsigned: no --key or WAKESTEER_KEY_FILE, messages are neither signed nor verified\n",
                   who_);
    said = true;
    signing_ = false;
    return true;
  }
  char err[512];
  if (ws_sign_key_load(path.c_str(), &key_, err, sizeof err) != 0 || ws_signer_init(&signer_, &key_) != 0) {
    *why = err;
    return false;
  }
  signing_ = true;
  const uint64_t now_us = ws_sign_now_us();
  for (auto &r : routes_) ws_sign_guard_init(&r->guard, now_us);
  return true;
}

int SignedLcm::publish_bytes(const char *channel, size_t n) {
  if (signing_) n = ws_sign(&signer_, channel, buf_.data(), n, buf_.size());
  return lcm_publish(lcm_.getUnderlyingLCM(), channel, buf_.data(), static_cast<unsigned int>(n));
}

void SignedLcm::subscribe(const char *channel, Handler handler, int queue_capacity) {
  routes_.push_back(std::make_unique<Route>());
  Route *r = routes_.back().get();
  r->bus = this;
  r->channel = channel;
  r->handler = std::move(handler);
  ws_sign_guard_init(&r->guard, ws_sign_now_us());
  lcm_subscription_t *sub = lcm_subscribe(lcm_.getUnderlyingLCM(), channel, &Route::on_message, r);
  if (!sub || lcm_subscription_set_queue_capacity(sub, queue_capacity) != 0)
    throw std::runtime_error(std::string("LCM: cannot subscribe to ") + channel);
}

void SignedLcm::on_raw(Route *route, const lcm::ReceiveBuffer *rbuf) {
  const std::string &channel = route->channel;  // subscribed by its exact name
  if (!signing_) return route->handler(rbuf, channel);
  size_t payload = 0;
  const int verdict = ws_verify(&key_, &route->guard, route->channel.c_str(), static_cast<const uint8_t *>(rbuf->data),
                                rbuf->data_size, &payload);
  if (verdict != WS_SIGN_OK) {
    if (++n_logged_ <= 20 || n_logged_ % 10000 == 0)
      std::fprintf(stderr, "%s: dropped a message on %s: %s (%llu dropped so far)\n", who_, route->channel.c_str(),
                   ws_sign_verdict_name(verdict), static_cast<unsigned long long>(n_logged_));
    return;
  }
  lcm::ReceiveBuffer stripped = *rbuf;
  stripped.data_size = static_cast<uint32_t>(payload);
  route->handler(&stripped, channel);
}

uint64_t SignedLcm::n_dropped() const {
  uint64_t n = 0;
  for (const auto &r : routes_)
    for (int v = 1; v < WS_SIGN_N_VERDICTS; ++v) n += r->guard.counts[v];
  return n;
}

std::string SignedLcm::counts_json() const {
  std::string out = "{";
  for (const auto &r : routes_) {
    if (out.size() > 1) out += ", ";
    out += "\"" + r->channel + "\": {";
    for (int v = 0; v < WS_SIGN_N_VERDICTS; ++v)
      out += std::string(v ? ", " : "") + "\"" + ws_sign_verdict_name(v) + "\": " + std::to_string(r->guard.counts[v]);
    out += "}";
  }
  return out + "}";
}

void SignedLcm::report() const {
  if (signing_) std::fprintf(stderr, "%s: signature checks %s\n", who_, counts_json().c_str());
}

}  // namespace wakesteer
