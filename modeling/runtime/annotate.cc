#include "modeling/runtime/annotate.h"

#include <algorithm>

#include <cstdio>

#include <opencv2/imgproc.hpp>

namespace aerograsp {
namespace {

bool Project(const RectifiedStereo& r, const Eigen::Matrix4d& cam_from_x, const Eigen::Vector3d& p,
             cv::Point2f* out) {
  const Eigen::Vector3d q = cam_from_x.block<3, 3>(0, 0) * p + cam_from_x.block<3, 1>(0, 3);
  if (q.z() < 1e-3) return false;
  *out = cv::Point2f(static_cast<float>(r.f * q.x() / q.z() + r.cx),
                     static_cast<float>(r.f * q.y() / q.z() + r.cy));
  return true;
}

const cv::Scalar kWhite(255, 255, 255), kGreen(0, 200, 0), kApproach(0, 255, 255),
    kOpening(255, 0, 255), kBox(255, 255, 0);

// Scales the pixels of `area` by `keep` (a dark, see-through panel under text).
void Darken(cv::Mat* image, const cv::Rect& area, double keep) {
  cv::Mat roi = (*image)(area);
  roi *= keep;
}

// Text with a dark outline, readable on any image.
void Text(cv::Mat* image, const std::string& text, cv::Point at, double scale,
          const cv::Scalar& colour) {
  const int thick = std::max(1, static_cast<int>(std::lround(1.6 * scale)));
  cv::putText(*image, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), thick + 3,
              cv::LINE_AA);
  cv::putText(*image, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, colour, thick, cv::LINE_AA);
}

}  // namespace

double CaptionScale(int width) { return std::max(0.6, 0.6 * width / 640.0); }

void DrawLegend(cv::Mat* image) {
  if (image->channels() == 1) cv::cvtColor(*image, *image, cv::COLOR_GRAY2BGR);
  const double scale = 0.65 * CaptionScale(image->cols);
  const int line = static_cast<int>(26 * scale / 0.6 * 0.75), mark = line;
  const char* labels[] = {
      "candidate feature", "object feature (inlier)", "search window",  "object axes x y z",
      "model box",         "grasp approach",          "gripper opening"};
  const int n = 7;
  int text_w = 0;
  for (const char* l : labels) {
    int base = 0;
    text_w = std::max(text_w, cv::getTextSize(l, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &base).width);
  }
  const cv::Rect panel(8, image->rows - 8 - n * line - 10, text_w + mark * 2 + 24, n * line + 10);
  if (panel.y < 0 || panel.br().x > image->cols) return;  // Too small an image for a key.
  Darken(image, panel, 0.4);
  for (int i = 0; i < n; ++i) {
    const int y = panel.y + 5 + i * line + line / 2;
    const cv::Point a(panel.x + 8, y), b(panel.x + 8 + mark, y), c(panel.x + 8 + mark / 2, y);
    switch (i) {
      case 0:
        cv::circle(*image, c, 4, kWhite, 1, cv::LINE_AA);
        break;
      case 1:
        cv::circle(*image, c, 5, kGreen, 3, cv::LINE_AA);
        break;
      case 2:
        cv::rectangle(*image, cv::Rect(a.x, y - mark / 3, mark, 2 * mark / 3), kGreen, 2);
        break;
      case 3:
        cv::line(*image, a, c, cv::Scalar(0, 0, 255), 2, cv::LINE_AA);
        cv::line(*image, c, b, cv::Scalar(255, 0, 0), 2, cv::LINE_AA);
        cv::line(*image, c, cv::Point(c.x, y - mark / 3), cv::Scalar(0, 255, 0), 2, cv::LINE_AA);
        break;
      case 4:
        cv::rectangle(*image, cv::Rect(a.x, y - mark / 3, mark, 2 * mark / 3), kBox, 1,
                      cv::LINE_AA);
        break;
      case 5:
        cv::arrowedLine(*image, a, b, kApproach, 2, cv::LINE_AA, 0, 0.3);
        break;
      case 6:
        cv::line(*image, a, b, kOpening, 3, cv::LINE_AA);
        break;
    }
    Text(image, labels[i], cv::Point(b.x + 10, y + static_cast<int>(8 * scale)), scale, kWhite);
  }
}

