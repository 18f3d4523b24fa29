// aerograsp synth OUT: renders a stereo test capture with ground truth (modeling/synth/synth.h).
#include <cstdio>
#include <memory>
#include <sstream>

#include "app/cli_options.h"
#include "app/command.h"
#include "io/error.h"
#include "io/output_guard.h"
#include "modeling/synth/synth.h"

namespace aerograsp {
namespace {

struct SynthCommandState {
  SynthOptions options;
  OptionRegistry registry;
  std::unique_ptr<CliOptions> cli;
  std::string out;
  std::string size = "1280x720";
  bool force = false;
};

void ParseSize(const std::string& text, int* width, int* height) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X')) {
    throw Error("--size: cannot read '" + text + "' as WIDTHxHEIGHT (e.g. 1280x720)");
  }
  *width = w;
  *height = h;
}

}  // namespace

void RegisterSynthCommand(CLI::App& app, RunFunction* run) {
  auto state = std::make_shared<SynthCommandState>();
  CLI::App* cmd = app.add_subcommand(
      "synth", "Render a stereo test capture of a textured object with ground truth (gt.json)");
  cmd->add_option("OUT", state->out, "Output capture folder")->required()->type_name("DIR");
  cmd->add_option("--kind", state->options.kind,
                  "model (orbit, plain table) | random | approach | turntable (fixed rig, the "
                  "object turns on a disc in a textured room, a hand moves through)")
      ->check(CLI::IsMember({"model", "random", "approach", "turntable"}))
      ->capture_default_str();
  cmd->add_option("--object", state->options.object, "box | can | plainbox")
      ->check(CLI::IsMember({"box", "can", "plainbox"}))
      ->capture_default_str();
  cmd->add_option("--frames", state->options.frames,
                  "Number of stereo frames (0: 48 for model and turntable, 40 for random, 30 for "
                  "approach)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--size", state->size, "Image size WIDTHxHEIGHT")->capture_default_str();
  cmd->add_option("--seed", state->options.seed, "Seed of scene, poses, exposure and noise")
      ->capture_default_str();
  cmd->add_flag("--force", state->force, "Replace a non-empty existing OUT");
  state->options.Register(&state->registry);
  state->cli = std::make_unique<CliOptions>(cmd, &state->registry);

  cmd->callback([run, state] {
    // OUT is replaced as a whole (with --force): the --config read and the --write-config written
    // must not lie inside it.
    OutputGuard guard;
    guard.AddOutput(state->out, "OUT", /*replaces_folder=*/true);
    state->cli->AddPaths(&guard);
    guard.Check();
    ParseSize(state->size, &state->options.width, &state->options.height);
    state->cli->Apply();
    std::string error;
    if (!state->options.Check(&error)) throw Error(error);
    *run = [state](CommandContext& context) -> int {
      const SynthOptions& o = state->options;
      const SynthCaptureSummary s =
          RenderSynthCapture(o, state->out, state->force, context.progress());
      std::ostringstream text;
      text << "synth: " << s.frames << " stereo frames " << o.width << "x" << o.height << " of a "
           << o.object << " (kind " << o.kind << ", seed " << o.seed << "), "
           << s.frames_with_object << " with the object, " << s.frames_occluded << " occluded\n"
           << "  wrote " << s.path << "/{calibration.yaml, left/, right/, gt.json} in " << s.seconds
           << " s (" << s.seconds_per_frame << " s per frame)\n";
      context.Print(text.str());
      context.EmitJson({{"command", "synth"},
                        {"output", s.path},
                        {"kind", o.kind},
                        {"object", o.object},
                        {"seed", o.seed},
                        {"frames", s.frames},
                        {"width", o.width},
                        {"height", o.height},
                        {"format", o.format},
                        {"frames_with_object", s.frames_with_object},
                        {"frames_occluded", s.frames_occluded},
                        {"seconds", s.seconds},
                        {"seconds_per_frame", s.seconds_per_frame}});
      return 0;
    };
  });
}

}  // namespace aerograsp
