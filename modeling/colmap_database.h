// A COLMAP 3.8 database (database.db) written with libsqlite3.
//
// The schema is COLMAP 3.8's (what `colmap database_creator` makes): cameras (model id, size,
// float64 params, prior_focal_length), images (name unique, camera id, pose priors), keypoints
// (float32 rows x 2: x y in COLMAP's pixel convention, the top-left pixel centre is (0.5, 0.5)),
// descriptors (left empty: our descriptors are not COLMAP's SIFT), matches and
// two_view_geometries (uint32 rows x 2 of keypoint indices; config, F, E, H as row-major float64
// 3x3, qvec wxyz and tvec of image 2 relative to image 1). A pair is stored once under
// pair_id = min_id * 2147483647 + max_id with the columns in (min_id, max_id) order; the writer
// swaps them when called the other way round, as COLMAP does.
//
// The file is built under a temporary name in one transaction and renamed into place by
// `Finish()`, so a failed run never leaves a half-written database behind. Every sqlite failure
// throws Error naming the file and the statement.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

struct sqlite3;

namespace aerograsp {

class ColmapDatabase {
 public:
  // TwoViewGeometry::ConfigurationType values of COLMAP 3.8.
  static constexpr int kCalibrated = 2;
  static constexpr int kUncalibrated = 3;

  // Starts a new database that will replace `path` on Finish(). Throws Error.
  explicit ColmapDatabase(const std::string& path);
  // Without Finish(), the temporary file is removed and `path` is left as it was.
  ~ColmapDatabase();
  ColmapDatabase(const ColmapDatabase&) = delete;
  ColmapDatabase& operator=(const ColmapDatabase&) = delete;

  // Returns the new camera id (1, 2, ...).
  uint32_t AddCamera(int model_id, int width, int height, const std::vector<double>& params,
                     bool prior_focal_length);
  // Returns the new image id; `image_id` > 0 asks for that id.
  uint32_t AddImage(const std::string& name, uint32_t camera_id, uint32_t image_id = 0);
  void SetKeypoints(uint32_t image_id, const std::vector<Eigen::Vector2f>& xy);
  // (keypoint in image1, keypoint in image2) pairs.
  void SetMatches(uint32_t image1, uint32_t image2,
                  const std::vector<std::pair<uint32_t, uint32_t>>& matches);
  // Verified matches with their geometry; F, E, H relate image1 to image2 (x2^T F x1 = 0),
  // (qvec, tvec) is image2_from_image1.
  void SetTwoViewGeometry(uint32_t image1, uint32_t image2,
                          const std::vector<std::pair<uint32_t, uint32_t>>& inliers, int config,
                          const Eigen::Matrix3d& F, const Eigen::Matrix3d& E,
                          const Eigen::Matrix3d& H, const Eigen::Vector4d& qvec,
                          const Eigen::Vector3d& tvec);

  // Commits, closes and renames the file into place. Throws Error.
  void Finish();

  static uint64_t PairId(uint32_t image1, uint32_t image2);

  // Reading back (tests, checks): rows of a table, and one image's keypoints / one pair's matches
  // as COLMAP stores them (pair in (min, max) order).
  static int64_t CountRows(const std::string& path, const std::string& table);
  static std::vector<Eigen::Vector2f> ReadKeypoints(const std::string& path, uint32_t image_id);
  static std::vector<std::pair<uint32_t, uint32_t>> ReadMatches(const std::string& path,
                                                                uint32_t image1, uint32_t image2,
                                                                bool two_view_geometry);

 private:
  void Exec(const std::string& sql);
  std::string path_, temp_path_;
  sqlite3* db_ = nullptr;
};

}  // namespace aerograsp
