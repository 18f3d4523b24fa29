// Fuzzes capture detection and opening (Capture::Open, then reading the first frame) on small
// capture folders whose calibration and list files come from the input.
//
// Input: one selector byte, then the files split at "\n#=#\n" lines. The selector's value mod 6
// picks the layout and the files the parts become (a missing part leaves its file absent):
//   0 folders          calibration.yaml
//   1 folders          intrinsics.yml, extrinsics.yml
//   2 folders (ZED)    SN1000.conf
//   3 euroc            mav0/cam0/sensor.yaml, mav0/cam1/sensor.yaml, mav0/cam0/data.csv,
//                      mav0/cam1/data.csv
//   4 euroc (Kalibr)   camchain.yaml, mav0/cam0/data.csv, mav0/cam1/data.csv
//   5 flat pairs       calibration.yaml
// The images are fixed: two uniform frames per layout (320x240; the ZED layout 672x376), written
// once. (selector / 6) % 2 sets capture.calib_unit to 0.025 instead of 1.
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "io/capture.h"
#include "io/error.h"
#include "tests/fuzz/fuzz_files.h"

using namespace aerograsp;

namespace {

struct Layout {
  const char* dir;
  std::vector<std::string> files;   // Fuzzed, in input order.
  std::vector<std::string> images;  // Fixed.
  int width, height;
};

const std::vector<Layout>& Layouts() {
  static const std::vector<Layout> layouts = {
      {"folders",
       {"calibration.yaml"},
       {"left/000000.png", "left/000001.png", "right/000000.png", "right/000001.png"},
       320,
       240},
      {"stereo_calib",
       {"intrinsics.yml", "extrinsics.yml"},
       {"left/000000.png", "left/000001.png", "right/000000.png", "right/000001.png"},
       320,
       240},
      {"zed",
       {"SN1000.conf"},
       {"left/000000.png", "left/000001.png", "right/000000.png", "right/000001.png"},
       672,
       376},
      {"euroc",
       {"mav0/cam0/sensor.yaml", "mav0/cam1/sensor.yaml", "mav0/cam0/data.csv",
        "mav0/cam1/data.csv"},
       {"mav0/cam0/data/1000000000.png", "mav0/cam0/data/1050000000.png",
        "mav0/cam1/data/1000000000.png", "mav0/cam1/data/1050000000.png"},
       320,
       240},
      {"kalibr",
       {"camchain.yaml", "mav0/cam0/data.csv", "mav0/cam1/data.csv"},
       {"mav0/cam0/data/1000000000.png", "mav0/cam0/data/1050000000.png",
        "mav0/cam1/data/1000000000.png", "mav0/cam1/data/1050000000.png"},
       320,
       240},
      {"flat",
       {"calibration.yaml"},
       {"left01.png", "left02.png", "right01.png", "right02.png"},
       320,
       240},
  };
  return layouts;
}

// The layout's folder with its images, created on first use.
std::string LayoutDir(const Layout& layout) {
  const std::string dir = fuzz::ScratchDir() + "/" + layout.dir;
  static std::vector<std::string> made;
  for (const std::string& m : made) {
    if (m == dir) return dir;
  }
  const cv::Mat image(layout.height, layout.width, CV_8UC1, cv::Scalar(128));
  for (const std::string& name : layout.images) {
    fuzz::WriteFile(dir + "/" + name, "");
    cv::imwrite(dir + "/" + name, image);
  }
  made.push_back(dir);
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const int selector = data[0];
  const Layout& layout = Layouts()[selector % Layouts().size()];
  const std::string dir = LayoutDir(layout);
  const std::vector<std::string> parts = fuzz::SplitFiles(data + 1, size - 1, layout.files.size());
  for (size_t i = 0; i < parts.size(); ++i) fuzz::WriteFile(dir + "/" + layout.files[i], parts[i]);
  CaptureOptions options;
  if ((selector / Layouts().size()) % 2) options.calib_unit = 0.025;
  try {
    const std::unique_ptr<Capture> capture = Capture::Open(dir, options);
    if (capture->size() > 0) capture->Read(0);
  } catch (const Error& e) {
    fuzz::Refused(e);
  }
  for (const std::string& file : layout.files) fuzz::RemoveAll(dir + "/" + file);
  return 0;
}
