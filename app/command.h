// The `aerograsp` command table.
//
// Each subcommand lives in its own cmd_<name>.cc with one `Register<Name>Command()` that declares
// its flags (options structs through CliOptions) and returns the function that runs it. Parsing
// and validation happen first; the run function then calls the library and returns the exit code.
// Exit codes: 0 success, 1 failure (bad input, failed run, cancel), 2 usage error.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "app/terminal_progress.h"
#include "io/progress.h"

namespace aerograsp {

struct GlobalFlags {
  bool quiet = false;  // No progress, no human summary.
  bool json = false;   // Print a machine-readable summary on stdout.
};

// Shared by all commands: how to report and where progress goes.
class CommandContext {
 public:
  explicit CommandContext(const GlobalFlags* flags) : flags_(flags) {}
  const GlobalFlags& flags() const { return *flags_; }
  // Terminal progress (bar on a TTY, plain lines otherwise; silent with --quiet or --json).
  Progress* progress();
  // Human text to stdout unless --quiet/--json.
  void Print(const std::string& text) const;
  // Warning line on stderr unless --quiet.
  void Warn(const std::string& text) const;
  // Prints `summary` as JSON on stdout when --json.
  void EmitJson(const nlohmann::json& summary) const;
  // What a cancelled or failed run still wrote on purpose (detect's lines so far), for the final
  // message; "" = nothing.
  std::string kept_output;

 private:
  const GlobalFlags* flags_;
  std::unique_ptr<TerminalProgress> progress_;
};

using RunFunction = std::function<int(CommandContext&)>;
// Adds a subcommand to `app`; when it is chosen on the command line its run function is stored in
// `*run`.
using RegisterFunction = void (*)(CLI::App& app, RunFunction* run);

void RegisterCalibCommand(CLI::App& app, RunFunction* run);
void RegisterSynthCommand(CLI::App& app, RunFunction* run);
void RegisterInfoCommand(CLI::App& app, RunFunction* run);
void RegisterExportCommand(CLI::App& app, RunFunction* run);
void RegisterDetectCommand(CLI::App& app, RunFunction* run);
void RegisterBuildCommand(CLI::App& app, RunFunction* run);
void RegisterBatchCommand(CLI::App& app, RunFunction* run);
void RegisterBenchCommand(CLI::App& app, RunFunction* run);
void RegisterGraspCommand(CLI::App& app, RunFunction* run);

}  // namespace aerograsp
