#include "io/options.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "io/error.h"
#include "io/units.h"

namespace aerograsp {
namespace {

std::string FormatDouble(double v) {
  std::ostringstream s;
  s.precision(12);
  s << v;
  return s.str();
}

void CheckRange(const OptionRegistry::Entry& e, double v) {
  if (!(v >= e.min && v <= e.max)) {
    std::ostringstream s;
    const bool length = e.kind == OptionRegistry::Kind::kDouble && IsLengthName(e.name);
    const char* unit = length ? " m" : "";
    s << "option " << e.name << ": value " << FormatDouble(v) << unit << " is outside ["
      << FormatDouble(e.min) << ", " << FormatDouble(e.max) << "]" << unit;
    if (length) s << " (lengths are in metres unless a unit is given, e.g. 120mm)";
    throw UsageError(s.str());
  }
}

// The integers an int entry takes: its range, within int's.
std::pair<long long, long long> IntRange(const OptionRegistry::Entry& e) {
  const double lo = std::max(e.min, static_cast<double>(std::numeric_limits<int>::min()));
  const double hi = std::min(e.max, static_cast<double>(std::numeric_limits<int>::max()));
  return {static_cast<long long>(std::ceil(lo)), static_cast<long long>(std::floor(hi))};
}

std::string IntRangeText(const OptionRegistry::Entry& e) {
  const auto [lo, hi] = IntRange(e);
  return "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
}

// Throws UsageError when `v` (shown as `shown`) is outside an int entry's range.
void CheckIntRange(const OptionRegistry::Entry& e, long long v, const std::string& shown) {
  const auto [lo, hi] = IntRange(e);
  if (v < lo || v > hi) {
    throw UsageError("option " + e.name + ": value " + shown + " is outside " + IntRangeText(e));
  }
}

// Reads `text` as a whole decimal integer (optional sign, digits only) into an int entry.
void SetInt(const OptionRegistry::Entry& e, const std::string& text) {
  const size_t sign = (!text.empty() && (text[0] == '-' || text[0] == '+')) ? 1 : 0;
  bool digits = sign < text.size();
  for (size_t k = sign; k < text.size(); ++k) {
    digits = digits && std::isdigit(static_cast<unsigned char>(text[k]));
  }
  if (!digits) {
    throw UsageError("option " + e.name + ": cannot read '" + text + "' as an integer (range " +
                     IntRangeText(e) + ")");
  }
  // Beyond long long, strtoll gives its limits, which lie outside every int range.
  const long long v = std::strtoll(text.c_str(), nullptr, 10);
  CheckIntRange(e, v, text);
  *static_cast<int*>(e.target) = static_cast<int>(v);
}

std::string ChoicesText(const OptionRegistry::Entry& e) {
  std::string all;
  for (const auto& c : e.choices) all += (all.empty() ? "" : ", ") + c;
  return all;
}

OptionRegistry::Entry MakeEntry(const std::string& name, const std::string& help,
                                OptionRegistry::Kind kind, void* target) {
  OptionRegistry::Entry e;
  e.name = name;
  e.help = help;
  e.kind = kind;
  e.target = target;
  return e;
}

}  // namespace

std::string OptionRegistry::Entry::group() const {
  const auto dot = name.find('.');
  return dot == std::string::npos ? std::string() : name.substr(0, dot);
}

std::string OptionRegistry::Entry::field() const {
  const auto dot = name.find('.');
  return dot == std::string::npos ? name : name.substr(dot + 1);
}

OptionRegistry::Entry& OptionRegistry::AddEntry(Entry entry) {
  for (const Entry& e : entries_) {
    if (e.name == entry.name) throw Error("option registered twice: " + entry.name);
  }
  entry.default_text = ValueText(entry);
  entries_.push_back(std::move(entry));
  return entries_.back();
}

OptionRegistry::Entry& OptionRegistry::Add(const std::string& name, bool* target,
                                           const std::string& help) {
  return AddEntry(MakeEntry(name, help, Kind::kBool, target));
}
OptionRegistry::Entry& OptionRegistry::Add(const std::string& name, int* target,
                                           const std::string& help) {
  return AddEntry(MakeEntry(name, help, Kind::kInt, target));
}
OptionRegistry::Entry& OptionRegistry::Add(const std::string& name, double* target,
                                           const std::string& help) {
  return AddEntry(MakeEntry(name, help, Kind::kDouble, target));
}
OptionRegistry::Entry& OptionRegistry::Add(const std::string& name, std::string* target,
                                           const std::string& help) {
  return AddEntry(MakeEntry(name, help, Kind::kString, target));
}
OptionRegistry::Entry& OptionRegistry::AddChoice(const std::string& name, std::string* target,
                                                 const std::vector<std::string>& choices,
                                                 const std::string& help) {
  return AddChoiceEntry(
      name, help, choices,
      [target, choices] {
        const auto it = std::find(choices.begin(), choices.end(), *target);
        return it == choices.end() ? -1 : static_cast<int>(it - choices.begin());
      },
      [target, choices](int i) { *target = choices[static_cast<size_t>(i)]; });
}

OptionRegistry::Entry& OptionRegistry::AddChoiceEntry(const std::string& name,
                                                      const std::string& help,
                                                      const std::vector<std::string>& choices,
                                                      std::function<int()> index,
                                                      std::function<void(int)> set_index) {
  Entry e = MakeEntry(name, help, Kind::kChoice, nullptr);
  e.choices = choices;
  e.choice_index = std::move(index);
  e.set_choice_index = std::move(set_index);
  return AddEntry(std::move(e));
}

bool OptionRegistry::CheckValues(std::string* error) const {
  for (const Entry& e : entries_) {
    try {
      switch (e.kind) {
        case Kind::kInt: {
          const int v = *static_cast<int*>(e.target);
          CheckIntRange(e, v, std::to_string(v));
          break;
        }
        case Kind::kDouble: {
          const double v = *static_cast<double*>(e.target);
          if (!std::isfinite(v)) {
            throw UsageError("option " + e.name + ": value " + FormatDouble(v) +
                             " is not a finite number");
          }
          CheckRange(e, v);
          break;
        }
        case Kind::kChoice: {
          const int i = e.choice_index();
          if (i < 0 || i >= static_cast<int>(e.choices.size())) {
            throw UsageError("option " + e.name + ": the value is not one of " + ChoicesText(e));
          }
          break;
        }
        case Kind::kBool:
        case Kind::kString:
          break;
      }
    } catch (const UsageError& err) {
      if (error) *error = err.what();
      return false;
    }
  }
  return true;
}

const OptionRegistry::Entry* OptionRegistry::Find(const std::string& name) const {
  for (const Entry& e : entries_) {
    if (e.name == name) return &e;
  }
  return nullptr;
}

std::string OptionRegistry::ValueText(const Entry& e) {
  switch (e.kind) {
    case Kind::kBool:
      return *static_cast<bool*>(e.target) ? "true" : "false";
    case Kind::kInt:
      return std::to_string(*static_cast<int*>(e.target));
    case Kind::kDouble:
      return FormatDouble(*static_cast<double*>(e.target));
    case Kind::kString:
      return *static_cast<std::string*>(e.target);
    case Kind::kChoice: {
      const int i = e.choice_index();
      return i >= 0 && i < static_cast<int>(e.choices.size()) ? e.choices[static_cast<size_t>(i)]
                                                              : std::string("?");
    }
  }
  return {};
}

void OptionRegistry::SetFromText(const Entry& e, const std::string& text) {
  const std::string bad = "option " + e.name + ": cannot read '" + text + "' as ";
  switch (e.kind) {
    case Kind::kBool: {
      if (text == "true" || text == "1" || text == "on" || text == "yes") {
        *static_cast<bool*>(e.target) = true;
      } else if (text == "false" || text == "0" || text == "off" || text == "no") {
        *static_cast<bool*>(e.target) = false;
      } else {
        throw UsageError(bad + "true/false");
      }
      return;
    }
    case Kind::kInt:
      SetInt(e, text);
      return;
    case Kind::kDouble: {
      if (IsLengthName(e.name)) {
        const double v = ParseLengthM(text, "option " + e.name);
        CheckRange(e, v);
        *static_cast<double*>(e.target) = v;
        return;
      }
      size_t used = 0;
      double v = 0;
      try {
        v = std::stod(text, &used);
      } catch (...) {
        used = 0;
      }
      if (used != text.size() || text.empty() || !std::isfinite(v)) {
        throw UsageError(bad + "a number");
      }
      CheckRange(e, v);
      *static_cast<double*>(e.target) = v;
      return;
    }
    case Kind::kChoice: {
      const auto it = std::find(e.choices.begin(), e.choices.end(), text);
      if (it == e.choices.end()) {
        throw UsageError("option " + e.name + ": '" + text + "' is not one of " + ChoicesText(e));
      }
      e.set_choice_index(static_cast<int>(it - e.choices.begin()));
      return;
    }
    case Kind::kString:
      *static_cast<std::string*>(e.target) = text;
      return;
  }
}

nlohmann::json OptionRegistry::ToJson() const {
  nlohmann::json out = nlohmann::json::object();
  for (const Entry& e : entries_) {
    nlohmann::json& slot = e.group().empty() ? out[e.field()] : out[e.group()][e.field()];
    switch (e.kind) {
      case Kind::kBool:
        slot = *static_cast<bool*>(e.target);
        break;
      case Kind::kInt:
        slot = *static_cast<int*>(e.target);
        break;
      case Kind::kDouble:
        slot = *static_cast<double*>(e.target);
        break;
      case Kind::kString:
      case Kind::kChoice:
        slot = ValueText(e);
        break;
    }
  }
  return out;
}

void OptionRegistry::FromJson(const nlohmann::json& config, const std::string& source) const {
  if (!config.is_object()) throw UsageError(source + ": a config must be a JSON object");
  for (auto it = config.begin(); it != config.end(); ++it) {
    std::vector<std::pair<std::string, const nlohmann::json*>> items;
    if (it.value().is_object()) {
      for (auto jt = it.value().begin(); jt != it.value().end(); ++jt) {
        items.emplace_back(it.key() + "." + jt.key(), &jt.value());
      }
    } else {
      items.emplace_back(it.key(), &it.value());
    }
    for (const auto& [name, value] : items) {
      const Entry* e = Find(name);
      if (!e) throw UsageError(source + ": unknown option '" + name + "'");
      const nlohmann::json& v = *value;
      try {
        switch (e->kind) {
          case Kind::kBool:
            if (!v.is_boolean()) throw Error("expected true or false");
            *static_cast<bool*>(e->target) = v.get<bool>();
            break;
          case Kind::kInt:
            if (!v.is_number_integer()) throw Error("expected an integer in " + IntRangeText(*e));
            // Unsigned values above int64's range must not wrap around.
            SetFromText(*e, v.is_number_unsigned() ? std::to_string(v.get<unsigned long long>())
                                                   : std::to_string(v.get<long long>()));
            break;
          case Kind::kDouble: {
            if (v.is_string() && IsLengthName(e->name)) {  // "120mm"
              SetFromText(*e, v.get<std::string>());
              break;
            }
            if (!v.is_number()) throw Error("expected a number");
            // Checked through the text (same messages), then set exactly: FormatDouble keeps 12
            // digits, and a config must read back the values --write-config wrote.
            const double d = v.get<double>();
            if (std::isfinite(d)) CheckRange(*e, d);
            SetFromText(*e, FormatDouble(d));
            *static_cast<double*>(e->target) = d;
            break;
          }
          case Kind::kString:
          case Kind::kChoice:
            if (!v.is_string()) throw Error("expected a string");
            SetFromText(*e, v.get<std::string>());
            break;
        }
      } catch (const Error& err) {
        throw UsageError(source + ": option '" + name + "': " + err.what());
      }
    }
  }
}

void OptionRegistry::LoadFile(const std::string& path) const {
  std::ifstream in(path);
  if (!in) throw UsageError(path + ": cannot open config file");
  std::ostringstream text;
  text << in.rdbuf();
  // One JSON value and nothing after it (`in >> config` would stop after the first value).
  nlohmann::json config;
  try {
    config = nlohmann::json::parse(text.str());
  } catch (const std::exception& e) {
    throw UsageError(path + ": not valid JSON: " + e.what());
  }
  FromJson(config, path);
}

void OptionRegistry::SaveFile(const std::string& path) const {
  // JSON holds only UTF-8 text: a value given on the command line in another encoding (a Latin-1
  // path) is refused here, naming the option, rather than failing inside the JSON writer.
  for (const Entry& e : entries_) {
    if (e.kind != Kind::kString) continue;
    try {
      nlohmann::json(*static_cast<std::string*>(e.target)).dump();
    } catch (const nlohmann::json::type_error&) {
      throw UsageError(path + ": cannot write option " + e.name +
                       ": its value is not valid UTF-8 text");
    }
  }
  WriteFileAtomic(path, ToJson().dump(2) + "\n");
}

}  // namespace aerograsp
