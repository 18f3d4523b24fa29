#include "io/options.h"

#include <cstdio>
#include <fstream>

#include <gtest/gtest.h>

#include "io/error.h"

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

}  // namespace
}  // namespace aerograsp
