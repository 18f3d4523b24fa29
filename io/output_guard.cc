#include "io/output_guard.h"

#include <filesystem>

#include "io/capture.h"
#include "io/error.h"

namespace aerograsp {
namespace fs = std::filesystem;
namespace {

std::string Resolve(const std::string& path) {
  std::error_code ec;
  fs::path p = fs::absolute(path, ec);
  if (ec) p = path;
  fs::path resolved = fs::weakly_canonical(p, ec);
  if (ec) resolved = p.lexically_normal();
  // "dir/" and "dir" are the same folder.
  std::string text = resolved.string();
  while (text.size() > 1 && text.back() == fs::path::preferred_separator) text.pop_back();
  return text;
}

bool Equivalent(const std::string& a, const std::string& b) {
  std::error_code ec;
  return fs::exists(a, ec) && fs::exists(b, ec) && fs::equivalent(a, b, ec) && !ec;
}

// True when resolved path `inner` lies strictly inside resolved folder `outer`.
bool Inside(const std::string& inner, const std::string& outer) {
  const fs::path in(inner), out(outer);
  auto i = in.begin();
  for (auto o = out.begin(); o != out.end(); ++o, ++i) {
    if (i == in.end() || *i != *o) return false;
  }
  return i != in.end();
}

bool IsFolder(const std::string& path) {
  std::error_code ec;
  return fs::is_directory(path, ec);
}

std::string Named(const std::string& path, const std::string& role) {
  return path + " (" + role + ")";
}

}  // namespace

OutputGuard::Entry OutputGuard::Make(const std::string& path, const std::string& role) {
  Entry e;
  e.path = path;
  e.role = role;
  e.resolved = Resolve(path);
  return e;
}

void OutputGuard::AddInput(const std::string& path, const std::string& role) {
  if (!path.empty()) inputs_.push_back(Make(path, role));
}

void OutputGuard::AddOutput(const std::string& path, const std::string& role,
                            bool replaces_folder) {
  if (path.empty()) return;
  outputs_.push_back(Make(path, role));
  outputs_.back().replaces_folder = replaces_folder;
}

void OutputGuard::AddCapture(const std::string& path, const CaptureOptions& options) {
  AddInput(path, "CAPTURE");
  // These are relative to the capture folder (or absolute).
  const auto in_capture = [&](const std::string& file, const std::string& role) {
    if (!file.empty()) AddInput((fs::path(path) / file).string(), role);
  };
  in_capture(options.masks, "--capture.masks");
  in_capture(options.left_video, "--capture.left_video");
  in_capture(options.right_video, "--capture.right_video");
  // A ROS bag's calibration file: relative to the bag's folder when it is there, else as given.
  if (!options.calibration.empty()) {
    AddInput(options.calibration, "--capture.calibration");
    if (fs::path(options.calibration).is_relative()) {
      const fs::path dir =
          fs::is_regular_file(path) ? fs::path(path).parent_path() : fs::path(path);
      AddInput((dir / options.calibration).string(), "--capture.calibration");
    }
  }
}

bool SamePath(const std::string& a, const std::string& b) {
  return Resolve(a) == Resolve(b) || Equivalent(a, b);
}

void OutputGuard::Check() const {
  for (size_t k = 0; k < outputs_.size(); ++k) {
    const Entry& out = outputs_[k];
    for (const Entry& in : inputs_) {
      if (out.resolved == in.resolved || Equivalent(out.path, in.path)) {
        throw Error(Named(out.path, out.role) + ": is the input " + Named(in.path, in.role) +
                    "; writing it would destroy the input, choose another output");
      }
      if (IsFolder(in.path) && Inside(out.resolved, in.resolved)) {
        throw Error(Named(out.path, out.role) + ": lies inside the input folder " +
                    Named(in.path, in.role) + "; writing there would change the input");
      }
      if (out.replaces_folder && Inside(in.resolved, out.resolved)) {
        throw Error(Named(out.path, out.role) + ": is replaced as a whole but holds the input " +
                    Named(in.path, in.role));
      }
    }
    for (size_t j = 0; j < k; ++j) {
      const Entry& other = outputs_[j];
      if (out.resolved == other.resolved || Equivalent(out.path, other.path)) {
        throw Error(Named(out.path, out.role) + ": is also the output " +
                    Named(other.path, other.role) + "; give each output its own path");
      }
      const Entry* folder = out.replaces_folder ? &out : other.replaces_folder ? &other : nullptr;
      const Entry* inner = folder == &out ? &other : &out;
      if (folder && Inside(inner->resolved, folder->resolved)) {
        throw Error(Named(inner->path, inner->role) + ": lies inside the output folder " +
                    Named(folder->path, folder->role) + ", which is replaced as a whole");
      }
    }
  }
}

}  // namespace aerograsp
