// Readers for the calibration formats listed in io/capture.h.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <vector>

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/persistence.hpp>

#include "io/capture.h"
#include "io/error.h"
#include "io/text.h"

namespace aerograsp {
namespace {

std::string ReadTextFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open the file (missing or unreadable)");
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) throw Error(path + ": read error");
  return s.str();
}

// OpenCV's YAML parser needs the items of a block sequence indented deeper than their key;
// Kalibr/ROS files write them at the key's indentation ("T_cn_cnm1:\n- [...]"). Indents those.
std::string IndentBlockSequences(const std::string& text) {
  std::istringstream in(text);
  std::string line, out;
  int key_indent = -1;
  while (std::getline(in, line)) {
    const size_t first = line.find_first_not_of(' ');
    const int indent = first == std::string::npos ? -1 : static_cast<int>(first);
    const bool item =
        indent >= 0 && line[first] == '-' && (first + 1 == line.size() || line[first + 1] == ' ');
    if (key_indent >= 0 && indent == key_indent && item) {
      out += "  " + line + "\n";
      continue;
    }
    if (indent >= 0 && indent <= key_indent) key_indent = -1;
    std::string content = indent >= 0 ? line.substr(first) : "";
    const size_t hash = content.find(" #");
    if (hash != std::string::npos) content.resize(hash);
    while (!content.empty() && (content.back() == ' ' || content.back() == '\r'))
      content.pop_back();
    if (!item && content.size() > 1 && content.back() == ':') key_indent = indent;
    out += line + "\n";
  }
  return out;
}

// OpenCV 4.6's YAML parser loops forever on some documents that yaml-cpp (CheckYamlSyntax)
// accepts or reads differently (all found by fuzzing):
// - lines that fall back below the indentation of the first key (a block mapping cannot continue
//   there in YAML either);
// - text after a "..." document end marker (OpenCV spins on a '-' that does not open "---");
// - a line "----x", which OpenCV takes for a document marker and YAML for text.
// A calibration file is one document, so both are refused. Throws Error naming the line.
void CheckYamlIndentation(const std::string& text, const std::string& path) {
  std::istringstream in(text);
  std::string line;
  int number = 0, root_indent = -1, root_line = 0, end_line = 0;
  while (std::getline(in, line)) {
    ++number;
    const size_t first = line.find_first_not_of(" \r");
    if (first == std::string::npos || line[first] == '#') continue;
    if (end_line > 0) {
      throw Error(path + ": line " + std::to_string(number) +
                  " follows the document end marker '...' (line " + std::to_string(end_line) +
                  "): a calibration file is one YAML document");
    }
    if (line.compare(first, 3, "...") == 0) {
      end_line = number;
      const size_t rest = line.find_first_not_of(" \r", first + 3);
      if (rest != std::string::npos && line[rest] != '#') {
        throw Error(path + ": line " + std::to_string(number) +
                    " has text after the document end marker '...': not valid YAML");
      }
      continue;
    }
    if (line.compare(first, 3, "---") == 0) {
      // A document marker is "---" alone or before a space; OpenCV takes "----x" for one too.
      if (line.size() > first + 3 && line[first + 3] != ' ' && line[first + 3] != '\r') {
        throw Error(path + ": line " + std::to_string(number) +
                    " starts with '---' but is not a document marker: not valid YAML");
      }
      continue;
    }
    if (line.compare(first, 1, "%") == 0) continue;
    const int indent = static_cast<int>(first);
    if (root_indent < 0) {
      root_indent = indent;
      root_line = number;
    } else if (indent < root_indent) {
      throw Error(path + ": line " + std::to_string(number) +
                  " is indented less than the first key (line " + std::to_string(root_line) +
                  "): not valid YAML");
    }
  }
}

// yaml-cpp events are not needed, only whether it parses; the first document's start is kept.
class DocumentStarts : public YAML::EventHandler {
 public:
  std::vector<YAML::Mark> starts;
  void OnDocumentStart(const YAML::Mark& mark) override { starts.push_back(mark); }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark&, YAML::anchor_t) override {}
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t,
                const std::string&) override {}
  void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {}
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t,
                  YAML::EmitterStyle::value) override {}
  void OnMapEnd() override {}
};

