// `aerograsp bench build CAPTURE...`: time per modeling stage, wall clock and peak memory, as a
// Markdown table, for one or more feature types.
#include <sys/resource.h>

#include <cstdio>
#include <sstream>

#include "app/cli_options.h"
#include "app/command.h"
#include "io/error.h"
#include "modeling/build.h"

namespace aerograsp {

void RegisterBenchBuildCommand(CLI::App& bench, RunFunction* run) {
  struct Bench {
    std::vector<std::string> captures;
    std::string types = "orb+orb,fast+sift";
    BuildOptions options;
    OptionRegistry registry;
    std::unique_ptr<CliOptions> cli;
  };
  auto c = std::make_shared<Bench>();
  CLI::App* sub = bench.add_subcommand("build", "Time per modeling stage (Markdown table)");
  sub->add_option("CAPTURE...", c->captures, "Capture folders")->required()->type_name("PATH");
  sub->add_option("--types", c->types, "Comma-separated feature types to compare");
  c->options.Register(&c->registry);
  c->cli = std::make_unique<CliOptions>(sub, &c->registry);
  sub->callback([c, run] {
    c->cli->Apply();
    *run = [c](CommandContext& ctx) -> int {
      const char* stages[] = {"features",     "matching", "tracks", "bundle_adjustment",
                              "segmentation", "model",    "total"};
      std::ostringstream table;
      table << "| capture | features | frames | points | BA rms px |";
      for (const char* s : stages) table << " " << s << " s |";
      table << " peak RSS MB |\n|---|---|---|---|---|";
      for (size_t i = 0; i < sizeof(stages) / sizeof(stages[0]); ++i) table << "---|";
      table << "---|\n";
      nlohmann::json out = nlohmann::json::array();
      std::stringstream types(c->types);
      std::vector<std::string> type_list;
      for (std::string t; std::getline(types, t, ',');) type_list.push_back(t);
      for (const auto& path : c->captures) {
        auto capture = Capture::Open(path);
        for (const auto& type : type_list) {
          BuildOptions options = c->options;
          options.features.type = type;
          const BuildResult r = BuildModel(*capture, options, ctx.progress());
          struct rusage usage {};
          getrusage(RUSAGE_SELF, &usage);
          const double rss_mb = usage.ru_maxrss / 1024.0;
          char buf[128];
          std::snprintf(buf, sizeof(buf), "| %s | %s | %d | %d | %.3f |", path.c_str(),
                        type.c_str(), r.summary.tracks.frames_registered, r.summary.model.points,
                        r.summary.adjustment.report.rms_after_px);
          table << buf;
          for (const char* s : stages) {
            std::snprintf(buf, sizeof(buf), " %.2f |", r.summary.Seconds(s));
            table << buf;
          }
          std::snprintf(buf, sizeof(buf), " %.0f |\n", rss_mb);
          table << buf;
          out.push_back({{"capture", path},
                         {"features", type},
                         {"summary", r.summary.ToJson()},
                         {"peak_rss_mb", rss_mb}});
        }
      }
      ctx.Print("\n" + table.str());
      ctx.EmitJson(out);
      return 0;
    };
  });
}

}  // namespace aerograsp
