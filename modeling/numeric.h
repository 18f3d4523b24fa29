// Small numeric and formatting helpers shared by the modeling stages.
#pragma once

#include <algorithm>
#include <sstream>
#include <string>
#include <vector>

namespace aerograsp {

// Median (the upper one for an even count); 0 for no values.
inline double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// `v` with `digits` decimals ("0.48").
inline std::string Fixed(double v, int digits) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

}  // namespace aerograsp
