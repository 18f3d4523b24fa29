// Small numeric and formatting helpers shared by every layer: the median and percentiles of a
// sample (one convention everywhere: the element at index floor(n * percent / 100), so the
// median is the upper one of an even count), and fixed-point text.
#pragma once

#include <algorithm>
#include <cstddef>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace aerograsp {

// The `percent` percentile of `v` (0-100): its element at index min(n - 1, n * percent / 100)
// in sorted order. `empty` for no values.
template <typename T>
T Percentile(std::vector<T> v, int percent, T empty = T(0)) {
  if (v.empty()) return empty;
  const size_t k = std::min(v.size() - 1, v.size() * static_cast<size_t>(percent) / 100);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// Median (the upper one for an even count); 0 for no values.
inline double Median(std::vector<double> v) { return Percentile(std::move(v), 50); }

// `v` with `digits` decimals ("0.48").
inline std::string Fixed(double v, int digits) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

}  // namespace aerograsp
