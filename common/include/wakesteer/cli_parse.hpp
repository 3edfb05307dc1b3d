// Command-line value parsing shared by the WakeSteer processes (simulator, controller): numbers,
// comma-separated lists and turbine layouts, each with one clear error line. Header-only.
#ifndef WAKESTEER_CLI_PARSE_HPP
#define WAKESTEER_CLI_PARSE_HPP

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <fstream>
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

// "x,y;x,y;..." [m], or a CSV file with a header line and x_m,y_m rows; 1 .. 128 turbines.
inline bool parse_layout(const std::string &text, std::vector<double> *x, std::vector<double> *y,
                         std::string *error) {
  x->clear();
  y->clear();
  std::string body = text;
  if (text.find(';') == std::string::npos && text.find(',') == std::string::npos) {
    std::ifstream in(text);
    if (!in) {
      *error = "--layout: cannot read file '" + text + "'";
      return false;
    }
    std::string line, joined;
    bool header = true;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      if (header) {
        header = false;
        continue;
      }
      joined += line + ";";
    }
    body = joined;
  }
  std::stringstream ss(body);
  std::string pair;
  while (std::getline(ss, pair, ';')) {
    if (pair.empty()) continue;
    std::vector<double> xy;
    if (!to_list(pair, &xy) || xy.size() != 2) {
      *error = "--layout: '" + pair + "' is not 'x_m,y_m'";
      return false;
    }
    x->push_back(xy[0]);
    y->push_back(xy[1]);
  }
  if (x->empty() || x->size() > 128) {
    *error = "--layout: 1 to 128 turbines";
    return false;
  }
  return true;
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
