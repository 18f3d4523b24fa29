// Test helpers shared by the io and modeling tests (header-only, test code only): where the shared
// real data lives, scratch folders, checking an Error's message, comparing two calibrations.
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <string>

#include <gtest/gtest.h>

#include "io/calibration.h"
#include "io/error.h"

namespace aerograsp {
namespace testing_util {

namespace fs = std::filesystem;

// ../shared/data next to the source tree (tests run from the repository root).
inline fs::path SharedData() {
  const char* root = std::getenv("AEROGRASP_SOURCE_DIR");
  return fs::path(root ? root : ".") / ".." / "shared" / "data";
}

// Skips the current test with a clear message when a shared data folder is absent.
#define REQUIRE_SHARED_DATA(sub)                                                 \
  if (!std::filesystem::exists(::aerograsp::testing_util::SharedData() / sub)) { \
    GTEST_SKIP() << "shared data not found: "                                    \
                 << (::aerograsp::testing_util::SharedData() / sub).string()     \
                 << " (tests on real files need ../shared/data)";                \
  }

// A fresh folder under the system temp dir, removed with the object.
class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() /
            ("aerograsp_io_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter_++));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  const fs::path& path() const { return path_; }
  std::string str() const { return path_.string(); }
  // Writes `text` to `name` inside the folder and returns the file's path.
  std::string Write(const std::string& name, const std::string& text) const {
    std::ofstream(path_ / name) << text;
    return (path_ / name).string();
  }

 private:
  static inline int counter_ = 0;
  fs::path path_;
};

// The folder `name` under gtest's ::testing::TempDir(), emptied (made when missing); kept after
// the test, for looking at what it wrote.
inline std::string FreshDir(const std::string& name) {
  const fs::path dir = fs::path(::testing::TempDir()) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

// The message of the Error `fn` throws, "" when it throws none (other exceptions pass through).
inline std::string ErrorOf(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// Expects `f` to throw Error whose message contains every one of `parts`.
template <typename F>
void ExpectError(F f, std::initializer_list<std::string> parts) {
  try {
    f();
    ADD_FAILURE() << "no Error thrown";
  } catch (const Error& e) {
    for (const std::string& p : parts) {
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos)
          << "message '" << e.what() << "' lacks '" << p << "'";
    }
  }
}

// Expects two calibrations to agree: sizes exactly, intrinsics, distortion and extrinsics to
// 1e-9.
inline void ExpectSameCalibration(const StereoCalibration& a, const StereoCalibration& b) {
  const CameraIntrinsics* ca[2] = {&a.left, &a.right};
  const CameraIntrinsics* cb[2] = {&b.left, &b.right};
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(ca[i]->width, cb[i]->width);
    EXPECT_EQ(ca[i]->height, cb[i]->height);
    EXPECT_NEAR(ca[i]->fx, cb[i]->fx, 1e-9);
    EXPECT_NEAR(ca[i]->fy, cb[i]->fy, 1e-9);
    EXPECT_NEAR(ca[i]->cx, cb[i]->cx, 1e-9);
    EXPECT_NEAR(ca[i]->cy, cb[i]->cy, 1e-9);
    ASSERT_EQ(ca[i]->distortion.size(), cb[i]->distortion.size());
    for (size_t j = 0; j < ca[i]->distortion.size(); ++j)
      EXPECT_NEAR(ca[i]->distortion[j], cb[i]->distortion[j], 1e-9);
  }
  for (int j = 0; j < 9; ++j)
    EXPECT_NEAR(a.right_from_left_R.val[j], b.right_from_left_R.val[j], 1e-9) << j;
  for (int j = 0; j < 3; ++j)
    EXPECT_NEAR(a.right_from_left_t[j], b.right_from_left_t[j], 1e-9) << j;
}

}  // namespace testing_util
}  // namespace aerograsp
