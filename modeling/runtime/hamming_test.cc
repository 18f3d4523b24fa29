// The popcount Hamming matcher against brute-force references, and the stereo matcher's ratio
// test and mutual (cross) check that use its distance.
#include "modeling/runtime/hamming.h"

#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "modeling/runtime/stereo_features.h"

namespace aerograsp {
namespace {

cv::Mat RandomDescriptors(int rows, int bytes, std::mt19937* rng) {
  cv::Mat d(rows, bytes, CV_8U);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < bytes; ++c) d.at<uint8_t>(r, c) = static_cast<uint8_t>(byte(*rng));
  }
  return d;
}

// The reference: every distance by cv::norm, the first nearest row, and the nearest row of
// another point than that row's.
HammingMatch Reference(const cv::Mat& query_row, const cv::Mat& model,
                       const std::vector<uint32_t>& point_of) {
  HammingMatch h;
  for (int r = 0; r < model.rows; ++r) {
    const int d = static_cast<int>(cv::norm(query_row, model.row(r), cv::NORM_HAMMING));
    if (d < h.best) h.best = d, h.row = r;
  }
  for (int r = 0; r < model.rows && h.row >= 0; ++r) {
    if (point_of[r] == point_of[h.row]) continue;
    const int d = static_cast<int>(cv::norm(query_row, model.row(r), cv::NORM_HAMMING));
    h.second_other = std::min(h.second_other, d);
  }
  return h;
}

TEST(Hamming, DistanceIsCvNormForEveryLengthAndAlignment) {
  std::mt19937 rng(1);
  const cv::Mat a = RandomDescriptors(1, 80, &rng), b = RandomDescriptors(1, 80, &rng);
  for (int offset = 0; offset < 3; ++offset) {
    for (int bytes = 0; bytes <= 77; ++bytes) {
      const cv::Mat ra = a.colRange(offset, offset + bytes),
                    rb = b.colRange(offset, offset + bytes);
      const int expected = bytes == 0 ? 0 : static_cast<int>(cv::norm(ra, rb, cv::NORM_HAMMING));
      EXPECT_EQ(HammingDistance(a.ptr<uint8_t>(0) + offset, b.ptr<uint8_t>(0) + offset, bytes),
                expected)
          << bytes << " bytes at offset " << offset;
    }
  }
}

// 32-byte (the unrolled kernel), 64-byte and 24-byte rows; several rows per model point, and
// near-duplicate queries so that the nearest and second distances are small and tie often.
TEST(Hamming, MatchHammingIsTheBruteForceReference) {
  std::mt19937 rng(2);
  for (const int bytes : {32, 64, 24}) {
    const int rows = 300, queries = 200;
    const cv::Mat model = RandomDescriptors(rows, bytes, &rng);
    std::vector<uint32_t> point_of(rows);
    std::uniform_int_distribution<uint32_t> point(0, 99);
    for (auto& p : point_of) p = point(rng);
    cv::Mat query = RandomDescriptors(queries, bytes, &rng);
    std::uniform_int_distribution<int> pick(0, rows - 1), col(0, bytes - 1), bit(0, 7);
    for (int q = 0; q < queries; q += 2) {  // Every other query a model row with a few bits off.
      model.row(pick(rng)).copyTo(query.row(q));
      for (int k = q % 7; k > 0; --k) query.at<uint8_t>(q, col(rng)) ^= 1 << bit(rng);
    }
    std::vector<HammingMatch> out(queries);
    MatchHamming(query.ptr<uint64_t>(0), queries, model.ptr<uint64_t>(0), rows, bytes / 8,
                 point_of.data(), out.data());
    for (int q = 0; q < queries; ++q) {
      const HammingMatch ref = Reference(query.row(q), model, point_of);
      EXPECT_EQ(out[q].row, ref.row) << bytes << " bytes, query " << q;
      EXPECT_EQ(out[q].best, ref.best) << bytes << " bytes, query " << q;
      EXPECT_EQ(out[q].second_other, ref.second_other) << bytes << " bytes, query " << q;
    }
  }
}

