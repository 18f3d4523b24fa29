#include "io/options.h"

#include <cmath>
#include <cstdio>
#include <fstream>

#include <gtest/gtest.h>

#include "io/error.h"
#include "io/units.h"

namespace aerograsp {
namespace {

struct Demo {
  bool flag = true;
  int count = 3;
  double tol = 1.5;
  std::string kind = "orb";
  void Register(OptionRegistry* r) {
    r->Add("stage.flag", &flag, "a flag");
    r->Add("stage.count", &count, "a count").Min(1);
    r->Add("stage.tol", &tol, "a tolerance").Range(0, 10);
    r->AddChoice("other.kind", &kind, {"orb", "sift"}, "a kind");
  }
};

TEST(OptionRegistry, JsonRoundTripAndPrecedence) {
  Demo a;
  OptionRegistry ra;
  a.Register(&ra);
  const auto j = ra.ToJson();
  EXPECT_EQ(j["stage"]["count"], 3);
  EXPECT_EQ(j["other"]["kind"], "orb");
  EXPECT_EQ(ra.Find("stage.tol")->default_text, "1.5");

  Demo b;
  b.count = 9;
  b.kind = "sift";
  OptionRegistry rb;
  b.Register(&rb);
  ra.FromJson(rb.ToJson(), "test");
  EXPECT_EQ(a.count, 9);
  EXPECT_EQ(a.kind, "sift");
}

TEST(OptionRegistry, RejectsBadValuesNamingTheOption) {
  Demo d;
  OptionRegistry r;
  d.Register(&r);
  try {
    OptionRegistry::SetFromText(*r.Find("stage.count"), "0");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("stage.count"), std::string::npos);
  }
  EXPECT_THROW(OptionRegistry::SetFromText(*r.Find("stage.tol"), "abc"), Error);
  EXPECT_THROW(OptionRegistry::SetFromText(*r.Find("other.kind"), "surf"), Error);
  EXPECT_THROW(OptionRegistry::SetFromText(*r.Find("stage.flag"), "maybe"), Error);
  EXPECT_THROW(r.FromJson(nlohmann::json{{"stage", {{"nope", 1}}}}, "cfg.json"), Error);
  EXPECT_THROW(r.FromJson(nlohmann::json{{"stage", {{"count", "x"}}}}, "cfg.json"), Error);
  EXPECT_EQ(d.count, 3);
}

// The message of the UsageError that `f` throws ("" when it throws none).
template <typename F>
std::string UsageMessage(F f) {
  try {
    f();
  } catch (const UsageError& e) {
    return e.what();
  }
  return "";
}

TEST(OptionRegistry, IntegersAreReadAsIntegersWithTheirRange) {
  Demo d;
  OptionRegistry r;
  d.Register(&r);
  const auto& count = *r.Find("stage.count");
  const std::string range = "[1, 2147483647]";
  // Not integers: the option's name and its range.
  for (const std::string text : {"1e12", "2.0", "0x10", " 5", "5 ", "", "+", "12abc"}) {
    const std::string m = UsageMessage([&] { OptionRegistry::SetFromText(count, text); });
    EXPECT_NE(m.find("stage.count"), std::string::npos) << "'" << text << "': " << m;
    EXPECT_NE(m.find("an integer"), std::string::npos) << "'" << text << "': " << m;
    EXPECT_NE(m.find(range), std::string::npos) << "'" << text << "': " << m;
  }
  // Integers outside int (once narrowed, 1e12 became a negative count) or the entry's range.
  for (const std::string text :
       {"1000000000000", "2147483648", "-2147483649", "99999999999999999999999", "0", "-3"}) {
    const std::string m = UsageMessage([&] { OptionRegistry::SetFromText(count, text); });
    EXPECT_NE(m.find("stage.count: value " + text + " is outside " + range), std::string::npos)
        << m;
  }
  EXPECT_EQ(d.count, 3);
  OptionRegistry::SetFromText(count, "2147483647");
  EXPECT_EQ(d.count, 2147483647);
  OptionRegistry::SetFromText(count, "+7");
  EXPECT_EQ(d.count, 7);

  // The same from JSON: a float is not an integer, a large integer does not wrap around.
  for (const char* json :
       {R"({"stage": {"count": 1e12}})", R"({"stage": {"count": 1000000000000}})",
        R"({"stage": {"count": 18446744073709551615}})", R"({"stage": {"count": 2.5}})"}) {
    const std::string m = UsageMessage([&] { r.FromJson(nlohmann::json::parse(json), "c.json"); });
    EXPECT_NE(m.find("c.json: option 'stage.count'"), std::string::npos) << json << ": " << m;
    EXPECT_NE(m.find(range), std::string::npos) << json << ": " << m;
  }
  EXPECT_EQ(d.count, 7);
}

TEST(OptionRegistry, BadValuesAndConfigsAreUsageErrors) {
  Demo d;
  OptionRegistry r;
  d.Register(&r);
  EXPECT_THROW(OptionRegistry::SetFromText(*r.Find("stage.tol"), "11"), UsageError);
  EXPECT_THROW(OptionRegistry::SetFromText(*r.Find("other.kind"), "surf"), UsageError);
  EXPECT_THROW(r.FromJson(nlohmann::json{{"stage", {{"nope", 1}}}}, "cfg.json"), UsageError);
  EXPECT_THROW(r.LoadFile(testing::TempDir() + "/no_such_config.json"), UsageError);
}

TEST(OptionRegistry, ConfigFileWithTrailingTextIsRefused) {
  Demo d;
  OptionRegistry r;
  d.Register(&r);
  const std::string path = testing::TempDir() + "/options_trailing.json";
  std::ofstream(path) << R"({"stage": {"count": 5}} garbage)";
  const std::string m = UsageMessage([&] { r.LoadFile(path); });
  EXPECT_NE(m.find(path + ": not valid JSON"), std::string::npos) << m;
  EXPECT_EQ(d.count, 3);
  std::ofstream(path) << R"({"stage": {"count": 5}}{"stage": {"count": 6}})";
  EXPECT_THROW(r.LoadFile(path), UsageError);
  // Trailing white space is fine.
  std::ofstream(path) << "{\"stage\": {\"count\": 5}}\n\n";
  r.LoadFile(path);
  EXPECT_EQ(d.count, 5);
  std::remove(path.c_str());
}

TEST(OptionRegistry, FileRoundTripIsAtomic) {
  Demo d;
  d.tol = 2.25;
  OptionRegistry r;
  d.Register(&r);
  const std::string path = testing::TempDir() + "/options_test.json";
  r.SaveFile(path);
  Demo e;
  OptionRegistry re;
  e.Register(&re);
  re.LoadFile(path);
  EXPECT_DOUBLE_EQ(e.tol, 2.25);
  std::ofstream(path) << "{ broken";
  EXPECT_THROW(re.LoadFile(path), Error);
  std::remove(path.c_str());
}

// Found by tests/fuzz: a config's numbers are read exactly, so --write-config then --config gives
// the same values (they were rounded to 12 digits).
TEST(OptionRegistry, ConfigNumbersReadBackExactly) {
  Demo d;
  OptionRegistry r;
  d.Register(&r);
  OptionRegistry::SetFromText(*r.Find("stage.tol"), "1.2345678901234567");
  const std::string path = testing::TempDir() + "/options_exact_test.json";
  r.SaveFile(path);
  Demo e;
  OptionRegistry re;
  e.Register(&re);
  re.LoadFile(path);
  EXPECT_EQ(e.tol, d.tol);
  EXPECT_EQ(re.ToJson(), r.ToJson());
  EXPECT_THROW(re.FromJson(nlohmann::json{{"stage", {{"tol", 10.000000000001}}}}, "cfg.json"),
               UsageError);
  std::remove(path.c_str());
}

// Found by tests/fuzz: a command-line value that is not UTF-8 (a Latin-1 path) cannot go into a
// JSON config; --write-config refuses it naming the option instead of failing in the JSON writer.
TEST(OptionRegistry, SaveFileRefusesValuesThatAreNotUtf8) {
  std::string masks = "masks";
  OptionRegistry r;
  r.Add("capture.masks", &masks, "masks folder");
  OptionRegistry::SetFromText(*r.Find("capture.masks"), "m\xe4sks");
  const std::string path = testing::TempDir() + "/options_utf8_test.json";
  try {
    r.SaveFile(path);
    FAIL() << "no UsageError";
  } catch (const UsageError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(path), std::string::npos) << m;
    EXPECT_NE(m.find("capture.masks"), std::string::npos) << m;
    EXPECT_NE(m.find("UTF-8"), std::string::npos) << m;
  }
  std::ifstream in(path);
  EXPECT_FALSE(in.good());
}

}  // namespace
}  // namespace aerograsp

