// Drawing a detection as the paper's Figure 6 shows it, for `aerograsp detect --annotate`.
//
// On the rectified left image: every candidate feature of the search window as a thin white
// circle, the features assigned to the object (the final inliers) as thick green circles, the
// search window as a green rectangle, and, when found, the object's axes (x red, y green, z blue,
// drawn at the object origin) and each grasp (its approach axis as a line to the grasp point,
// the gripper's closing axis as a bar of its opening width) and the model's box as a cyan
// outline, plus a caption in a dark band at the top of the image (one row per model, text scaled
// to the image width). DrawLegend adds the key of these marks in the lower left corner. A pose of
// the right-camera fallback ("right-only" in the caption) draws its right-image inliers where
// the pose projects them into the left image (behind the occluder the left camera sees).
#pragma once

#include <opencv2/core.hpp>

#include "io/model.h"
#include "io/rectify.h"
#include "modeling/runtime/detector.h"

namespace aerograsp {

struct AnnotateOptions {
  double axis_length_m = 0.05;  // Length of the drawn object axes, m.
  int caption_row = 0;          // Row of this detection's caption (the model's index).
};

// Draws `detection` of `model` onto `image` (the rectified left image, grey or BGR; converted to
// BGR in place).
void DrawDetection(const Detection& detection, const Model& model, const RectifiedStereo& rectified,
                   cv::Mat* image, const AnnotateOptions& options = AnnotateOptions());

// The key of the marks DrawDetection draws, in the lower left corner of `image` (BGR).
void DrawLegend(cv::Mat* image);

// Text scale for putText on an image `width` pixels wide (0.6 at 640 px, more on larger ones).
double CaptionScale(int width);

}  // namespace aerograsp
