// Command-line value parsing shared by the WakeSteer processes (simulator, controller): numbers,
// comma-separated lists, each with one clear error line (layouts and turbines: farm_spec.hpp).
// Header-only.
#ifndef WAKESTEER_CLI_PARSE_HPP
#define WAKESTEER_CLI_PARSE_HPP

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

namespace wakesteer {
namespace cli {

// A finite number, the whole text.
inline bool to_double(const std::string &text, double *out) {
  if (text.empty()) return false;
  char *end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (*end != '\0' || errno == ERANGE || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

// "a,b,c": one or more finite numbers.
inline bool to_list(const std::string &text, std::vector<double> *out) {
  out->clear();
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    double v;
    if (!to_double(item, &v)) return false;
    out->push_back(v);
  }
  return !out->empty();
}

// Walks argv: the flag at the cursor, its value, or its value as a number within bounds; each
// failure leaves one error line in *error.
class ArgReader {
 public:
  ArgReader(int argc, char **argv, std::string *error) : argc_(argc), argv_(argv), error_(error) {}
  bool next() { return ++a_ < argc_ && (arg_ = argv_[a_], true); }
  const std::string &arg() const { return arg_; }
  bool value(std::string *out) {
    if (a_ + 1 >= argc_) {
      *error_ = "missing value after " + arg_;
      return false;
    }
    *out = argv_[++a_];
    return true;
  }
  static std::string short_number(double v) {  // 0.05, 3600: not 0.050000, 3600.000000
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
  }
  bool number(double *out, double low, double high) {
    std::string text;
    if (!value(&text)) return false;
    double v;
    if (!to_double(text, &v) || v < low || v > high) {
      *error_ = arg_ + ": '" + text + "' is not a number in [" + short_number(low) + ", " + short_number(high) + "]";
      return false;
    }
    *out = v;
    return true;
  }
  // A whole number within bounds (counts, ids, seeds: 2.5 envs is a wrong value, not 2).
  bool integer(int64_t *out, int64_t low, int64_t high) {
    std::string text;
    if (!value(&text)) return false;
    double v;
    if (!to_double(text, &v) || v != std::floor(v) || v < static_cast<double>(low) || v > static_cast<double>(high)) {
      *error_ = arg_ + ": '" + text + "' is not a whole number in [" + std::to_string(low) + ", " + std::to_string(high) + "]";
      return false;
    }
    *out = static_cast<int64_t>(v);
    return true;
  }

 private:
  int argc_, a_ = 0;
  char **argv_;
  std::string *error_;
  std::string arg_;
};

}  // namespace cli
}  // namespace wakesteer

#endif
