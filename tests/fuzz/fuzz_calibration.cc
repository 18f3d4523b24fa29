// Fuzzes every calibration reader of io/capture.h on files written from the input.
//
// Input: one selector byte, then the file(s). The selector's value mod 5 picks the reader:
//   0 ReadCalibrationYaml (calibration.yaml)
//   1 ReadOpenCvStereoCalib (intrinsics.yml, extrinsics.yml; unit 1 or 0.025)
//   2 ReadZedConf (SN1000.conf; image size 2K, FHD, HD, VGA or 640x480)
//   3 ReadEurocSensors (cam0 and cam1 sensor.yaml)
//   4 ReadKalibrCamchain (camchain.yaml)
// Two-file readers take the files split at a "\n#=#\n" line; with no such line both files get
// the same text.
#include <cstdint>
#include <string>
#include <vector>

#include "io/capture.h"
#include "io/error.h"
#include "tests/fuzz/fuzz_files.h"

using namespace aerograsp;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const int selector = data[0];
  std::vector<std::string> files = fuzz::SplitFiles(data + 1, size - 1, 2);
  if (files.size() == 1) files.push_back(files[0]);
  const std::string dir = fuzz::ScratchDir();
  auto write = [&](const std::string& name, const std::string& text) {
    const std::string path = dir + "/" + name;
    fuzz::WriteFile(path, text);
    return path;
  };
  try {
    switch (selector % 5) {
      case 0:
        ReadCalibrationYaml(write("calibration.yaml", files[0]));
        break;
      case 1:
        ReadOpenCvStereoCalib(write("intrinsics.yml", files[0]), write("extrinsics.yml", files[1]),
                              (selector / 5) % 2 ? 0.025 : 1.0);
        break;
      case 2: {
        static const int kSizes[5][2] = {
            {2208, 1242}, {1920, 1080}, {1280, 720}, {672, 376}, {640, 480}};
        const int* wh = kSizes[(selector / 5) % 5];
        ReadZedConf(write("SN1000.conf", files[0]), wh[0], wh[1]);
        break;
      }
      case 3:
        ReadEurocSensors(write("cam0_sensor.yaml", files[0]), write("cam1_sensor.yaml", files[1]));
        break;
      case 4: {
        std::vector<std::string> notes;
        ReadKalibrCamchain(write("camchain.yaml", files[0]), &notes);
        break;
      }
    }
  } catch (const Error& e) {
    fuzz::Refused(e);
  }
  return 0;
}