// OpenCV 4.6's YAML parser never returns on some malformed documents; each one fuzzing found was
// also invalid YAML. So the text OpenCV will see is parsed first by yaml-cpp (YAML 1.2, fuzzed
// upstream), and what it refuses is refused here, with its line and column. A calibration file is
// one document: a second one is refused too. (yaml-cpp 0.7's LoadAll itself never returns on
// some inputs, such as a lone ",", so the parser is asked for two documents at most.)
void CheckYamlSyntax(const std::string& text, const std::string& path) {
  std::string standard = text;
  // OpenCV's own directive "%YAML:1.0" is not YAML's "%YAML 1.0": comment it out (same lines).
  if (standard.rfind("%YAML:", 0) == 0) standard[0] = '#';
  std::istringstream in(standard);
  DocumentStarts handler;
  try {
    YAML::Parser parser(in);
    if (parser.HandleNextDocument(handler) && parser.HandleNextDocument(handler)) {
      const YAML::Mark& second = handler.starts.back();
      throw Error(path + ": a second YAML document starts at line " +
                  std::to_string(second.line + 1) + ": a calibration file is one document");
    }
  } catch (const YAML::Exception& e) {
    std::ostringstream s;
    s << path << ": malformed YAML";
    if (!e.mark.is_null()) s << " at line " << e.mark.line + 1 << ", column " << e.mark.column + 1;
    s << " (" << e.msg << ")";
    throw Error(s.str());
  }
}

// Opens a YAML/XML file with OpenCV. Plain YAML without the "%YAML:1.0" directive (Kalibr, ROS)
// is accepted by adding the directive in memory.
cv::FileStorage OpenStorage(const std::string& path) {
  std::string text = ReadTextFile(path);
  const bool is_xml = text.find("<?xml") != std::string::npos;
  if (!is_xml) {
    text = IndentBlockSequences(text);
    CheckYamlIndentation(text, path);
    CheckYamlSyntax(text, path);
  }
  if (!is_xml && text.rfind("%YAML", 0) != 0) text = "%YAML:1.0\n" + text;
  try {
    cv::FileStorage fs(text,
                       cv::FileStorage::READ | cv::FileStorage::MEMORY |
                           (is_xml ? cv::FileStorage::FORMAT_XML : cv::FileStorage::FORMAT_YAML));
    if (!fs.isOpened()) throw Error(path + ": not a readable YAML/XML file");
    return fs;
  } catch (const cv::Exception& e) {
    throw Error(path + ": malformed YAML/XML (" + e.err + ")");
  } catch (const std::exception& e) {
    // OpenCV's parser also fails with std::length_error on some malformed keys.
    throw Error(path + ": malformed YAML/XML (" + e.what() + ")");
  }
}

// parent[key], or an empty node when `parent` is not a map (OpenCV asserts on that).
cv::FileNode Child(const cv::FileNode& parent, const std::string& key) {
  return parent.isMap() ? parent[key] : cv::FileNode();
}

cv::FileNode Required(const cv::FileNode& parent, const std::string& key,
                      const std::string& where) {
  if (!parent.isMap()) {
    throw Error(where + ": expected a map of fields (with '" + key + "'), found " +
                (parent.isSeq() ? "a sequence" : "a single value"));
  }
  const cv::FileNode n = parent[key];
  if (n.empty() || n.isNone()) throw Error(where + ": missing field '" + key + "'");
  return n;
}

