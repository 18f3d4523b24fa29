// The colmap program: found, run step by step with a log each, and the two modes' steps.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <fstream>
#include <sstream>
#include <thread>

#include "io/error.h"
#include "io/numeric.h"
#include "io/progress.h"
#include "modeling/colmap_backend_internal.h"

extern char** environ;

namespace aerograsp {
namespace colmap_internal {
namespace {

// Picks mapper's largest model (most registered images).
fs::path LargestModel(const fs::path& mapper_dir, size_t* num_images) {
  fs::path best;
  *num_images = 0;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(mapper_dir, ec)) {
    if (!entry.is_directory() || !fs::exists(entry.path() / "images.bin")) continue;
    const ColmapReconstruction r = ReadColmapModelBinary(entry.path().string());
    if (r.images.size() > *num_images) {
      *num_images = r.images.size();
      best = entry.path();
    }
  }
  return best;
}

// Intrinsics held fixed: "Mapper" spells the flags ba_refine_*, "BundleAdjustment" refine_*.
std::vector<std::string> FixedIntrinsicsFlags(const std::string& group) {
  const std::string p = "--" + group + (group == "Mapper" ? ".ba_refine_" : ".refine_");
  return {p + "focal_length", "0", p + "principal_point", "0", p + "extra_params", "0"};
}

std::vector<std::string> Concat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// Colours from the images only when the workspace has them.
std::vector<std::string> ExtractColorsFlags(const ColmapOptions& options, const Workspace& ws) {
  return {"--Mapper.extract_colors", WritesImages(options, ws) ? "1" : "0"};
}

// rig_bundle_adjuster with the rig of rig.json held fixed and the intrinsics fixed.
void RunRigBundleAdjuster(const fs::path& input, const fs::path& output, ColmapSteps* steps) {
  steps->Run(
      "rig_bundle_adjuster",
      Concat({"--input_path", input.string(), "--output_path", output.string(), "--rig_config_path",
              (steps->workspace().root / "rig.json").string(), "--estimate_rig_relative_poses", "0",
              "--RigBundleAdjustment.refine_relative_poses", "0"},
             FixedIntrinsicsFlags("BundleAdjustment")),
      "rig_bundle_adjuster", output);
}

}  // namespace

std::string TailOfFile(const std::string& path, size_t max_lines) {
  std::ifstream in(path);
  std::deque<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    lines.push_back(line);
    if (lines.size() > max_lines) lines.pop_front();
  }
  std::string out;
  for (const auto& l : lines) out += "\n  | " + l;
  return out;
}

int LastIterations(const std::string& path) {
  std::ifstream in(path);
  int iterations = 0;
  for (std::string line; std::getline(in, line);) {
    const size_t at = line.find("Iterations :");
    if (at != std::string::npos) iterations = std::atoi(line.c_str() + at + 12);
  }
  return iterations;
}

void ColmapSteps::Run(const std::string& command, const std::vector<std::string>& args,
                      const std::string& log_name, const fs::path& output) {
  const std::string log = ws_.log(log_name).string();
  const double s = RunColmapCommand(program_, command, args, log, progress_);
  steps_.push_back({{"step", command}, {"seconds", s}, {"log", log}});
  if (!output.empty() && !fs::exists(output / "images.bin")) {
    throw Error("COLMAP " + command + " exited 0 but wrote no model into " + output.string() +
                "; its log is " + log + ", ending:" + TailOfFile(log, 12));
  }
}

ColmapOutcome RunTriangulateMode(const ColmapInputs& in, const BundleProblem& problem,
                                 const ColmapOptions& options, ColmapSteps* steps) {
  const Workspace& ws = steps->workspace();
  WriteInitialModel(in.rect, in.layout, problem, ws.sparse("input"));
  const fs::path triangulated = FreshDir(ws.sparse("triangulated"));
  steps->Run("point_triangulator",
             Concat(Concat({"--database_path", ws.database().string(), "--image_path",
                            ws.images().string(), "--input_path", ws.sparse("input").string(),
                            "--output_path", triangulated.string()},
                           FixedIntrinsicsFlags("Mapper")),
                    ExtractColorsFlags(options, ws)),
             "point_triangulator", triangulated);
  const fs::path adjusted = FreshDir(ws.sparse("adjusted"));
  if (options.rig) {
    WriteRigConfig(ws.root / "rig.json", in.rect.baseline_m);
    RunRigBundleAdjuster(triangulated, adjusted, steps);
  } else {
    steps->Run("bundle_adjuster",
               Concat({"--input_path", triangulated.string(), "--output_path", adjusted.string()},
                      FixedIntrinsicsFlags("BundleAdjustment")),
               "bundle_adjuster", adjusted);
  }
  ColmapOutcome out;
  out.model_dir = adjusted;
  return out;
}

