// Fuzzes the option registry's readers: JSON config files (LoadFile) and command-line values
// (SetFromText).
//
// The registry holds the io library's own options (capture.*, rectification_check.*) and one
// entry of each kind the other stages register (bool, bounded int, bounded and unbounded double,
// string, choice), with ranges like theirs. Input: one selector byte; even = the rest is a config
// file, odd = the rest is a value for entry (selector / 2) % entries. Whatever is accepted must
// survive the round trips the command line and the studio make (SaveFile then LoadFile, as
// --write-config then --config, and each value's text back through SetFromText); a failure there
// aborts.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "io/capture.h"
#include "io/error.h"
#include "io/options.h"
#include "io/rectify.h"
#include "tests/fuzz/fuzz_files.h"

using namespace aerograsp;

namespace {

struct KindOptions {
  bool flag = true;
  int count = 8;
  double fraction = 0.5;
  double scale = 1.0;
  double offset = 0.0;
  std::string name = "left";
  std::string method = "orb+orb";
};

struct Options {
  CaptureOptions capture;
  RectificationCheckOptions rectification;
  KindOptions kinds;
  OptionRegistry registry;

  Options() {
    capture.Register(&registry);
    rectification.Register(&registry);
    registry.Add("kinds.flag", &kinds.flag, "A bool");
    registry.Add("kinds.count", &kinds.count, "An int in [1, 100000]").Range(1, 100000);
    registry.Add("kinds.fraction", &kinds.fraction, "A double in [0, 1]").Range(0, 1);
    registry.Add("kinds.scale", &kinds.scale, "A positive double").Min(0);
    registry.Add("kinds.offset", &kinds.offset, "Any double");
    registry.Add("kinds.name", &kinds.name, "A string");
    registry.AddChoice("kinds.method", &kinds.method, {"orb+orb", "sift+sift", "akaze+akaze"},
                       "A choice");
  }
};

[[noreturn]] void Fail(const std::string& what, const std::string& detail) {
  std::fprintf(stderr, "fuzz_options: %s: %s\n", what.c_str(), detail.c_str());
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  Options options;
  const OptionRegistry& registry = options.registry;
  const std::string rest(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    if (data[0] % 2 == 0) {
      const std::string path = fuzz::ScratchDir() + "/config.json";
      fuzz::WriteFile(path, rest);
      registry.LoadFile(path);
    } else {
      const auto& entries = registry.entries();
      OptionRegistry::SetFromText(entries[(data[0] / 2) % entries.size()], rest);
    }
  } catch (const UsageError& e) {
    fuzz::Refused(e);
    return 0;
  }
  std::string error;
  options.capture.Check(&error);
  options.rectification.Check(&error);

  // --write-config then --config gives the same values (or --write-config refuses with Error).
  const std::string written = fuzz::ScratchDir() + "/written.json";
  try {
    registry.SaveFile(written);
  } catch (const Error& e) {
    fuzz::Refused(e);
    return 0;
  }
  Options again;
  try {
    again.registry.LoadFile(written);
  } catch (const Error& e) {
    Fail("a written config is refused", e.what());
  }
  if (again.registry.ToJson() != registry.ToJson())
    Fail("a config changes when read back", registry.ToJson().dump());
  for (const OptionRegistry::Entry& e : registry.entries()) {
    try {
      OptionRegistry::SetFromText(*again.registry.Find(e.name), OptionRegistry::ValueText(e));
    } catch (const Error& err) {
      Fail("a value's text is refused", err.what());
    }
  }
  return 0;
}