// All numbers of a node: an !!opencv-matrix, a sequence, a sequence of sequences, a
// {rows, cols, data} map (EuRoC) or a single number.
std::vector<double> Numbers(const cv::FileNode& n, const std::string& what, int depth = 0) {
  // A matrix is at most a map holding a sequence of sequences; deeper nesting is not a matrix
  // (and would recurse without bound: fuzz_calibration overflowed the stack).
  if (depth > 3) throw Error(what + " nests sequences or maps more than 3 levels deep");
  std::vector<double> out;
  try {
    if (n.isMap() && !n["data"].empty() && n["dt"].empty())
      return Numbers(n["data"], what, depth + 1);
    if (n.isMap()) {
      // OpenCV allocates rows x cols x channels before reading the data: a few bytes announcing a
      // huge matrix must not allocate gigabytes.
      const cv::FileNode rows = n["rows"], cols = n["cols"], data = n["data"];
      if (!rows.empty() && !cols.empty()) {
        const std::string dt = n["dt"].isString() ? static_cast<std::string>(n["dt"]) : "";
        const double channels = std::max(1, std::atoi(dt.c_str()));
        const double r = static_cast<double>(rows), c = static_cast<double>(cols);
        if (!(r >= 0 && c >= 0 && r * c * channels <= static_cast<double>(data.size()))) {
          std::ostringstream s;
          s << what << ": rows x cols (" << r << " x " << c << ") is more than the " << data.size()
            << " values of data";
          throw Error(s.str());
        }
      }
      cv::Mat m;
      n >> m;
      if (m.empty()) throw Error(what + " is not a matrix");
      m.convertTo(m, CV_64F);
      m = m.reshape(1, 1);
      return std::vector<double>(m.begin<double>(), m.end<double>());
    }
    if (n.isSeq()) {
      for (const cv::FileNode& e : n) {
        const std::vector<double> v = Numbers(e, what, depth + 1);
        out.insert(out.end(), v.begin(), v.end());
      }
      return out;
    }
    if (n.isReal() || n.isInt()) return {static_cast<double>(n)};
  } catch (const cv::Exception& e) {
    throw Error(what + " cannot be parsed (" + e.err + ")");
  }
  throw Error(what + " is not numeric");
}

std::vector<double> NumbersOfSize(const cv::FileNode& parent, const std::string& key, size_t count,
                                  const std::string& where) {
  const std::vector<double> v = Numbers(Required(parent, key, where), where + ": " + key);
  if (v.size() != count) {
    throw Error(where + ": " + key + " has " + std::to_string(v.size()) + " values, expected " +
                std::to_string(count));
  }
  return v;
}

// An image side read as a number. Values beyond int's range are refused here (the conversion would
// be undefined); zero, negative and implausible sizes are left to StereoCalibration::Validate.
int ImageSide(double v, const std::string& what) {
  if (!(v >= std::numeric_limits<int>::min() && v <= std::numeric_limits<int>::max())) {
    std::ostringstream s;
    s << what << " " << v << " is not an image size in pixels";
    throw Error(s.str());
  }
  return static_cast<int>(v);
}

void SetFromK(const std::vector<double>& k, const std::string& what, CameraIntrinsics* c) {
  if (k[1] != 0 || k[3] != 0 || k[6] != 0 || k[7] != 0 || k[8] != 1) {
    throw Error(what + " is not a camera matrix [fx 0 cx; 0 fy cy; 0 0 1]");
  }
  c->fx = k[0];
  c->cx = k[2];
  c->fy = k[4];
  c->cy = k[5];
}

std::vector<double> Distortion(const std::vector<double>& d, const std::string& what) {
  static const size_t kValid[] = {0, 4, 5, 8, 12, 14};
  if (std::find(std::begin(kValid), std::end(kValid), d.size()) == std::end(kValid)) {
    throw Error(what + " has " + std::to_string(d.size()) +
                " coefficients; OpenCV's model takes 4, 5, 8, 12 or 14");
  }
  return d;
}

cv::Matx33d RotationFrom(const std::vector<double>& v, const std::string& what) {
  if (v.size() == 9) return cv::Matx33d(v.data());
  if (v.size() == 3) {
    cv::Matx33d r;
    cv::Rodrigues(cv::Vec3d(v[0], v[1], v[2]), r);
    return r;
  }
  throw Error(what + " must be a 3x3 rotation matrix or a Rodrigues vector");
}

// 4x4 rigid transform from 16 numbers (row-major), checking the last row.
cv::Matx44d Rigid(const std::vector<double>& v, const std::string& what) {
  if (v.size() != 16) throw Error(what + " must have 16 values (4x4)");
  const cv::Matx44d m(v.data());
  if (std::abs(m(3, 0)) + std::abs(m(3, 1)) + std::abs(m(3, 2)) > 1e-9 ||
      std::abs(m(3, 3) - 1) > 1e-9) {
    throw Error(what + " is not a rigid transform (last row must be 0 0 0 1)");
  }
  return m;
}

