// Small text helpers shared by the io writers (internal to the io module).
#pragma once

#include <charconv>
#include <cmath>
#include <cstdio>
#include <string>

namespace rigcal {
namespace io_internal {

// %.17g: enough digits that strtod gives back the same double (CSV files).
inline void AppendG17(std::string* out, double v) {
  char buf[40];
  const int n = std::snprintf(buf, sizeof(buf), "%.17g", v);
  out->append(buf, n);
}

// Shortest decimal that reads back to the same double (YAML files), e.g. 0.06
// rather than 0.059999999999999998. Non-finite values in YAML spelling.
inline std::string ShortestDouble(double v) {
  if (std::isnan(v)) return ".nan";
  if (std::isinf(v)) return v > 0 ? ".inf" : "-.inf";
  char buf[40];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  std::string s(buf, res.ptr);
  // YAML 1.1 readers (PyYAML, the plotting scripts) take "4e-04" for a string:
  // give the mantissa a decimal point ("4.0e-04"). "1" stays an integer-looking
  // number, which every reader converts to a double.
  const auto e = s.find('e');
  if (e != std::string::npos && s.find('.') == std::string::npos) s.insert(e, ".0");
  return s;
}

// A YAML scalar for a string: plain when it is unambiguous, else double-quoted.
inline std::string YamlString(const std::string& s) {
  bool plain = !s.empty();
  for (const char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
                    c == '.' || c == '/' || c == '-' || c == '^' || c == '+';
    if (!ok) plain = false;
  }
  if (plain) {
    const char c0 = s[0];
    if ((c0 >= '0' && c0 <= '9') || c0 == '-' || c0 == '.' || c0 == '+') plain = false;
    static const char* kReserved[] = {"null", "Null", "NULL", "true", "True", "TRUE", "false", "False", "FALSE",
                                      "yes",  "Yes",  "YES",  "no",   "No",   "NO",   "on",    "On",    "ON",
                                      "off",  "Off",  "OFF",  "y",    "Y",    "n",    "N"};
    for (const char* r : kReserved)
      if (s == r) plain = false;
  }
  if (plain) return s;
  std::string q = "\"";
  for (const char c : s) {
    switch (c) {
      case '"': q += "\\\""; break;
      case '\\': q += "\\\\"; break;
      case '\n': q += "\\n"; break;
      case '\t': q += "\\t"; break;
      case '\r': q += "\\r"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\x%02x", static_cast<unsigned char>(c));
          q += buf;
        } else {
          q += c;
        }
    }
  }
  return q + "\"";
}

}  // namespace io_internal
}  // namespace rigcal
