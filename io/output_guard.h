// Refusing to write onto what a command reads ("nothing the user owns is ever destroyed").
//
// A command lists the paths it reads (model files, capture folders, config files) and the paths
// it will write, then calls Check() before doing any work. Paths are compared after resolving
// relative parts, `..` and symlinks (std::filesystem::weakly_canonical), and existing files are
// also compared with std::filesystem::equivalent (hard links). Check() throws Error when:
// - an output is an input file ("<out>: is the input <in> (MODEL); choose another output");
// - an output lies inside an input folder (a capture): writing there would change the input;
// - an input lies inside an output folder that the command replaces as a whole (synth --force);
// - two outputs are the same path (`export --ply X --json X`).
// A command that edits a file in place on purpose (`grasp add MODEL`) simply does not list that
// file as an input.
#pragma once

#include <string>
#include <vector>

namespace aerograsp {

struct CaptureOptions;

class OutputGuard {
 public:
  // `path` is read by the command; `role` names it in messages ("MODEL", "--config", "CAPTURE").
  // A folder protects everything inside it. An empty path is ignored.
  void AddInput(const std::string& path, const std::string& role);
  // `path` is written by the command. `replaces_folder`: the command deletes and recreates the
  // whole folder, so nothing else may lie inside it. An empty path is ignored.
  void AddOutput(const std::string& path, const std::string& role, bool replaces_folder = false);
  // A capture the command reads: its folder (or video file) and the files its options name
  // (--capture.masks, --capture.left_video, --capture.right_video, --capture.calibration).
  void AddCapture(const std::string& path, const CaptureOptions& options);
  // Throws Error naming both paths on the first conflict found.
  void Check() const;

 private:
  struct Entry {
    std::string path;  // As given, for messages.
    std::string role;
    std::string resolved;  // weakly_canonical of the absolute path.
    bool replaces_folder = false;
  };
  static Entry Make(const std::string& path, const std::string& role);
  std::vector<Entry> inputs_;
  std::vector<Entry> outputs_;
};

// True when `a` and `b` name the same file or folder (after resolving, or std::filesystem::
// equivalent for existing ones).
bool SamePath(const std::string& a, const std::string& b);

}  // namespace aerograsp
