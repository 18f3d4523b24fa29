// `aerograsp build CAPTURE -o MODEL` and `aerograsp batch CAPTURE... -o DIR -j N`.
#include <filesystem>
#include <mutex>
#include <set>

#include "app/build_summary.h"
#include "app/cli_options.h"
#include "app/command.h"
#include "io/error.h"
#include "io/model_io.h"
#include "io/output_guard.h"
#include "modeling/build.h"
#include "modeling/parallel.h"

namespace aerograsp {
namespace {

struct BuildCommand {
  std::string capture;
  std::string output;
  CaptureOptions capture_options;
  BuildOptions options;
  OptionRegistry registry;
  std::unique_ptr<CliOptions> cli;
};

// The registry's flags and the shortcuts of build and batch: --features, --ba, --backend and
// --from-colmap.
void AddOptions(CLI::App* sub, BuildCommand* c) {
  c->capture_options.Register(&c->registry);
  c->options.Register(&c->registry);
  c->cli = std::make_unique<CliOptions>(sub, &c->registry);
  c->cli->AddShortcut(sub, "--features", "features.type", "Feature type DETECTOR+DESCRIPTOR");
  c->cli->AddShortcut(sub, "--ba", "ba.mode", "Bundle adjustment mode");
  c->cli->AddShortcut(sub, "--backend", "build.backend", "Triangulation and adjustment");
  c->cli
      ->AddShortcut(
          sub, "--from-colmap", {"build.backend", "colmap.import_path"},
          "Take the poses from an existing COLMAP sparse model (SPARSE_DIR) of the capture's left "
          "images",
          [](const std::string& dir) {
            return std::vector<std::string>{"colmap", dir};
          })
      ->type_name("SPARSE_DIR");
}

// Applies the flags, then checks the options together.
void ApplyOptions(BuildCommand* c) {
  c->cli->Apply();
  std::string error;
  if (!c->options.Check(&error) || !c->capture_options.Check(&error)) throw UsageError(error);
}

// The capture's folder (or video file) name: "a/small/" and "a/small" are both "small".
std::string CaptureName(const std::string& capture) {
  std::filesystem::path p = std::filesystem::path(capture).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  std::string name = p.filename().string();
  if (name.empty() || name == "." || name == "..") {
    std::error_code ec;
    name = std::filesystem::weakly_canonical(std::filesystem::absolute(capture), ec)
               .filename()
               .string();
  }
  return name.empty() ? "capture" : name;
}

// One model path per capture in `dir`: NAME.agm, and NAME-2.agm, NAME-3.agm, ... for captures
// whose folder names collide, so that no model of the run overwrites another.
std::vector<std::string> BatchModelPaths(const std::vector<std::string>& captures,
                                         const std::string& dir) {
  std::set<std::string> taken;
  std::vector<std::string> names(captures.size());
  for (size_t i = 0; i < captures.size(); ++i) {
    if (taken.insert(CaptureName(captures[i])).second) names[i] = CaptureName(captures[i]);
  }
  for (size_t i = 0; i < captures.size(); ++i) {
    for (int k = 2; names[i].empty(); ++k) {
      const std::string name = CaptureName(captures[i]) + "-" + std::to_string(k);
      if (taken.insert(name).second) names[i] = name;
    }
  }
  std::vector<std::string> paths;
  for (const std::string& name : names) {
    paths.push_back((std::filesystem::path(dir) / (name + ".agm")).string());
  }
  return paths;
}

}  // namespace

void RegisterBuildCommand(CLI::App& app, RunFunction* run) {
  auto c = std::make_shared<BuildCommand>();
  CLI::App* sub = app.add_subcommand("build", "Build a metric feature model from a stereo capture");
  sub->add_option("CAPTURE", c->capture, "Capture folder or video")->required()->type_name("PATH");
  sub->add_option("-o,--output", c->output, "Model file to write (.agm)")->required();
  AddOptions(sub, c.get());
  sub->callback([c, run] {
    // Nothing is written onto the capture (`-o CAPTURE/calibration.yaml`) or a config it reads.
    OutputGuard guard;
    guard.AddInput(c->capture, "CAPTURE");
    guard.AddOutput(c->output, "-o");
    c->cli->AddPaths(&guard);
    guard.Check();
    ApplyOptions(c.get());
    guard.AddCapture(c->capture, c->capture_options);
    guard.AddInput(c->options.colmap.import_path, "--colmap.import_path");
    guard.AddOutput(c->options.colmap.workspace, "--colmap.workspace");
    guard.Check();
    *run = [c](CommandContext& ctx) -> int {
      auto capture = Capture::Open(c->capture, c->capture_options);
      for (const auto& w : capture->warnings()) ctx.Warn(w);
      BuildResult result = BuildModel(*capture, c->options, ctx.progress());
      WriteModel(result.model, c->output);
      nlohmann::json summary = result.summary.ToJson();
      summary["model_file"] = c->output;
      ctx.Print("\nbuilt " + c->output + " from " + c->capture + " (" + c->options.features.type +
                ")\n" + FormatBuildSummary(summary));
      ctx.EmitJson(summary);
      return 0;
    };
  });
}

void RegisterBatchCommand(CLI::App& app, RunFunction* run) {
  struct Batch {
    std::vector<std::string> captures;
    std::string output_dir;
    int jobs = 1;
    BuildCommand build;
  };
  auto c = std::make_shared<Batch>();
  CLI::App* sub =
      app.add_subcommand("batch", "Build one model per capture; keeps going when a capture fails");
  sub->add_option("CAPTURE...", c->captures, "Capture folders")->required()->type_name("PATH");
  sub->add_option("-o,--output-dir", c->output_dir, "Folder for the models (NAME.agm)")->required();
  sub->add_option("-j,--jobs", c->jobs, "Captures built at once")->check(CLI::Range(1, 64));
  AddOptions(sub, &c->build);
  sub->callback([c, run] {
    {
      OutputGuard guard;
      for (const std::string& capture : c->captures) guard.AddInput(capture, "CAPTURE");
      c->build.cli->AddPaths(&guard);
      guard.Check();
    }
    ApplyOptions(&c->build);
    OutputGuard guard;
    for (const std::string& capture : c->captures) {
      guard.AddCapture(capture, c->build.capture_options);
    }
    guard.AddOutput(c->output_dir, "-o");
    guard.AddOutput(c->build.options.colmap.workspace, "--colmap.workspace");
    for (const std::string& model : BatchModelPaths(c->captures, c->output_dir)) {
      guard.AddOutput(model, "model");
    }
    guard.Check();
    *run = [c](CommandContext& ctx) -> int {
      const std::vector<std::string> models = BatchModelPaths(c->captures, c->output_dir);
      for (size_t i = 0; i < models.size(); ++i) {
        const std::string natural = CaptureName(c->captures[i]) + ".agm";
        if (std::filesystem::path(models[i]).filename() != natural) {
          ctx.Warn(c->captures[i] + ": another capture is also named " +
                   CaptureName(c->captures[i]) + "; its model is " + models[i]);
        }
      }
      std::filesystem::create_directories(c->output_dir);
      struct Row {
        std::string capture, model, status;
        BuildSummary summary;
      };
      std::vector<Row> rows(c->captures.size());
      std::mutex mutex;
      BuildOptions options = c->build.options;
      if (options.num_threads == 0 && c->jobs > 1) options.num_threads = 1;
      // A failed capture is a row, not an exception; no Progress: a batch is not cancelled.
      ParallelFor(c->captures.size(), c->jobs, nullptr, [&](size_t i, int /*worker*/) {
        Row& row = rows[i];
        row.capture = c->captures[i];
        row.model = models[i];
        try {
          auto capture = Capture::Open(row.capture, c->build.capture_options);
          BuildResult r = BuildModel(*capture, options, nullptr);
          WriteModel(r.model, row.model);
          row.status = "ok";
          row.summary = r.summary;
        } catch (const std::exception& e) {
          row.status = std::string("failed: ") + e.what();
        }
        std::lock_guard<std::mutex> lock(mutex);
        ctx.progress()->Message("[" + std::to_string(i + 1) + "/" +
                                std::to_string(c->captures.size()) + "] " + row.capture + ": " +
                                row.status + (row.status == "ok" ? " -> " + row.model : ""));
      });
      int failed = 0;
      std::string table =
          "\n| capture | status | points | rms px | time s | model |\n|---|---|---|---|---|---|\n";
      nlohmann::json out = nlohmann::json::array();
      for (const Row& r : rows) {
        const bool ok = r.status == "ok";
        failed += ok ? 0 : 1;
        // Built as a string: a long failure message or path is never cut off.
        table +=
            "| " + r.capture + " | " + (ok ? "ok" : r.status) + " | " +
            (ok ? std::to_string(r.summary.model.points) : "-") + " | " +
            (ok ? std::to_string(r.summary.adjustment.report.rms_after_px).substr(0, 5) : "-") +
            " | " + (ok ? std::to_string(r.summary.Seconds("total")).substr(0, 5) : "-") + " | " +
            (ok ? r.model : "-") + " |\n";
        out.push_back({{"capture", r.capture},
                       {"model", ok ? r.model : ""},
                       {"status", r.status},
                       {"summary", ok ? r.summary.ToJson() : nlohmann::json(nullptr)}});
      }
      ctx.Print(table);
      ctx.EmitJson(out);
      return failed ? 1 : 0;
    };
  });
}

}  // namespace aerograsp
