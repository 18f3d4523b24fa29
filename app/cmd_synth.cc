// aerograsp synth OUT: renders a stereo test capture with ground truth (modeling/synth/synth.h).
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
  bool force = false;
};

}  // namespace

void RegisterSynthCommand(CLI::App& app, RunFunction* run) {
  auto state = std::make_shared<SynthCommandState>();
  CLI::App* cmd = app.add_subcommand(
      "synth", "Render a stereo test capture of a textured object with ground truth (gt.json)");
  cmd->add_option("OUT", state->out, "Output capture folder")->required()->type_name("DIR");
  cmd->add_flag("--force", state->force, "Replace a non-empty existing OUT");
  state->options.Register(&state->registry);
  state->cli = std::make_unique<CliOptions>(cmd, &state->registry);
  CliOptions& cli = *state->cli;
  cli.AddShortcut(cmd, "--kind", "synth.kind", "What to render");
  cli.AddShortcut(cmd, "--object", "synth.object", "The object");
  cli.AddShortcut(cmd, "--frames", "synth.frames", "Number of stereo frames (0: the kind's)");
  cli.AddShortcut(cmd, "--size", {"synth.width", "synth.height"}, "Image size WIDTHxHEIGHT",
                  [](const std::string& text) {
                    int w = 0, h = 0;
                    ParseImageSize(text, "--size", &w, &h, 32, 8192);
                    return std::vector<std::string>{std::to_string(w), std::to_string(h)};
                  })
      ->type_name("WxH");
  cli.AddShortcut(cmd, "--seed", "synth.seed", "Seed of scene, poses, exposure and noise");

  cmd->callback([run, state] {
    // OUT is replaced as a whole (with --force): the --config read and the --write-config written
    // must not lie inside it.
    OutputGuard guard;
    guard.AddOutput(state->out, "OUT", /*replaces_folder=*/true);
    state->cli->AddPaths(&guard);
    guard.Check();
    state->cli->Apply();
    std::string error;
    if (!state->options.Check(&error)) throw UsageError(error);
    *run = [state](CommandContext& context) -> int {
      const SynthOptions& o = state->options;
      const SynthCaptureSummary s =
          RenderSynthCapture(o, state->out, state->force, context.progress());
      std::ostringstream text;
      text << "synth: " << s.frames << " stereo frames " << o.width << "x" << o.height << " of a "
           << ChoiceName(o.object) << " (kind " << ChoiceName(o.kind) << ", seed " << o.seed
           << "), " << s.frames_with_object << " with the object, " << s.frames_occluded
           << " occluded\n"
           << "  wrote " << s.path << "/{calibration.yaml, left/, right/, gt.json} in " << s.seconds
           << " s (" << s.seconds_per_frame << " s per frame)\n";
      context.Print(text.str());
      context.EmitJson({{"command", "synth"},
                        {"output", s.path},
                        {"kind", ChoiceName(o.kind)},
                        {"object", ChoiceName(o.object)},
                        {"seed", o.seed},
                        {"frames", s.frames},
                        {"width", o.width},
                        {"height", o.height},
                        {"format", ChoiceName(o.format)},
                        {"frames_with_object", s.frames_with_object},
                        {"frames_occluded", s.frames_occluded},
                        {"seconds", s.seconds},
                        {"seconds_per_frame", s.seconds_per_frame}});
      return 0;
    };
  });
}

}  // namespace aerograsp
