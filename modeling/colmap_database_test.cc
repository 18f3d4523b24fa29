// COLMAP databases: COLMAP's pair ids and column order, and nothing left behind unfinished.
#include "modeling/colmap_database.h"

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace aerograsp {
namespace {

namespace fs = std::filesystem;

std::string Fresh(const std::string& name) {
  const std::string dir = testing::TempDir() + "/aerograsp_colmap_database_" + name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(ColmapDatabase, PairIdsMatchesAndKeypointsAsColmapStoresThem) {
  const std::string path = Fresh("db") + "/database.db";
  EXPECT_EQ(ColmapDatabase::PairId(3, 7), 3ull * 2147483647ull + 7ull);
  EXPECT_EQ(ColmapDatabase::PairId(7, 3), ColmapDatabase::PairId(3, 7));
  {
    ColmapDatabase db(path);
    EXPECT_EQ(db.AddCamera(1, 640, 480, {500, 500, 320.5, 240.5}, true), 1u);
    EXPECT_EQ(db.AddImage("left/a.png", 1, 5), 5u);
    EXPECT_EQ(db.AddImage("left/b.png", 1, 9), 9u);
    db.SetKeypoints(5, {{1.5f, 2.5f}, {3.25f, 4.75f}});
    // Given as (9, 5): stored under (5, 9) with the columns swapped.
    db.SetMatches(9, 5, {{0, 1}, {2, 3}});
    db.SetTwoViewGeometry(9, 5, {{0, 1}}, ColmapDatabase::kCalibrated, Eigen::Matrix3d::Identity(),
                          Eigen::Matrix3d::Identity(), Eigen::Matrix3d::Identity(),
                          Eigen::Vector4d(1, 0, 0, 0), Eigen::Vector3d(1, 0, 0));
    EXPECT_FALSE(fs::exists(path)) << "only Finish() puts the database in place";
    db.Finish();
  }
  EXPECT_EQ(ColmapDatabase::CountRows(path, "images"), 2);
  const auto kp = ColmapDatabase::ReadKeypoints(path, 5);
  ASSERT_EQ(kp.size(), 2u);
  EXPECT_EQ(kp[1], Eigen::Vector2f(3.25f, 4.75f));
  const auto m = ColmapDatabase::ReadMatches(path, 5, 9, false);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0], std::make_pair(1u, 0u));
  EXPECT_EQ(m[1], std::make_pair(3u, 2u));
  EXPECT_EQ(ColmapDatabase::ReadMatches(path, 5, 9, true).size(), 1u);
}

TEST(ColmapDatabase, UnfinishedDatabaseLeavesNothing) {
  const std::string path = Fresh("db_abandoned") + "/database.db";
  {
    ColmapDatabase db(path);
    db.AddCamera(1, 640, 480, {500, 500, 320.5, 240.5}, true);
  }
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path + ".tmp"));
}

}  // namespace
}  // namespace aerograsp
