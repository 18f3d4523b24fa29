// Test helpers shared by the io tests (header-only, test code only): where the shared real data
// lives, scratch folders, and checking an Error's message.
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <string>

#include <gtest/gtest.h>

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

}  // namespace testing_util
}  // namespace aerograsp
