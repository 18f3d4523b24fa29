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
#pragma once

#include <functional>
#include <limits>
#include <string>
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

  const std::vector<Entry>& entries() const { return entries_; }
  const Entry* Find(const std::string& name) const;

  // Current value of an entry as text ("true", "1.5", "orb+orb").
  static std::string ValueText(const Entry& entry);
  // Parses `text` into the entry's target; throws UsageError naming the option on a bad value.
  // Integers are read as integers: "1e12", "2.0" or a value outside the entry's range (and int's)
  // are refused, with the option's name and its range.
  static void SetFromText(const Entry& entry, const std::string& text);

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
  std::vector<Entry> entries_;
};

}  // namespace aerograsp