cv::Matx33d RotationOf(const cv::Matx44d& m) {
  return {m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), m(2, 0), m(2, 1), m(2, 2)};
}
cv::Vec3d TranslationOf(const cv::Matx44d& m) { return {m(0, 3), m(1, 3), m(2, 3)}; }

cv::Matx44d InverseRigid(const cv::Matx44d& m) {
  const cv::Matx33d rt = RotationOf(m).t();
  const cv::Vec3d t = -(rt * TranslationOf(m));
  return {rt(0, 0), rt(0, 1), rt(0, 2), t[0], rt(1, 0), rt(1, 1), rt(1, 2), t[1],
          rt(2, 0), rt(2, 1), rt(2, 2), t[2], 0,        0,        0,        1};
}

std::string Trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const size_t e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

// Camera of a Kalibr camchain / EuRoC sensor.yaml: pinhole intrinsics [fu fv cu cv],
// resolution [w h] and a radtan or equidistant distortion.
CameraIntrinsics ReadPinholeCamera(const cv::FileNode& node, const std::string& where,
                                   const std::string& distortion_key,
                                   std::vector<std::string>* notes) {
  CameraIntrinsics c;
  const std::string model_name = Lower(static_cast<std::string>(Child(node, "camera_model")));
  if (!model_name.empty() && model_name != "pinhole") {
    throw Error(where + ": camera_model '" + model_name + "' is not supported (only pinhole)");
  }
  const std::vector<double> in = NumbersOfSize(node, "intrinsics", 4, where);
  c.fx = in[0];
  c.fy = in[1];
  c.cx = in[2];
  c.cy = in[3];
  const std::vector<double> res = NumbersOfSize(node, "resolution", 2, where);
  c.width = ImageSide(res[0], where + ": resolution");
  c.height = ImageSide(res[1], where + ": resolution");
  const std::vector<double> d =
      Numbers(Required(node, distortion_key, where), where + ": " + distortion_key);
  std::string dist_model = Lower(static_cast<std::string>(Child(node, "distortion_model")));
  if (dist_model.empty()) dist_model = "radtan";
  if (dist_model == "radtan" || dist_model == "radial-tangential" || dist_model == "plumb_bob") {
    c.distortion = Distortion(d, where + ": " + distortion_key);
  } else if (dist_model == "equidistant" || dist_model == "fisheye") {
    if (d.size() != 4) throw Error(where + ": equidistant distortion needs 4 coefficients");
    if (!(c.fx > 0 && c.fy > 0)) {
      throw Error(where + ": focal length (fx=" + std::to_string(c.fx) +
                  ", fy=" + std::to_string(c.fy) + ") must be positive");
    }
    double max_error_px = 0;
    c.distortion = RationalFromEquidistant(c, {d[0], d[1], d[2], d[3]}, &max_error_px);
    if (notes) {
      std::ostringstream s;
      s.precision(3);
      s << where << ": equidistant distortion converted to OpenCV's rational model (largest "
        << "difference " << max_error_px << " px inside the image)";
      notes->push_back(s.str());
    }
  } else {
    throw Error(where + ": distortion_model '" + dist_model +
                "' is not supported (radtan or equidistant)");
  }
  return c;
}

}  // namespace

