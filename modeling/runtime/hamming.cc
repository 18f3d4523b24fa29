#include "modeling/runtime/hamming.h"

#include <cstring>

#include <opencv2/core/utility.hpp>

namespace aerograsp {
namespace {

#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#define AEROGRASP_POPCNT_DISPATCH 1
// Whether the CPU has the popcnt instruction (the x86 kernels below are then compiled for it).
bool HasPopcnt() {
  static const bool popcnt = cv::checkHardwareSupport(CV_CPU_POPCNT);
  return popcnt;
}
#endif

inline __attribute__((always_inline)) int HammingBytes(const uint8_t* a, const uint8_t* b,
                                                       int bytes) {
  int d = 0;
  int i = 0;
  for (; i + 8 <= bytes; i += 8) {
    uint64_t x, y;
    std::memcpy(&x, a + i, 8);
    std::memcpy(&y, b + i, 8);
    d += __builtin_popcountll(x ^ y);
  }
  for (; i < bytes; ++i) d += __builtin_popcount(static_cast<unsigned>(a[i] ^ b[i]));
  return d;
}

// kWords > 0: rows of that many words (unrolled); 0: `words` words.
template <int kWords>
inline __attribute__((always_inline)) void MatchHammingBody(const uint64_t* query, int num_queries,
                                                            const uint64_t* model, int num_rows,
                                                            int words, const uint32_t* point_of,
                                                            HammingMatch* out) {
  const int w = kWords > 0 ? kWords : words;
  for (int q = 0; q < num_queries; ++q) {
    const uint64_t* a = query + static_cast<size_t>(q) * w;
    HammingMatch h;
    uint32_t best_point = 0;
    for (int r = 0; r < num_rows; ++r) {
      const uint64_t* b = model + static_cast<size_t>(r) * w;
      int d = 0;
      for (int k = 0; k < w; ++k) d += __builtin_popcountll(a[k] ^ b[k]);
      if (d >= h.second_other) continue;
      const uint32_t point = point_of[r];
      if (d < h.best) {
        if (h.row >= 0 && point != best_point) h.second_other = h.best;
        h.best = d;
        h.row = r;
        best_point = point;
      } else if (point != best_point) {
        h.second_other = d;
      }
    }
    out[q] = h;
  }
}

inline __attribute__((always_inline)) void MatchHammingAny(const uint64_t* query, int num_queries,
                                                           const uint64_t* model, int num_rows,
                                                           int words, const uint32_t* point_of,
                                                           HammingMatch* out) {
  // 32-byte descriptors (ORB, BRIEF) unrolled.
  if (words == 4) return MatchHammingBody<4>(query, num_queries, model, num_rows, 4, point_of, out);
  MatchHammingBody<0>(query, num_queries, model, num_rows, words, point_of, out);
}

#ifdef AEROGRASP_POPCNT_DISPATCH
__attribute__((target("popcnt"))) int HammingBytesPopcnt(const uint8_t* a, const uint8_t* b,
                                                         int bytes) {
  return HammingBytes(a, b, bytes);
}

__attribute__((target("popcnt"))) void MatchHammingPopcnt(const uint64_t* query, int num_queries,
                                                          const uint64_t* model, int num_rows,
                                                          int words, const uint32_t* point_of,
                                                          HammingMatch* out) {
  MatchHammingAny(query, num_queries, model, num_rows, words, point_of, out);
}
#endif

}  // namespace

int HammingDistance(const uint8_t* a, const uint8_t* b, int bytes) {
#ifdef AEROGRASP_POPCNT_DISPATCH
  if (HasPopcnt()) return HammingBytesPopcnt(a, b, bytes);
#endif
  return HammingBytes(a, b, bytes);
}

void MatchHamming(const uint64_t* query, int num_queries, const uint64_t* model, int num_rows,
                  int words, const uint32_t* point_of, HammingMatch* out) {
#ifdef AEROGRASP_POPCNT_DISPATCH
  if (HasPopcnt()) {
    return MatchHammingPopcnt(query, num_queries, model, num_rows, words, point_of, out);
  }
#endif
  MatchHammingAny(query, num_queries, model, num_rows, words, point_of, out);
}

}  // namespace aerograsp