ColmapOutcome RunMapperMode(const ColmapInputs& in, const BundleProblem& problem,
                            const ColmapOptions& options, ColmapSteps* steps) {
  const Workspace& ws = steps->workspace();
  const fs::path mapper_dir = FreshDir(ws.sparse("mapper"));
  const std::string min_inliers = std::to_string(options.min_pose_inliers);
  steps->Run(
      "mapper",
      Concat(Concat({"--database_path", ws.database().string(), "--image_path",
                     ws.images().string(), "--output_path", mapper_dir.string(),
                     "--Mapper.abs_pose_min_num_inliers", min_inliers,
                     "--Mapper.init_min_num_inliers", std::to_string(2 * options.min_pose_inliers)},
                    FixedIntrinsicsFlags("Mapper")),
             ExtractColorsFlags(options, ws)),
      "mapper");
  ColmapOutcome out;
  size_t num_images = 0;
  out.model_dir = LargestModel(mapper_dir, &num_images);
  if (out.model_dir.empty()) {
    throw Error("COLMAP mapper wrote no model into " + mapper_dir.string() + "; its log is " +
                ws.log("mapper").string() +
                ", ending:" + TailOfFile(ws.log("mapper").string(), 12));
  }
  // Aligned to the first registered frame, then scaled by the SVD fit to the stereo points.
  const ColmapReconstruction rec = ReadColmapModelBinary(out.model_dir.string());
  int ref = -1;
  for (size_t f = 0; f < in.frames.size() && ref < 0; ++f)
    if (in.used[f] && rec.images.count(in.layout.left_id[f])) ref = static_cast<int>(f);
  if (ref < 0) throw Error("COLMAP mapper registered none of the frames' left images");
  const uint32_t ref_image = in.layout.left_id[static_cast<size_t>(ref)];
  BundleProblem unscaled = problem;
  const Rigid3 colmap_from_ref = rec.images.at(ref_image).CamFromWorld().inverse();
  const Mapping first = ApplyReconstruction(rec, in.layout, in.tracks, in.obs_index, in.used, 1.0,
                                            colmap_from_ref.inverse(), &unscaled);
  CheckRegistered(first, in.used_frames, options, "COLMAP mapper");
  const StereoScaleFit fit =
      FitScaleToStereo(unscaled, StereoPointsOfActive(unscaled, in.frames, in.tracks));
  if (fit.frame < 0)
    throw Error("COLMAP mapper: no frame has enough stereo points to fit the scale");
  out.scale = fit.scale;
  out.scale_report = {{"svd_scale", fit.scale},
                      {"svd_fit_frame", in.frames[static_cast<size_t>(fit.frame)].name},
                      {"svd_fit_score_mm", 1000 * fit.score_m}};
  if (options.rig) {
    WriteRigConfig(ws.root / "rig.json", in.rect.baseline_m / out.scale);
    const fs::path adjusted = FreshDir(ws.sparse("adjusted"));
    RunRigBundleAdjuster(out.model_dir, adjusted, steps);
    out.model_dir = adjusted;
  }
  // Our world: the reference frame's initial pose (metric), reached through its COLMAP pose.
  const ColmapReconstruction final_rec = ReadColmapModelBinary(out.model_dir.string());
  Rigid3 ref_from_colmap = final_rec.images.at(ref_image).CamFromWorld();
  ref_from_colmap.translation() *= out.scale;
  out.world_from_colmap =
      problem.left_rect_from_world[static_cast<size_t>(ref)].inverse() * ref_from_colmap;
  return out;
}

}  // namespace colmap_internal

namespace fs = std::filesystem;

std::string ResolveColmapProgram(const std::string& program) {
  auto executable = [](const fs::path& p) {
    std::error_code ec;
    return fs::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0;
  };
  if (program.find('/') != std::string::npos) {
    if (!executable(program)) {
      throw Error("COLMAP program '" + program +
                  "' does not exist or is not executable (colmap.program)");
    }
    return program;
  }
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    const fs::path candidate = fs::path(dir.empty() ? "." : dir) / program;
    if (executable(candidate)) return candidate.string();
  }
  throw Error("COLMAP program '" + program +
              "' not found on PATH; install COLMAP (scripts/setup.sh installs Debian's colmap) or "
              "give its path with --colmap.program");
}

double RunColmapCommand(const std::string& program, const std::string& command,
                        const std::vector<std::string>& args, const std::string& log_path,
                        Progress* progress) {
  BeginStage(progress, "colmap " + command, 0);
  Stopwatch clock;
  std::vector<std::string> argv_text = {program, command, "--log_to_stderr", "1"};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  {
    std::ofstream log(log_path, std::ios::trunc);
    if (!log) throw Error(log_path + ": cannot write the COLMAP log");
    log << "$";
    for (const auto& a : argv_text) log << ' ' << a;
    log << "\n";
  }
  std::vector<char*> argv;
  for (auto& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log_path.c_str(), O_WRONLY | O_APPEND,
                                   0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, program.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    throw Error("cannot start COLMAP " + command + " (" + program + "): " + std::strerror(rc));
  }
  int status = 0;
  for (;;) {
    const pid_t done = waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (done < 0 && errno != EINTR) throw Error("lost track of COLMAP " + command);
    if (progress && progress->cancelled()) {
      kill(pid, SIGTERM);
      waitpid(pid, &status, 0);
      throw CancelledError();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const double seconds = clock.ElapsedSeconds();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    const std::string how = WIFEXITED(status)
                                ? "exit status " + std::to_string(WEXITSTATUS(status))
                                : "killed by signal " + std::to_string(WTERMSIG(status));
    throw Error("COLMAP " + command + " failed (" + how + ") after " + Fixed(seconds, 1) +
                " s; its log is " + log_path +
                ", ending:" + colmap_internal::TailOfFile(log_path, 12));
  }
  Message(progress, "colmap " + command + ": " + Fixed(seconds, 2) + " s");
  return seconds;
}

}  // namespace aerograsp