std::vector<double> RationalFromEquidistant(const CameraIntrinsics& camera,
                                            const std::array<double, 4>& k, double* max_error_px) {
  // Distorted normalised radius of the equidistant model for an undistorted radius r.
  auto equidistant = [&k](double r) {
    const double t = std::atan(r), t2 = t * t;
    return t * (1 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3]))));
  };
  // Largest distorted radius inside the image (the farthest corner), then the undistorted radius
  // that maps there (bisection; the model is monotonic over any usable field of view).
  double rd_max = 0;
  for (double u : {0.0, camera.width - 1.0}) {
    for (double v : {0.0, camera.height - 1.0}) {
      rd_max =
          std::max(rd_max, std::hypot((u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy));
    }
  }
  double lo = 0, hi = 10;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (equidistant(mid) < rd_max ? lo : hi) = mid;
  }
  const double r_max = 1.05 * hi;
  // rd * (1 + b1 r^2 + b2 r^4 + b3 r^6) = r * (1 + a1 r^2 + a2 r^4 + a3 r^6), linear in a, b.
  const int n = 400;
  cv::Mat A(n, 6, CV_64F), b(n, 1, CV_64F);
  for (int i = 0; i < n; ++i) {
    const double r = r_max * (i + 1) / n, r2 = r * r, rd = equidistant(r);
    double* row = A.ptr<double>(i);
    row[0] = r * r2;
    row[1] = r * r2 * r2;
    row[2] = r * r2 * r2 * r2;
    row[3] = -rd * r2;
    row[4] = -rd * r2 * r2;
    row[5] = -rd * r2 * r2 * r2;
    b.at<double>(i) = rd - r;
  }
  cv::Mat x;
  cv::solve(A, b, x, cv::DECOMP_SVD);
  const double* p = x.ptr<double>();
  const std::vector<double> rational = {p[0], p[1], 0, 0, p[2], p[3], p[4], p[5]};
  double worst = 0;
  const double f = std::max(camera.fx, camera.fy);
  for (int i = 0; i < n; ++i) {
    const double r = r_max * (i + 1) / n, r2 = r * r;
    const double num = 1 + r2 * (p[0] + r2 * (p[1] + r2 * p[2]));
    const double den = 1 + r2 * (p[3] + r2 * (p[4] + r2 * p[5]));
    worst = std::max(worst, f * std::abs(r * num / den - equidistant(r)));
  }
  if (max_error_px) *max_error_px = worst;
  return rational;
}

StereoCalibration ReadCalibrationYaml(const std::string& path) {
  cv::FileStorage fs = OpenStorage(path);
  const cv::FileNode root = fs.root();
  StereoCalibration c;
  c.source = path;
  const std::vector<double> size_w = NumbersOfSize(root, "image_width", 1, path);
  const std::vector<double> size_h = NumbersOfSize(root, "image_height", 1, path);
  c.left.width = c.right.width = ImageSide(size_w[0], path + ": image_width");
  c.left.height = c.right.height = ImageSide(size_h[0], path + ": image_height");
  SetFromK(NumbersOfSize(root, "M1", 9, path), path + ": M1", &c.left);
  SetFromK(NumbersOfSize(root, "M2", 9, path), path + ": M2", &c.right);
  c.left.distortion = Distortion(Numbers(Required(root, "D1", path), path + ": D1"), path + ": D1");
  c.right.distortion =
      Distortion(Numbers(Required(root, "D2", path), path + ": D2"), path + ": D2");
  c.right_from_left_R =
      RotationFrom(Numbers(Required(root, "R", path), path + ": R"), path + ": R");
  const std::vector<double> t = NumbersOfSize(root, "T", 3, path);
  double unit = 1.0;
  const cv::FileNode unit_node = Child(root, "T_unit");
  if (!unit_node.empty()) {
    const std::string u = Lower(static_cast<std::string>(unit_node));
    if (u == "m") {
      unit = 1.0;
    } else if (u == "mm") {
      unit = 0.001;
    } else if (u == "cm") {
      unit = 0.01;
    } else {
      throw Error(path + ": T_unit '" + u + "' is not one of m, cm, mm");
    }
  }
  c.right_from_left_t = cv::Vec3d(t[0], t[1], t[2]) * unit;
  c.Validate();
  return c;
}

