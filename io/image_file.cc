#include "io/image_file.h"

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/error.h"

namespace aerograsp {
namespace {

const char kTruncatedJpeg[] = "truncated JPEG: the file ends before its end-of-image marker";

uint32_t Be(const std::string& b, size_t pos, int bytes) {
  uint32_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | static_cast<uint8_t>(b[pos + i]);
  return v;
}

std::string JpegDamage(const std::string& b) {
  const size_t n = b.size();
  size_t pos = 2;
  while (true) {
    // Bytes between segments are tolerated (libjpeg warns and skips them), fill bytes too.
    const void* ff = pos < n ? std::memchr(b.data() + pos, 0xFF, n - pos) : nullptr;
    if (!ff) return kTruncatedJpeg;
    pos = static_cast<const char*>(ff) - b.data();
    while (pos + 1 < n && static_cast<uint8_t>(b[pos + 1]) == 0xFF) ++pos;
    if (pos + 1 >= n) return kTruncatedJpeg;
    const uint8_t marker = static_cast<uint8_t>(b[pos + 1]);
    if (marker == 0xD9) return "";
    if (marker == 0x00 || marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) {
      pos += 2;
      continue;
    }
    if (pos + 4 > n) return kTruncatedJpeg;
    const uint32_t length = Be(b, pos + 2, 2);
    if (length < 2) return "corrupt JPEG: a segment length below 2 at byte " + std::to_string(pos);
    pos += 2 + length;
    if (pos > n) return kTruncatedJpeg;
    if (marker != 0xDA) continue;
    // Entropy-coded data of a scan: 0xFF is stuffed as FF 00, restart markers FF D0..D7.
    while (true) {
      const void* next = pos < n ? std::memchr(b.data() + pos, 0xFF, n - pos) : nullptr;
      if (!next) return kTruncatedJpeg;
      pos = static_cast<const char*>(next) - b.data();
      if (pos + 1 >= n) return kTruncatedJpeg;
      const uint8_t m = static_cast<uint8_t>(b[pos + 1]);
      if (m == 0x00 || (m >= 0xD0 && m <= 0xD7)) {
        pos += 2;
      } else if (m == 0xFF) {
        pos += 1;
      } else {
        break;  // The next marker: end of image or the next segment.
      }
    }
  }
}

std::string PngDamage(const std::string& b) {
  const size_t n = b.size();
  size_t pos = 8;
  while (true) {
    if (pos + 8 > n) return "truncated PNG: the file ends before its IEND chunk";
    const uint64_t length = Be(b, pos, 4);
    if (length > 0x7FFFFFFFu)
      return "corrupt PNG: a chunk length over 2^31 at byte " + std::to_string(pos);
    const bool end = b.compare(pos + 4, 4, "IEND") == 0;
    pos += 12 + length;
    if (pos > n) return "truncated PNG: the file ends inside a chunk";
    if (end) return "";
  }
}

}  // namespace

std::string ImageFileDamage(const std::string& bytes) {
  if (bytes.size() >= 2 && static_cast<uint8_t>(bytes[0]) == 0xFF &&
      static_cast<uint8_t>(bytes[1]) == 0xD8) {
    return JpegDamage(bytes);
  }
  if (bytes.size() >= 8 && bytes.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0) return PngDamage(bytes);
  return "";
}

cv::Mat ReadImageFile(const std::string& path, int flags, const std::string& what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    if (!std::filesystem::exists(path)) throw Error(path + ": " + what + " is missing");
    throw Error(path + ": cannot open the " + what);
  }
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) throw Error(path + ": read error");
  const std::string bytes = s.str();
  if (bytes.empty()) throw Error(path + ": damaged " + what + " (the file is empty)");
  if (bytes.size() > 0x7FFFFFFFu) throw Error(path + ": " + what + " file over 2 GB");
  const std::string damage = ImageFileDamage(bytes);
  if (!damage.empty()) throw Error(path + ": damaged " + what + " (" + damage + ")");
  cv::Mat image;
  try {
    image = cv::imdecode(
        cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data())),
        flags);
  } catch (const cv::Exception& e) {
    throw Error(path + ": cannot decode the " + what + " (" + e.err + ")");
  }
  if (image.empty()) throw Error(path + ": unreadable " + what + " (not a valid image file)");
  return image;
}

cv::Mat Gray(const cv::Mat& image) {
  cv::Mat gray;
  GrayInto(image, &gray);
  return gray;
}

void GrayInto(const cv::Mat& image, cv::Mat* gray) {
  if (image.channels() == 1) {
    if (gray->size() == image.size() && gray->type() == image.type()) {
      image.copyTo(*gray);
    } else {
      *gray = image;
    }
    return;
  }
  cv::cvtColor(image, *gray, image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
}

}  // namespace aerograsp
