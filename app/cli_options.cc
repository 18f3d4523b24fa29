#include "app/cli_options.h"

#include "io/units.h"

namespace aerograsp {
namespace {

// What --help shows for the value: its kind, and the unit a length may carry.
std::string TypeName(const OptionRegistry::Entry& e) {
  switch (e.kind) {
    case OptionRegistry::Kind::kBool:
      return "BOOL";
    case OptionRegistry::Kind::kInt:
      return "INT";
    case OptionRegistry::Kind::kDouble:
      return IsLengthName(e.name) ? "LENGTH" : "NUMBER";
    case OptionRegistry::Kind::kChoice:
      return "CHOICE";
    case OptionRegistry::Kind::kString:
      return "TEXT";
  }
  return "TEXT";
}

}  // namespace

CliOptions::CliOptions(CLI::App* command, OptionRegistry* registry) : registry_(registry) {
  command->add_option("--config", config_, "Read options from a JSON config file")
      ->type_name("FILE");
  command
      ->add_option("--write-config", write_config_,
                   "Write the effective options to a JSON config file")
      ->type_name("FILE");
  for (const auto& e : registry->entries()) {
    values_.emplace_back();
    std::string help = e.help;
    if (e.kind == OptionRegistry::Kind::kChoice) {
      std::string all;
      for (const auto& c : e.choices) all += (all.empty() ? "" : "|") + c;
      help += " (" + all + ")";
    }
    CLI::Option* opt = command->add_option("--" + e.name, values_.back(), help);
    opt->default_str(e.default_text);
    opt->type_name(TypeName(e));
    opt->group(e.group().empty() ? "Options" : e.group() + " options");
    bound_.push_back({&e, opt, &values_.back()});
  }
}

void CliOptions::AddPaths(OutputGuard* guard) const {
  guard->AddInput(config_, "--config");
  guard->AddOutput(write_config_, "--write-config");
}

void CliOptions::Apply() {
  if (!config_.empty()) registry_->LoadFile(config_);
  for (const Bound& b : bound_) {
    if (b.option->count() > 0) OptionRegistry::SetFromText(*b.entry, *b.value);
  }
  if (!write_config_.empty()) registry_->SaveFile(write_config_);
}

}  // namespace aerograsp