void DrawDetection(const Detection& d, const Model& model, const RectifiedStereo& rectified,
                   cv::Mat* image, const AnnotateOptions& options) {
  if (image->channels() == 1) cv::cvtColor(*image, *image, cv::COLOR_GRAY2BGR);
  const cv::Scalar& white = kWhite;
  const cv::Scalar& green = kGreen;
  for (size_t i = 0; i < d.candidate_px.size(); ++i) {
    const float size = i < d.candidate_size.size() ? d.candidate_size[i] : 7.f;
    // Thin and small, as in the paper's Figure 6: the object must stay visible under them.
    const int radius = std::clamp(static_cast<int>(size / 10.f), 2, 6);
    cv::circle(*image, d.candidate_px[i], radius, white, 1, cv::LINE_AA);
  }
  for (const auto& p : d.inlier_px) cv::circle(*image, p, 5, green, 3, cv::LINE_AA);
  cv::rectangle(*image, d.window, green, 2);
  char caption[160];
  if (d.found) {
    const Eigen::Matrix4d& T = d.left_rect_from_object;
    cv::Point2f o, a;
    if (Project(rectified, T, Eigen::Vector3d::Zero(), &o)) {
      const cv::Scalar colours[3] = {{0, 0, 255}, {0, 255, 0}, {255, 0, 0}};
      for (int k = 0; k < 3; ++k) {
        if (Project(rectified, T, options.axis_length_m * Eigen::Vector3d::Unit(k), &a)) {
          cv::arrowedLine(*image, o, a, colours[k], 2, cv::LINE_AA, 0, 0.15);
        }
      }
    }
    // The model's box: its 12 edges.
    const Eigen::Vector3d lo = model.bbox_min_in_object, hi = model.bbox_max_in_object;
    if ((hi - lo).minCoeff() > 0) {
      const auto corner = [&](int c) {
        return Eigen::Vector3d(c & 1 ? hi.x() : lo.x(), c & 2 ? hi.y() : lo.y(),
                               c & 4 ? hi.z() : lo.z());
      };
      for (int c = 0; c < 8; ++c) {
        for (int bit = 1; bit < 8; bit <<= 1) {
          if (c & bit) continue;
          cv::Point2f p0, p1;
          if (Project(rectified, T, corner(c), &p0) &&
              Project(rectified, T, corner(c | bit), &p1)) {
            cv::line(*image, p0, p1, kBox, 1, cv::LINE_AA);
          }
        }
      }
    }
    for (const Grasp& g : model.grasps) {
      cv::Point2f p, pre, c0, c1;
      const Eigen::Vector3d centre = g.position_in_object;
      const Eigen::Vector3d stand_off = centre - g.approach_distance_m * g.approach_in_object;
      const Eigen::Vector3d half = 0.5 * g.opening_width_m * g.closing_in_object;
      if (!Project(rectified, T, centre, &p)) continue;
      if (Project(rectified, T, stand_off, &pre)) {
        cv::arrowedLine(*image, pre, p, kApproach, 2, cv::LINE_AA, 0, 0.1);
      }
      if (Project(rectified, T, centre - half, &c0) && Project(rectified, T, centre + half, &c1)) {
        cv::line(*image, c0, c1, kOpening, 3, cv::LINE_AA);
      }
    }
    const Eigen::Vector3d t = d.camera_from_object.block<3, 1>(0, 3);
    std::snprintf(caption, sizeof(caption),
                  "%s: found%s, %d inliers (%d stereo), t = (%.3f, %.3f, %.3f) m", d.model.c_str(),
                  d.left_only    ? " (left-only)"
                  : d.right_only ? " (right-only)"
                                 : "",
                  d.inliers, d.stereo_inliers, t.x(), t.y(), t.z());
  } else {
    std::snprintf(caption, sizeof(caption), "%s: not found (%d matches)", d.model.c_str(),
                  d.matches);
  }
  // The caption in a dark band across the top, one row per model.
  int base = 0;
  const double fit = (image->cols - 16.0) /
                     cv::getTextSize(caption, cv::FONT_HERSHEY_SIMPLEX, 1.0, 2, &base).width;
  const double scale = std::min(CaptionScale(image->cols), fit);
  const int row_h = static_cast<int>(34 * scale / 0.6 * 0.8);
  const cv::Rect band(0, options.caption_row * row_h, image->cols, row_h);
  if (band.br().y <= image->rows) {
    Darken(image, band, 0.35);
    Text(image, caption, cv::Point(8, band.y + row_h - static_cast<int>(10 * scale)), scale,
         d.found ? cv::Scalar(80, 255, 80) : white);
  }
}

}  // namespace aerograsp