TEST(Hamming, MatchHammingOfOnePointHasNoSecondAndNoRowsNoMatch) {
  std::mt19937 rng(3);
  const cv::Mat model = RandomDescriptors(5, 32, &rng), query = RandomDescriptors(3, 32, &rng);
  const std::vector<uint32_t> point_of(5, 7);  // Every row one point: no ratio test possible.
  std::vector<HammingMatch> out(3);
  MatchHamming(query.ptr<uint64_t>(0), 3, model.ptr<uint64_t>(0), 5, 4, point_of.data(),
               out.data());
  for (const HammingMatch& h : out) {
    EXPECT_GE(h.row, 0);
    EXPECT_EQ(h.second_other, std::numeric_limits<int>::max());
  }
  MatchHamming(query.ptr<uint64_t>(0), 3, model.ptr<uint64_t>(0), 0, 4, point_of.data(),
               out.data());
  for (const HammingMatch& h : out) {
    EXPECT_EQ(h.row, -1);
    EXPECT_EQ(h.best, std::numeric_limits<int>::max());
  }
}

// MatchStereo on hand-made keypoints: one row, a disparity range, binary descriptors at chosen
// distances. Left keypoint 0 is close to right 0 (4 bits) and far from right 1 (60 bits): kept.
// Left 1 is 10 bits from right 2 and 11 from right 3: dropped by the ratio test (0.8). Left 2 and
// left 3 both prefer right 4 (2 and 6 bits): only the mutual best, left 2, is kept.
TEST(Hamming, StereoMatchingRatioTestAndMutualCheck) {
  RectifiedStereo rect;
  rect.width = 640;
  rect.height = 480;
  rect.f = 500;
  rect.cx = 320;
  rect.cy = 240;
  rect.baseline_m = 0.1;  // Disparities 16.7 (3 m) to 333 px (0.15 m).
  std::mt19937 rng(4);
  const cv::Mat base = RandomDescriptors(5, 32, &rng);
  auto flipped = [](const cv::Mat& row, int bits) {
    cv::Mat out = row.clone();
    for (int k = 0; k < bits; ++k) out.at<uint8_t>(0, k / 8) ^= 1 << (k % 8);
    return out;
  };
  auto kp = [](float x, float y) { return cv::KeyPoint(x, y, 31); };
  std::vector<cv::KeyPoint> left = {kp(300, 100), kp(300, 200), kp(300, 300), kp(310, 300)};
  std::vector<cv::KeyPoint> right = {kp(250, 100), kp(200, 100), kp(250, 200), kp(240, 200),
                                     kp(250, 300)};
  // Right: base 0, base 0 with 60 bits flipped, base 2, base 2 with 21 bits flipped, base 4.
  cv::Mat right_desc;
  right_desc.push_back(base.row(0));
  right_desc.push_back(flipped(base.row(0), 60));
  right_desc.push_back(base.row(2));
  right_desc.push_back(flipped(base.row(2), 21));
  right_desc.push_back(base.row(4));
  cv::Mat left_desc;
  left_desc.push_back(flipped(base.row(0), 4));
  left_desc.push_back(flipped(base.row(2), 10));
  left_desc.push_back(flipped(base.row(4), 2));
  left_desc.push_back(flipped(base.row(4), 6));
  ASSERT_EQ(HammingDistance(left_desc.ptr<uint8_t>(1), right_desc.ptr<uint8_t>(2), 32), 10);
  ASSERT_EQ(HammingDistance(left_desc.ptr<uint8_t>(1), right_desc.ptr<uint8_t>(3), 32), 11);
  StereoMatchOptions o;
  o.subpixel = false;
  const StereoFeatures f =
      MatchStereo(left, left_desc, right, right_desc, rect, o, cv::NORM_HAMMING);
  ASSERT_EQ(f.left_index, (std::vector<int>{0, 2}));
  EXPECT_EQ(f.right_index, (std::vector<int>{0, 4}));
  EXPECT_NEAR(f.point_in_cam[0].z(), 500 * 0.1 / 50, 1e-9);
  // Without the mutual check left 3 keeps right 4 too; with a looser ratio left 1 passes.
  o.mutual = false;
  o.ratio = 0.95;
  const StereoFeatures g =
      MatchStereo(left, left_desc, right, right_desc, rect, o, cv::NORM_HAMMING);
  EXPECT_EQ(g.left_index, (std::vector<int>{0, 1, 2, 3}));
  EXPECT_EQ(g.right_index, (std::vector<int>{0, 2, 4, 4}));
}

}  // namespace
}  // namespace aerograsp