StereoCalibration ReadOpenCvStereoCalib(const std::string& intrinsics_path,
                                        const std::string& extrinsics_path, double calib_unit) {
  if (!(calib_unit > 0) || !std::isfinite(calib_unit)) {
    throw Error("calibration unit " + std::to_string(calib_unit) + " must be positive");
  }
  cv::FileStorage in = OpenStorage(intrinsics_path);
  cv::FileStorage ex = OpenStorage(extrinsics_path);
  const cv::FileNode ri = in.root(), re = ex.root();
  StereoCalibration c;
  c.source = intrinsics_path + " + " + extrinsics_path;
  SetFromK(NumbersOfSize(ri, "M1", 9, intrinsics_path), intrinsics_path + ": M1", &c.left);
  SetFromK(NumbersOfSize(ri, "M2", 9, intrinsics_path), intrinsics_path + ": M2", &c.right);
  c.left.distortion =
      Distortion(Numbers(Required(ri, "D1", intrinsics_path), intrinsics_path + ": D1"),
                 intrinsics_path + ": D1");
  c.right.distortion =
      Distortion(Numbers(Required(ri, "D2", intrinsics_path), intrinsics_path + ": D2"),
                 intrinsics_path + ": D2");
  // stereo_calib does not write the image size; some tools add it.
  for (const cv::FileNode& root : {ri, re}) {
    if (!Child(root, "image_width").empty() && !Child(root, "image_height").empty()) {
      c.left.width = c.right.width = static_cast<int>(Child(root, "image_width"));
      c.left.height = c.right.height = static_cast<int>(Child(root, "image_height"));
    }
  }
  c.right_from_left_R =
      RotationFrom(Numbers(Required(re, "R", extrinsics_path), extrinsics_path + ": R"),
                   extrinsics_path + ": R");
  const std::vector<double> t = NumbersOfSize(re, "T", 3, extrinsics_path);
  c.right_from_left_t = cv::Vec3d(t[0], t[1], t[2]) * calib_unit;
  if (c.left.width > 0) c.Validate();
  return c;
}

StereoCalibration ReadZedConf(const std::string& path, int image_width, int image_height) {
  // INI: [section] then key=value lines; names are case-insensitive.
  std::map<std::string, std::map<std::string, std::string>> ini;
  {
    std::istringstream in(ReadTextFile(path));
    std::string line, section;
    int line_no = 0;
    while (std::getline(in, line)) {
      ++line_no;
      line = Trim(line);
      if (line.empty() || line[0] == '#' || line[0] == ';') continue;
      if (line.front() == '[') {
        if (line.back() != ']')
          throw Error(path + ":" + std::to_string(line_no) + ": malformed section");
        section = Lower(Trim(line.substr(1, line.size() - 2)));
        ini[section];
        continue;
      }
      const size_t eq = line.find('=');
      if (eq == std::string::npos || section.empty()) {
        throw Error(path + ":" + std::to_string(line_no) +
                    ": expected key=value inside a [section]");
      }
      ini[section][Lower(Trim(line.substr(0, eq)))] = Trim(line.substr(eq + 1));
    }
  }
  struct Resolution {
    const char* name;
    int width, height;
  };
  static const Resolution kResolutions[] = {
      {"2k", 2208, 1242}, {"fhd", 1920, 1080}, {"hd", 1280, 720}, {"vga", 672, 376}};
  const Resolution* res = nullptr;
  for (const Resolution& r : kResolutions) {
    if (r.width == image_width && r.height == image_height) res = &r;
  }
  if (!res) {
    throw Error(path + ": no ZED calibration for images of " + std::to_string(image_width) + "x" +
                std::to_string(image_height) +
                " (a ZED conf describes 2208x1242, 1920x1080, 1280x720 and 672x376)");
  }
  const std::string suffix = res->name;
  auto value = [&](const std::string& section, const std::vector<std::string>& keys,
                   const double* fallback) -> double {
    auto s = ini.find(section);
    if (s != ini.end()) {
      for (const std::string& key : keys) {
        auto kv = s->second.find(key);
        if (kv == s->second.end()) continue;
        char* end = nullptr;
        const double v = std::strtod(kv->second.c_str(), &end);
        if (kv->second.empty() || *end != '\0' || !std::isfinite(v)) {
          throw Error(path + ": [" + section + "] " + key + " = '" + kv->second +
                      "' is not a number");
        }
        return v;
      }
    }
    if (fallback) return *fallback;
    throw Error(path + ": missing [" + section + "] " + keys.front() + " (needed for " +
                std::to_string(image_width) + "x" + std::to_string(image_height) + " images)");
  };
  const double zero = 0;
  auto camera = [&](const std::string& side) {
    const std::string section = side + "_cam_" + suffix;
    CameraIntrinsics c;
    c.width = image_width;
    c.height = image_height;
    c.fx = value(section, {"fx"}, nullptr);
    c.fy = value(section, {"fy"}, nullptr);
    c.cx = value(section, {"cx"}, nullptr);
    c.cy = value(section, {"cy"}, nullptr);
    c.distortion = {value(section, {"k1"}, &zero), value(section, {"k2"}, &zero),
                    value(section, {"p1"}, &zero), value(section, {"p2"}, &zero),
                    value(section, {"k3"}, &zero)};
    return c;
  };
  StereoCalibration c;
  c.source = path + " [" + Lower(suffix) + "]";
  c.left = camera("left");
  c.right = camera("right");
  const double baseline_mm = value("stereo", {"baseline"}, nullptr);
  const double ty_mm = value("stereo", {"ty_" + suffix, "ty"}, &zero);
  const double tz_mm = value("stereo", {"tz_" + suffix, "tz"}, &zero);
  const cv::Vec3d rodrigues(value("stereo", {"rx_" + suffix, "rx"}, nullptr),
                            value("stereo", {"cv_" + suffix, "ry_" + suffix, "cv", "ry"}, nullptr),
                            value("stereo", {"rz_" + suffix, "rz"}, nullptr));
  cv::Rodrigues(rodrigues, c.right_from_left_R);
  // (Baseline, TY, TZ) is the right camera's centre in the left camera frame, in millimetres.
  const cv::Vec3d right_centre_in_left = cv::Vec3d(baseline_mm, ty_mm, tz_mm) * 0.001;
  c.right_from_left_t = -(c.right_from_left_R * right_centre_in_left);
  c.Validate();
  return c;
}

