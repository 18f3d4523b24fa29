#include "app/cli_options.h"

#include <stdexcept>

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

// A choice entry's help suffix: " (a|b|c)".
std::string ChoiceList(const OptionRegistry::Entry& e) {
  std::string all;
  for (const auto& c : e.choices) all += (all.empty() ? "" : "|") + c;
  return " (" + all + ")";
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
    if (e.kind == OptionRegistry::Kind::kChoice) help += ChoiceList(e);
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

const OptionRegistry::Entry& CliOptions::FindEntry(const std::string& name) const {
  const OptionRegistry::Entry* e = registry_->Find(name);
  if (!e) throw std::logic_error("shortcut for an unregistered option " + name);
  return *e;
}

CLI::Option* CliOptions::AddShortcut(CLI::App* command, const std::string& flag,
                                     const std::string& entry, const std::string& help) {
  const OptionRegistry::Entry& e = FindEntry(entry);
  const std::string text = help + (e.kind == OptionRegistry::Kind::kChoice ? ChoiceList(e) : "");
  return AddShortcut(command, flag, {entry}, text,
                     [](const std::string& value) { return std::vector<std::string>{value}; })
      ->type_name(TypeName(e));
}

CLI::Option* CliOptions::AddShortcut(
    CLI::App* command, const std::string& flag, const std::vector<std::string>& entries,
    const std::string& help, std::function<std::vector<std::string>(const std::string&)> apply) {
  Shortcut s;
  std::string names;
  for (const std::string& name : entries) {
    s.entries.push_back(&FindEntry(name));
    names += (names.empty() ? "--" : ", --") + name;
  }
  values_.emplace_back();
  s.value = &values_.back();
  s.option = command->add_option(flag, *s.value, help + " (shortcut for " + names + ")");
  s.option->default_str(entries.size() == 1 ? s.entries[0]->default_text : "");
  s.apply = std::move(apply);
  shortcuts_.push_back(std::move(s));
  return shortcuts_.back().option;
}

void CliOptions::Apply() {
  if (!config_.empty()) registry_->LoadFile(config_);
  for (const Bound& b : bound_) {
    if (b.option->count() > 0) OptionRegistry::SetFromText(*b.entry, *b.value);
  }
  for (const Shortcut& s : shortcuts_) {
    if (s.option->count() == 0) continue;
    const std::string flag = s.option->get_name();
    if (s.value->empty()) {
      throw UsageError(flag +
                       ": empty value (give a value, or leave the flag out for the default)");
    }
    for (const Bound& b : bound_) {
      for (const auto* e : s.entries) {
        if (b.entry == e && b.option->count() > 0) {
          throw UsageError(flag + " and --" + e->name + " are given together: give one of them");
        }
      }
    }
    const std::vector<std::string> values = s.apply(*s.value);
    for (size_t i = 0; i < s.entries.size(); ++i) {
      try {
        OptionRegistry::SetFromText(*s.entries[i], values.at(i));
      } catch (const UsageError& e) {
        throw UsageError(flag + ": " + e.what());
      }
    }
  }
  if (!write_config_.empty()) registry_->SaveFile(write_config_);
}

void ParseImageSize(const std::string& text, const std::string& flag, int* width, int* height,
                    int min_px, int max_px) {
  const size_t x = text.find_first_of("xX");
  auto side = [&](const std::string& part, int* out) {
    if (part.empty() || part.size() > 6 ||
        part.find_first_not_of("0123456789") != std::string::npos) {
      return false;
    }
    *out = std::stoi(part);
    return *out >= min_px && *out <= max_px;
  };
  int w = 0, h = 0;
  if (x == std::string::npos || !side(text.substr(0, x), &w) || !side(text.substr(x + 1), &h)) {
    throw UsageError(flag + ": '" + text + "' is not WIDTHxHEIGHT with each side in " +
                     std::to_string(min_px) + ".." + std::to_string(max_px) + " px, e.g. 1280x720");
  }
  *width = w;
  *height = h;
}

}  // namespace aerograsp
