// One registration per option, read by the command line, JSON config files and the studio.
//
// Every stage has one options struct with defaults, a `Check()` and a `Register()` that lists its
// fields once:
//
//   struct StereoMatchOptions {
//     double max_row_diff_px = 1.5;  // Largest |y_left - y_right| after rectification.
//     bool Check(std::string* error) const;
//     void Register(OptionRegistry* registry);
//   };
//   void StereoMatchOptions::Register(OptionRegistry* r) {
//     r->Add("stereo.max_row_diff_px", &max_row_diff_px, "Largest row difference, px").Min(0);
//   }
//
// From that single list the command line builds `--stereo.max_row_diff_px` with its help text and
// default (app/cli_options.h), `--config FILE` / `--write-config FILE` read and write
// `{"stereo": {"max_row_diff_px": 1.5}}`, and the studio generates its form with tooltips.
// Names are `group.field`; the group is the JSON object and the form section.
//
// A registration is the whole declaration of an option's simple constraints: its range (`Min`,
// `Max`, `Range`) or its choices. `Check()` starts with `CheckRegistered(*this, error)`, which
// tests every field against that registration with the command line's messages, and adds only
// what relates options to each other:
//
//   bool StereoMatchOptions::Check(std::string* error) const {
//     return CheckRegistered(*this, error);
//   }
//
// Choice options are enums numbered from 0, whose names are found by argument-dependent lookup
// as `const std::vector<std::string>& ChoiceNames(E)`:
//
//   enum class BundleMode { kStereo, kLeftOnly };
//   const std::vector<std::string>& ChoiceNames(BundleMode);   // {"stereo", "left-only"}
//   r->AddChoice("ba.mode", &mode, "Bundle adjustment mode");    // the names come from there
//   ChoiceName(mode)                                               // "stereo"
#pragma once

#include <functional>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/atomic_file.h"
#include "io/error.h"

namespace aerograsp {

// A usage error: an option value that cannot be read or is out of range, an unknown config key, or
// a config file that cannot be read or is not one JSON object. The command line reports these
// with exit code 2 (a plain Error, a failed run, is 1).
class UsageError : public Error {
 public:
  explicit UsageError(const std::string& message) : Error(message) {}
};

class OptionRegistry {
 public:
  enum class Kind { kBool, kInt, kDouble, kString, kChoice };

  struct Entry {
    std::string name;  // "group.field"
    std::string help;  // One line for --help and tooltips.
    Kind kind = Kind::kString;
    void* target = nullptr;
    std::vector<std::string> choices;  // kChoice only.
    // kChoice only: the target's choice as an index into `choices` (-1: none), and its setter.
    std::function<int()> choice_index;
    std::function<void(int)> set_choice_index;
    double min = -std::numeric_limits<double>::infinity();
    double max = std::numeric_limits<double>::infinity();
    std::string default_text;  // Value at registration, as text.

    std::string group() const;  // Part before the first '.'.
    std::string field() const;  // Part after the first '.'.
    Entry& Min(double v) {
      min = v;
      return *this;
    }
    Entry& Max(double v) {
      max = v;
      return *this;
    }
    Entry& Range(double lo, double hi) {
      min = lo;
      max = hi;
      return *this;
    }
  };

  Entry& Add(const std::string& name, bool* target, const std::string& help);
  Entry& Add(const std::string& name, int* target, const std::string& help);
  Entry& Add(const std::string& name, double* target, const std::string& help);
  Entry& Add(const std::string& name, std::string* target, const std::string& help);
  Entry& AddChoice(const std::string& name, std::string* target,
                   const std::vector<std::string>& choices, const std::string& help);
  // An enum choice (see the top of this file); its names are ChoiceNames(E{}).
  template <typename E>
  Entry& AddChoice(const std::string& name, E* target, const std::string& help) {
    static_assert(std::is_enum_v<E>, "a choice option is an enum or a string");
    return AddChoiceEntry(
        name, help, ChoiceNames(E{}), [target] { return static_cast<int>(*target); },
        [target](int i) { *target = static_cast<E>(i); });
  }

  const std::vector<Entry>& entries() const { return entries_; }
  const Entry* Find(const std::string& name) const;

  // Current value of an entry as text ("true", "1.5", "orb+orb").
  static std::string ValueText(const Entry& entry);
  // Parses `text` into the entry's target; throws UsageError naming the option on a bad value.
  // Integers are read as integers: "1e12", "2.0" or a value outside the entry's range (and int's)
  // are refused, with the option's name and its range.
  static void SetFromText(const Entry& entry, const std::string& text);

  // Tests every current value against its entry: a number against its range (an int also
  // against int's), a choice against its choices. Gives `error` the first failure, in the words
  // SetFromText uses ("option ba.loss_px: value 0 is outside [0.05, 50]"), and returns false.
  bool CheckValues(std::string* error) const;

  // All current values as nested JSON: {"group": {"field": value}}.
  nlohmann::json ToJson() const;
  // Sets every value present in `config`. Unknown keys and wrongly typed values throw UsageError
  // naming `source` (a file name) and the key.
  void FromJson(const nlohmann::json& config, const std::string& source) const;

  // Reads/writes a JSON config file (atomic write). Reading takes exactly one JSON object: trailing
  // text after it is refused (UsageError naming the file).
  void LoadFile(const std::string& path) const;
  void SaveFile(const std::string& path) const;

 private:
  Entry& AddEntry(Entry entry);
  Entry& AddChoiceEntry(const std::string& name, const std::string& help,
                        const std::vector<std::string>& choices, std::function<int()> index,
                        std::function<void(int)> set_index);
  std::vector<Entry> entries_;
};

// The simple checks of an options struct, from its registration: registers a copy of `options`
// and tests its values (OptionRegistry::CheckValues).
template <typename Options>
bool CheckRegistered(const Options& options, std::string* error) {
  Options copy = options;
  OptionRegistry registry;
  copy.Register(&registry);
  std::string message;
  if (registry.CheckValues(&message)) return true;
  if (error) *error = message;
  return false;
}

// The name of an enum choice: ChoiceNames(value)[value].
template <typename E>
const std::string& ChoiceName(E value) {
  return ChoiceNames(value).at(static_cast<size_t>(value));
}

// The enum choice of a name; throws Error for a name that is none of ChoiceNames(E{}).
template <typename E>
E ChoiceFromName(const std::string& name) {
  const std::vector<std::string>& names = ChoiceNames(E{});
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return static_cast<E>(i);
  }
  std::string all;
  for (const auto& n : names) all += (all.empty() ? "" : ", ") + n;
  throw Error("'" + name + "' is not one of " + all);
}

}  // namespace aerograsp