StereoCalibration ReadEurocSensors(const std::string& cam0_sensor_yaml,
                                   const std::string& cam1_sensor_yaml) {
  StereoCalibration c;
  c.source = cam0_sensor_yaml + " + " + cam1_sensor_yaml;
  cv::Matx44d body_from_cam[2];
  CameraIntrinsics* cams[2] = {&c.left, &c.right};
  const std::string paths[2] = {cam0_sensor_yaml, cam1_sensor_yaml};
  for (int i = 0; i < 2; ++i) {
    cv::FileStorage fs = OpenStorage(paths[i]);
    const cv::FileNode root = fs.root();
    const std::string type = static_cast<std::string>(Child(root, "sensor_type"));
    if (!type.empty() && Lower(type) != "camera") {
      throw Error(paths[i] + ": sensor_type is '" + type + "', not camera");
    }
    *cams[i] = ReadPinholeCamera(root, paths[i], "distortion_coefficients", nullptr);
    body_from_cam[i] =
        Rigid(Numbers(Required(root, "T_BS", paths[i]), paths[i] + ": T_BS"), paths[i] + ": T_BS");
  }
  const cv::Matx44d cam1_from_cam0 = InverseRigid(body_from_cam[1]) * body_from_cam[0];
  c.right_from_left_R = RotationOf(cam1_from_cam0);
  c.right_from_left_t = TranslationOf(cam1_from_cam0);
  c.Validate();
  return c;
}

StereoCalibration ReadKalibrCamchain(const std::string& path, std::vector<std::string>* notes) {
  cv::FileStorage fs = OpenStorage(path);
  const cv::FileNode root = fs.root();
  StereoCalibration c;
  c.source = path;
  const cv::FileNode cam0 = Required(root, "cam0", path);
  const cv::FileNode cam1 = Required(root, "cam1", path);
  c.left = ReadPinholeCamera(cam0, path + ": cam0", "distortion_coeffs", notes);
  c.right = ReadPinholeCamera(cam1, path + ": cam1", "distortion_coeffs", notes);
  const cv::Matx44d cam1_from_cam0 =
      Rigid(Numbers(Required(cam1, "T_cn_cnm1", path + ": cam1"), path + ": cam1: T_cn_cnm1"),
            path + ": cam1: T_cn_cnm1");
  c.right_from_left_R = RotationOf(cam1_from_cam0);
  c.right_from_left_t = TranslationOf(cam1_from_cam0);
  c.Validate();
  return c;
}

}  // namespace aerograsp
