// `aerograsp bench render`: time to render one stereo frame of each synth kind (wall and CPU per
// frame, renderer set-up), as a Markdown table. What the test captures cost to make.
#include <cstdio>
#include <ctime>
#include <sstream>

#include <opencv2/core.hpp>

#include "app/cli_options.h"
#include "app/command.h"
#include "io/error.h"
#include "io/options.h"
#include "io/progress.h"
#include "modeling/synth/synth.h"

namespace aerograsp {

void RegisterBenchRenderCommand(CLI::App& bench, RunFunction* run) {
  struct Bench {
    std::string kinds = "model,random,turntable";
    std::string size = "1280x720";
    int frames = 3;
    int samples_per_axis = SynthOptions().samples_per_axis;
  };
  auto c = std::make_shared<Bench>();
  CLI::App* sub = bench.add_subcommand("render", "Render time per synth kind (Markdown table)");
  sub->add_option("--kinds", c->kinds, "Comma-separated synth kinds")->capture_default_str();
  sub->add_option("--size", c->size, "Image size WIDTHxHEIGHT")->capture_default_str();
  sub->add_option("--frames", c->frames, "Frames rendered per kind")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  sub->add_option("--samples-per-axis", c->samples_per_axis, "Anti-aliasing rays per pixel axis")
      ->check(CLI::Range(1, 8))
      ->capture_default_str();
  sub->callback([c, run] {
    int width = 0, height = 0;
    ParseImageSize(c->size, "--size", &width, &height, 32, 8192);
    std::vector<std::string> kinds;
    std::stringstream list(c->kinds);
    for (std::string k; std::getline(list, k, ',');) kinds.push_back(k);
    for (const auto& kind : kinds) {
      try {
        ChoiceFromName<SynthKind>(kind);
      } catch (const Error& e) {
        throw UsageError(std::string("--kinds: ") + e.what());
      }
    }
    auto options_for = [c, width, height](const std::string& kind) {
      SynthOptions o;
      o.kind = ChoiceFromName<SynthKind>(kind);
      o.frames = c->frames;
      o.width = width;
      o.height = height;
      o.samples_per_axis = c->samples_per_axis;
      return o;
    };
    for (const auto& kind : kinds) {
      const SynthOptions o = options_for(kind);
      std::string error;
      if (!o.Check(&error)) throw Error("--kinds " + kind + ": " + error);
    }
    *run = [kinds, width, height, options_for](CommandContext& ctx) -> int {
      std::ostringstream table;
      table << "| kind | size | rays/pixel | set-up s | wall s/frame | CPU s/frame | threads |\n"
               "|---|---|---|---|---|---|---|\n";
      nlohmann::json out = nlohmann::json::array();
      for (const auto& kind : kinds) {
        const SynthOptions o = options_for(kind);
        Stopwatch setup;
        SynthRenderer renderer(o);
        const double setup_s = setup.ElapsedSeconds();
        Stopwatch wall;
        const std::clock_t cpu0 = std::clock();
        for (size_t i = 0; i < renderer.size(); ++i) renderer.RenderFrame(i);
        const double n = static_cast<double>(renderer.size());
        const double wall_s = wall.ElapsedSeconds() / n;
        const double cpu_s = static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC / n;
        char row[256];
        std::snprintf(row, sizeof(row), "| %s | %dx%d | %d | %.2f | %.3f | %.3f | %d |\n",
                      kind.c_str(), width, height, o.samples_per_axis * o.samples_per_axis, setup_s,
                      wall_s, cpu_s, cv::getNumThreads());
        table << row;
        out.push_back({{"kind", kind},
                       {"width", width},
                       {"height", height},
                       {"rays_per_pixel", o.samples_per_axis * o.samples_per_axis},
                       {"setup_s", setup_s},
                       {"wall_s_per_frame", wall_s},
                       {"cpu_s_per_frame", cpu_s}});
      }
      ctx.Print("\n" + table.str());
      ctx.EmitJson(out);
      return 0;
    };
  });
}

}  // namespace aerograsp