namespace aerograsp {
namespace {

TEST(Units, LengthsAreMetresUnlessTheyCarryAUnit) {
  EXPECT_DOUBLE_EQ(ParseLengthM("0.12", "x"), 0.12);
  EXPECT_DOUBLE_EQ(ParseLengthM("120mm", "x"), 0.12);
  EXPECT_DOUBLE_EQ(ParseLengthM(" 12 cm ", "x"), 0.12);
  EXPECT_DOUBLE_EQ(ParseLengthM("0.12m", "x"), 0.12);
  EXPECT_DOUBLE_EQ(ParseLengthM("-3e-2 m", "x"), -0.03);
  for (const char* bad : {"", "mm", "12 inches", "1e999", "nan", "12mmm", "1,2"}) {
    EXPECT_THROW(ParseLengthM(bad, "--width"), UsageError) << bad;
  }
  const std::vector<double> p = ParseLengthsM("0, 10cm, 75mm", "--position", {3});
  EXPECT_DOUBLE_EQ(p[0], 0);
  EXPECT_DOUBLE_EQ(p[1], 0.1);
  EXPECT_DOUBLE_EQ(p[2], 0.075);
  const std::vector<double> q = ParseLengthsM("10,20,75mm", "--position", {3});  // Last unit.
  EXPECT_DOUBLE_EQ(q[0], 0.01);
  EXPECT_THROW(ParseLengthsM("1,2", "--position", {3}), UsageError);
  EXPECT_THROW(ParseLengthsM("1,2,", "--position", {3}), UsageError);
  EXPECT_EQ(FormatMm(0.1205), "120.5 mm");
}

TEST(Units, LengthOptionsTakeUnitsOnTheCommandLineAndInConfigs) {
  double width_m = 0.1, gain = 1;
  OptionRegistry r;
  r.Add("gripper.max_opening_m", &width_m, "Opening, m").Range(0.005, 1);
  r.Add("gripper.gain", &gain, "A number").Range(0, 10);
  OptionRegistry::SetFromText(*r.Find("gripper.max_opening_m"), "120mm");
  EXPECT_DOUBLE_EQ(width_m, 0.12);
  try {
    OptionRegistry::SetFromText(*r.Find("gripper.max_opening_m"), "120");
    ADD_FAILURE() << "120 m accepted";
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(),
                 "option gripper.max_opening_m: value 120 m is outside [0.005, 1] m (lengths are "
                 "in metres unless a unit is given, e.g. 120mm)");
  }
  EXPECT_THROW(OptionRegistry::SetFromText(*r.Find("gripper.gain"), "3mm"), UsageError);
  r.FromJson(nlohmann::json::parse(R"({"gripper": {"max_opening_m": "90mm"}})"), "c.json");
  EXPECT_DOUBLE_EQ(width_m, 0.09);
  r.FromJson(nlohmann::json::parse(R"({"gripper": {"max_opening_m": 0.08}})"), "c.json");
  EXPECT_DOUBLE_EQ(width_m, 0.08);
}

// A choice option declared as an enum: names from ChoiceNames, text and JSON by name.
enum class Shade { kLight, kDark, kPitchBlack };
const std::vector<std::string>& ChoiceNames(Shade) {
  static const std::vector<std::string> names{"light", "dark", "pitch-black"};
  return names;
}

struct Painted {
  Shade shade = Shade::kDark;
  double gloss = 0.5;
  int coats = 2;
  void Register(OptionRegistry* r) {
    r->AddChoice("paint.shade", &shade, "the shade");
    r->Add("paint.gloss", &gloss, "gloss").Range(0, 1);
    r->Add("paint.coats", &coats, "coats").Range(1, 5);
  }
};

TEST(OptionRegistry, EnumChoicesReadAndWriteTheirNames) {
  Painted p;
  OptionRegistry r;
  p.Register(&r);
  const OptionRegistry::Entry& e = *r.Find("paint.shade");
  EXPECT_EQ(e.kind, OptionRegistry::Kind::kChoice);
  EXPECT_EQ(e.choices, ChoiceNames(Shade{}));
  EXPECT_EQ(e.default_text, "dark");
  OptionRegistry::SetFromText(e, "pitch-black");
  EXPECT_EQ(p.shade, Shade::kPitchBlack);
  EXPECT_EQ(r.ToJson()["paint"]["shade"], "pitch-black");
  r.FromJson(nlohmann::json{{"paint", {{"shade", "light"}}}}, "cfg.json");
  EXPECT_EQ(p.shade, Shade::kLight);
  EXPECT_EQ(UsageMessage([&] { OptionRegistry::SetFromText(e, "grey"); }),
            "option paint.shade: 'grey' is not one of light, dark, pitch-black");
  EXPECT_EQ(p.shade, Shade::kLight);
  EXPECT_EQ(ChoiceName(Shade::kPitchBlack), "pitch-black");
  EXPECT_EQ(ChoiceFromName<Shade>("dark"), Shade::kDark);
  EXPECT_THROW(ChoiceFromName<Shade>("Dark"), Error);
}

TEST(OptionRegistry, CheckRegisteredTestsValuesAgainstTheirRegistration) {
  Painted p;
  std::string error;
  EXPECT_TRUE(CheckRegistered(p, &error)) << error;
  p.gloss = 1.5;
  EXPECT_FALSE(CheckRegistered(p, &error));
  EXPECT_EQ(error, "option paint.gloss: value 1.5 is outside [0, 1]");
  p.gloss = std::nan("");
  EXPECT_FALSE(CheckRegistered(p, &error));
  EXPECT_EQ(error, "option paint.gloss: value nan is not a finite number");
  p = Painted();
  p.coats = 0;
  EXPECT_FALSE(CheckRegistered(p, &error));
  EXPECT_EQ(error, "option paint.coats: value 0 is outside [1, 5]");
  p = Painted();
  p.shade = static_cast<Shade>(3);
  EXPECT_FALSE(CheckRegistered(p, &error));
  EXPECT_EQ(error, "option paint.shade: the value is not one of light, dark, pitch-black");
  // The registry checks a copy: the options themselves are untouched.
  EXPECT_EQ(static_cast<int>(p.shade), 3);
}

}  // namespace
}  // namespace aerograsp
