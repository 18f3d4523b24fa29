// Reading image files of a capture, refusing damaged ones.
//
// OpenCV's decoders accept a JPEG cut short (libjpeg prints "Premature end of JPEG file" and fills
// the rest with grey) and PNG readers vary. A capture copied while it was still being written, or
// a card pulled out mid-recording, gives exactly such files; used silently they become half-grey
// frames that sink a build with a misleading "needs more texture". Before decoding, the file's
// structure is checked:
// - JPEG: the marker segments are walked (so thumbnails inside EXIF are skipped) through every
//   scan to the end-of-image marker; a file that ends before it is truncated;
// - PNG: the chunks are walked by their lengths to IEND;
// other formats are left to their decoders.
#pragma once

#include <string>

#include <opencv2/core.hpp>

namespace aerograsp {

// "" when the bytes hold a complete JPEG or PNG (or another format, not checked), else what is
// wrong ("truncated JPEG: the file ends before its end-of-image marker").
std::string ImageFileDamage(const std::string& bytes);

// Reads and decodes `path` with cv::imdecode `flags`. Throws Error naming the file when it is
// missing, unreadable, damaged (ImageFileDamage) or not an image; `what` ("image", "mask") names
// the kind of file in messages.
cv::Mat ReadImageFile(const std::string& path, int flags, const std::string& what = "image");

// The image in grey: itself when it has one channel, else converted from BGR (3 channels) or
// BGRA (4 channels).
cv::Mat Gray(const cv::Mat& image);
// The same into `*gray`. When *gray already has the image's size and type CV_8UC1 (a band of rows
// of a larger grey image), the grey pixels are written into its buffer.
void GrayInto(const cv::Mat& image, cv::Mat* gray);

}  // namespace aerograsp
