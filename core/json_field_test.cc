#include "core/json_field.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/support/test_support.h"

namespace posebench {
namespace {

using testing::InputErrorOf;

TEST(JsonFieldTest, ErrorsNameTheFileAndTheKeyPath) {
  const auto doc =
      nlohmann::json::parse(R"({"objects": [{"mass_kg": "heavy", "count": 2.5}], "seed": 1})");
  const JsonField root(doc, "scenes/x.json", "");
  EXPECT_EQ(InputErrorOf([&] { root.Get("objects").At(0).Get("mass_kg").Number(); }),
            "scenes/x.json: objects[0].mass_kg: expected a number");
  EXPECT_EQ(InputErrorOf([&] { root.Get("objects").At(0).Get("count").Int(); }),
            "scenes/x.json: objects[0].count: expected an integer");
  EXPECT_EQ(InputErrorOf([&] { root.Get("support"); }), "scenes/x.json: missing key 'support'");
  EXPECT_EQ(InputErrorOf([&] { root.Get("objects").At(3); }),
            "scenes/x.json: objects: no element 3");
  EXPECT_EQ(InputErrorOf([&] { root.CheckKeys({"objects"}); }),
            "scenes/x.json: seed: unknown key (known here: objects)");
  EXPECT_EQ(InputErrorOf([&] { root.Get("seed").String(); }),
            "scenes/x.json: seed: expected a string");
}

TEST(JsonFieldTest, OptionalMembersTakeTheirDefaultOnlyWhenAbsent) {
  const auto doc = nlohmann::json::parse(R"({"a": 2, "b": true, "c": "x", "d": [1, 2, 3]})");
  const JsonField root(doc, "f.json", "");
  EXPECT_EQ(root.IntOr("a", 7), 2);
  EXPECT_EQ(root.IntOr("z", 7), 7);
  EXPECT_DOUBLE_EQ(root.NumberOr("z", 0.5), 0.5);
  EXPECT_TRUE(root.BoolOr("b", false));
  EXPECT_EQ(root.StringOr("c", "y"), "x");
  EXPECT_THROW(root.BoolOr("a", false), InputError);
  EXPECT_EQ(root.Get("d").Numbers(3), (std::vector<double>{1, 2, 3}));
  EXPECT_THROW(root.Get("d").Numbers(2), InputError);
  EXPECT_NO_THROW(root.CheckKeys({"a", "b", "c", "d"}));
}

TEST(JsonFieldTest, ParseJsonFileReportsSyntaxErrorsAndMissingFiles) {
  testing::TempDir dir;
  testing::WriteFile(dir / "bad.json", "{\"a\": [1, 2,}");
  const std::string error = InputErrorOf([&] { ParseJsonFile(dir / "bad.json"); });
  EXPECT_NE(error.find("bad.json: not valid JSON"), std::string::npos) << error;
  EXPECT_NE(InputErrorOf([&] { ParseJsonFile(dir / "none.json"); }).find("none.json: missing"),
            std::string::npos);
  // A number beyond double's range is nlohmann's out_of_range, not a parse_error: it once escaped
  // as exit 1 without the file's name (issue 25).
  testing::WriteFile(dir / "huge.json", "{\"fx\": 1e999}");
  EXPECT_EQ(InputErrorOf([&] { ParseJsonFile(dir / "huge.json"); }),
            (dir / "huge.json").string() + ": not valid JSON: number overflow parsing '1e999'");
}

}  // namespace
}  // namespace posebench
