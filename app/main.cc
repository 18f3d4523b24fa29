// aerograsp: stereo captures in, grasp-annotated metric feature models out.
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "app/command.h"
#include "app/terminal_progress.h"
#include "io/error.h"
#include "io/options.h"

namespace aerograsp {

Progress* CommandContext::progress() {
  if (!progress_) {
    progress_ = std::make_unique<TerminalProgress>(!flags_->quiet && !flags_->json);
    InstallCancelHandler(progress_.get());
  }
  return progress_.get();
}

void CommandContext::Print(const std::string& text) const {
  if (progress_) progress_->FinishLine();
  if (!flags_->quiet && !flags_->json) std::cout << text << std::flush;
}

void CommandContext::Warn(const std::string& text) const {
  if (progress_) progress_->FinishLine();
  if (!flags_->quiet) std::cerr << "warning: " << text << "\n";
}

void CommandContext::EmitJson(const nlohmann::json& summary) const {
  if (flags_->json) std::cout << summary.dump(2) << std::endl;
}

namespace {

size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1])});
      diagonal = up;
    }
  }
  return row[b.size()];
}

// "did you mean --detect.match_ratio?" for each unknown --option of the deepest chosen command.
void SuggestOptions(const CLI::App& app, int argc, char** argv) {
  const CLI::App* command = &app;
  while (!command->get_subcommands().empty()) command = command->get_subcommands().front();
  std::vector<std::string> names;
  for (const CLI::App* c = command; c; c = c->get_parent()) {
    for (const CLI::Option* o : c->get_options()) {
      for (const std::string& n : o->get_lnames()) names.push_back("--" + n);
    }
  }
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg.rfind("--", 0) != 0) continue;
    arg = arg.substr(0, arg.find('='));
    if (std::find(names.begin(), names.end(), arg) != names.end()) continue;
    std::string best;
    size_t best_d = std::max<size_t>(2, arg.size() / 4) + 1;
    for (const std::string& n : names) {
      const size_t d = EditDistance(arg, n);
      if (d < best_d) best_d = d, best = n;
    }
    if (!best.empty()) std::cerr << "unknown option " << arg << ": did you mean " << best << "?\n";
  }
}

}  // namespace
}  // namespace aerograsp

int main(int argc, char** argv) {
  using namespace aerograsp;
  CLI::App app{"aerograsp " AEROGRASP_VERSION
               ": metric, grasp-annotated 3D feature models from stereo captures"};
  app.require_subcommand(1);
  GlobalFlags flags;
  app.add_flag("-q,--quiet", flags.quiet, "No progress and no human-readable summary");
  app.add_flag("--json", flags.json, "Print a machine-readable JSON summary on stdout");
  app.set_version_flag("--version", AEROGRASP_VERSION);
  // Global flags may also follow the subcommand (`aerograsp build ... --json`).
  app.fallthrough();

  RunFunction run;
  const RegisterFunction commands[] = {
      RegisterCalibCommand,  RegisterSynthCommand, RegisterInfoCommand,
      RegisterExportCommand, RegisterBuildCommand, RegisterBatchCommand,
      RegisterDetectCommand, RegisterBenchCommand, RegisterGraspCommand,
  };
  for (RegisterFunction reg : commands) reg(app, &run);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::Success& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    if (dynamic_cast<const CLI::ExtrasError*>(&e)) SuggestOptions(app, argc, argv);
    return 2;
  } catch (const Error& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }
  if (!run) {
    std::cerr << app.help();
    return 2;
  }
  CommandContext context(&flags);
  try {
    return run(context);
  } catch (const CancelledError& e) {
    std::cerr << "\ncancelled: "
              << (context.kept_output.empty()
                      ? "nothing was written"
                      : "nothing else was written; kept " + context.kept_output)
              << "\n";
    return 1;
  } catch (const UsageError& e) {
    // A bad option found only once the command runs (a config file, a checked value): still 2.
    std::cerr << "\nerror: " << e.what() << "\n";
    return 2;
  } catch (const Error& e) {
    std::cerr << "\nerror: " << e.what() << "\n";
    return 1;
  } catch (const cv::Exception& e) {
    std::cerr << "\nerror: OpenCV: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "\nerror: " << e.what() << "\n";
    return 1;
  }
}
