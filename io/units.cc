#include "io/units.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "io/options.h"

namespace aerograsp {
namespace {

// Splits "120mm" into 120 and "mm"; false when the number part is not a finite number.
bool SplitNumber(const std::string& text, double* value, std::string* unit) {
  size_t used = 0;
  try {
    *value = std::stod(text, &used);
  } catch (...) {
    return false;
  }
  if (!std::isfinite(*value)) return false;
  while (used < text.size() && std::isspace(static_cast<unsigned char>(text[used]))) ++used;
  *unit = text.substr(used);
  while (!unit->empty() && std::isspace(static_cast<unsigned char>(unit->back()))) unit->pop_back();
  return true;
}

bool UnitFactor(const std::string& unit, double* factor) {
  if (unit.empty() || unit == "m") {
    *factor = 1;
  } else if (unit == "mm") {
    *factor = 1e-3;
  } else if (unit == "cm") {
    *factor = 1e-2;
  } else {
    return false;
  }
  return true;
}

std::string Trim(const std::string& s) {
  size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return s.substr(a, b - a);
}

}  // namespace

double ParseLengthM(const std::string& text, const std::string& what) {
  double v = 0, factor = 1;
  std::string unit;
  const std::string t = Trim(text);
  if (t.empty() || !SplitNumber(t, &v, &unit) || !UnitFactor(unit, &factor)) {
    throw UsageError(what + ": cannot read '" + text +
                     "' as a length (a number in metres, or with a unit: 120mm, 12cm, 0.12m)");
  }
  return v * factor;
}

std::vector<double> ParseLengthsM(const std::string& text, const std::string& what,
                                  const std::vector<int>& counts) {
  std::vector<std::string> items;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) items.push_back(Trim(item));
  if (!text.empty() && text.back() == ',') items.push_back("");
  bool count_ok = false;
  for (int c : counts) count_ok = count_ok || static_cast<int>(items.size()) == c;
  if (!count_ok) {
    std::string want;
    for (size_t i = 0; i < counts.size(); ++i) {
      want += (i ? " or " : "") + std::to_string(counts[i]);
    }
    throw UsageError(what + ": expected " + want + " comma-separated values, got " +
                     std::to_string(items.size()) + " in '" + text + "'");
  }
  // The last value's unit is the default of the others.
  double last = 0, factor = 1;
  std::string default_unit;
  if (!SplitNumber(items.back(), &last, &default_unit) || !UnitFactor(default_unit, &factor)) {
    throw UsageError(what + ": cannot read '" + items.back() + "' in '" + text +
                     "' as a length (metres, or with a unit: 75mm)");
  }
  std::vector<double> out;
  for (const std::string& i : items) {
    double v = 0;
    std::string unit;
    if (!SplitNumber(i, &v, &unit) || !UnitFactor(unit.empty() ? default_unit : unit, &factor)) {
      throw UsageError(what + ": cannot read '" + i + "' in '" + text +
                       "' as a length (metres, or with a unit: 75mm)");
    }
    out.push_back(v * factor);
  }
  return out;
}

bool IsLengthName(const std::string& name) {
  return name.size() > 2 && name.compare(name.size() - 2, 2, "_m") == 0;
}

std::string FormatMm(double metres) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.1f mm", 1000.0 * metres);
  return buf;
}

}  // namespace aerograsp
