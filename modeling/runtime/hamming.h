// Hamming distances of binary descriptors by popcount (internal to aerograsp_runtime; not
// installed). One popcount kernel, chosen once per process: the CPU's popcnt instruction where an
// x86 CPU has it (checked at run time, cv::checkHardwareSupport), the compiler's portable
// __builtin_popcount otherwise; both count the same bits as cv::norm(NORM_HAMMING).
//   HammingDistance  one pair of descriptors (stereo matching, guided matching),
//   MatchHamming     brute-force nearest model row per query with the ratio test's second
//                    distance (the detector's scene-to-model matching).
#pragma once

#include <cstdint>
#include <limits>

namespace aerograsp {

// Hamming distance of two binary descriptors of `bytes` bytes (any alignment). Also declared in
// stereo_features.h, part of the installed API.
int HammingDistance(const uint8_t* a, const uint8_t* b, int bytes);

// The nearest model row of one query, and the nearest distance among the rows of OTHER model
// points than the nearest row's (for the ratio test); row -1 when there are no rows.
struct HammingMatch {
  int row = -1;
  int best = std::numeric_limits<int>::max();
  int second_other = std::numeric_limits<int>::max();
};

// Brute-force matching of `num_queries` query rows against `num_rows` model rows, both of `words`
// 64-bit words per row, stored contiguously; `point_of[r]` is the model point of row r. Writes one
// HammingMatch per query to `out`: the nearest row (the first of equally near ones) and the
// smallest distance of a row whose point is not that row's (max() when there is none). About ten
// times faster than cv::BFMatcher::knnMatch on 32-byte descriptors with a hardware popcount.
void MatchHamming(const uint64_t* query, int num_queries, const uint64_t* model, int num_rows,
                  int words, const uint32_t* point_of, HammingMatch* out);

}  // namespace aerograsp
