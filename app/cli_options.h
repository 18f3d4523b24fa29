// Binds an OptionRegistry to a CLI11 subcommand: `--group.field VALUE` for each entry (help text
// and default from the registration), plus `--config FILE` and `--write-config FILE`, and the
// short flags a command offers for its most used options (`build --features orb+orb` for
// `--features.type orb+orb`): a shortcut is declared with the entry it sets, takes the entry's
// value syntax and help, and is applied with the other flags, before --write-config is written.
// Precedence: defaults < --config file < flags given on the command line. A shortcut and its
// entry's own flag given together are refused.
#pragma once

#include <deque>
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "io/options.h"
#include "io/output_guard.h"

namespace aerograsp {

class CliOptions {
 public:
  CliOptions(CLI::App* command, OptionRegistry* registry);
  // After parsing: loads --config, applies the given flags, writes --write-config. Throws Error.
  void Apply();
  // True when --write-config was given (commands may stop after writing it).
  bool wrote_config() const { return !write_config_.empty(); }
  // Adds --config (an input) and --write-config (an output) to a command's guard; call before
  // Apply(), which writes the config.
  void AddPaths(OutputGuard* guard) const;

  // `flag` (e.g. "--features") sets the registered option `entry` (e.g. "features.type"); `help`
  // says what it is, "(shortcut for --entry)" is added. Throws std::logic_error for an entry
  // that is not registered (a programming error). Returns the flag (for its type name).
  CLI::Option* AddShortcut(CLI::App* command, const std::string& flag, const std::string& entry,
                           const std::string& help);
  // A shortcut that sets several entries from one value: `apply` parses the text (throwing
  // UsageError naming `flag`) and returns the entries' values as text, in `entries`' order.
  CLI::Option* AddShortcut(CLI::App* command, const std::string& flag,
                           const std::vector<std::string>& entries, const std::string& help,
                           std::function<std::vector<std::string>(const std::string&)> apply);

 private:
  struct Shortcut {
    CLI::Option* option;
    std::string* value;
    std::vector<const OptionRegistry::Entry*> entries;
    std::function<std::vector<std::string>(const std::string&)> apply;
  };
  const OptionRegistry::Entry& FindEntry(const std::string& name) const;
  std::vector<Shortcut> shortcuts_;

  OptionRegistry* registry_;
  std::string config_;
  std::string write_config_;
  struct Bound {
    const OptionRegistry::Entry* entry;
    CLI::Option* option;
    std::string* value;
  };
  std::vector<Bound> bound_;
  std::deque<std::string> values_;
};

// Reads an image size "WIDTHxHEIGHT" (e.g. 1280x720; 'X' too) with each side in [min_px,
// max_px]; throws UsageError naming `flag`.
void ParseImageSize(const std::string& text, const std::string& flag, int* width, int* height,
                    int min_px = 1, int max_px = 8192);

}  // namespace aerograsp
