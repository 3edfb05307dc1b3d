// Reading the small text inputs of libwake (turbine tables, layouts): CSV fields, numbers, one-line
// errors. Internal header; used at set-up only (these allocate), never by an evaluation.
#ifndef LIBWAKE_TEXT_HPP
#define LIBWAKE_TEXT_HPP

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace libwake {

// Copies a message into a caller's buffer (NULL or size 0: not wanted), cut to fit.
inline void put_error(char *buffer, size_t size, const std::string &message) {
  if (!buffer || size == 0) return;
  std::snprintf(buffer, size, "%s", message.c_str());
}

inline std::string trim(const std::string &s) {
  const char *ws = " \t\r\n";
  const size_t a = s.find_first_not_of(ws);
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(ws) - a + 1);
}

// "a, b ,c" -> {"a", "b", "c"} (trimmed).
inline std::vector<std::string> split_fields(const std::string &line, char separator) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t end = line.find(separator, start);
    out.push_back(trim(line.substr(start, end == std::string::npos ? std::string::npos : end - start)));
    if (end == std::string::npos) return out;
    start = end + 1;
  }
}

enum class NumberKind { kOk, kNotANumber, kNotFinite };

// The whole text as one number (strtod's syntax); "nan", "inf" and overflow are not finite.
inline NumberKind parse_number(const std::string &text, double *out) {
  if (text.empty()) return NumberKind::kNotANumber;
  char *end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0') return NumberKind::kNotANumber;
  if (errno == ERANGE && std::fabs(v) > 1.0) return NumberKind::kNotFinite;
  if (!std::isfinite(v)) return NumberKind::kNotFinite;
  *out = v;
  return NumberKind::kOk;
}

inline std::string number_text(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

// Lines of a small text file; false when it cannot be read. Bounded: a file of more lines than
// max_lines is refused (*too_long set), not read on.
inline bool read_lines(const char *path, size_t max_lines, std::vector<std::string> *lines, bool *too_long) {
  *too_long = false;
  std::FILE *file = std::fopen(path, "r");
  if (!file) return false;
  lines->clear();
  std::string line;
  int c;
  bool ok = true;
  while ((c = std::fgetc(file)) != EOF) {
    if (c == '\n') {
      lines->push_back(line);
      line.clear();
      if (lines->size() > max_lines) {
        *too_long = true;
        break;
      }
    } else if (line.size() < 4096) {
      line.push_back(static_cast<char>(c));
    }
  }
  if (std::ferror(file)) ok = false;
  if (!line.empty() && !*too_long) lines->push_back(line);
  std::fclose(file);
  return ok;
}

// A line that holds no data: empty, blank or a '#' comment.
inline bool is_comment(const std::string &line) {
  const std::string t = trim(line);
  return t.empty() || t[0] == '#';
}

// One column of a CSV header: its quantity (what the name starts with), the names it may have
// (each with its unit: ws_mps and PyWake's ws_m_s are both m/s) and that unit, for the message.
struct HeaderColumn {
  const char *quantity;
  const char *names[2];  // lower case; the second may be nullptr
  const char *unit;
};

inline std::string lower_case(const std::string &s) {
  std::string out = s;
  for (char &c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// The header must name each column exactly (any case: power_W is power_w), its unit included, so
// that a table in other units (power_kw, x_km) is refused rather than read in the wrong one. False
// with *why naming the first column that is wrong: "column 2 is 'power_kw', expected power_w (W)
// ..."; a column that is not the expected quantity at all (columns swapped, unknown) gives "it does
// not name the columns <expected>". The caller checks the number of fields.
inline bool check_header(const std::vector<std::string> &fields, const HeaderColumn *columns, size_t n,
                         const char *expected, std::string *why) {
  for (size_t c = 0; c < n && c < fields.size(); ++c) {
    const std::string name = lower_case(fields[c]);
    const HeaderColumn &col = columns[c];
    if (name == col.names[0] || (col.names[1] && name == col.names[1])) continue;
    if (name.compare(0, std::strlen(col.quantity), col.quantity) != 0) {
      *why = std::string("it does not name the columns ") + expected;
      return false;
    }
    *why = "column " + std::to_string(c + 1) + " is '" + fields[c] + "', expected " + col.names[0] + " (" + col.unit +
           "): the header must be " + expected + ", each column with its unit";
    return false;
  }
  return true;
}

}  // namespace libwake

#endif
