// Unit: framework/config/json -- typed reads and the schema validator, errors with JSON pointers.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "json/json.hpp"

using namespace pcmpc::json;
using pcmpc::ConfigError;
using pcmpc::ptr;

namespace {
std::string pointerOf(const Json& v, const Json& schema) {
  try {
    validate(v, schema, "");
  } catch (const ConfigError& e) {
    return e.pointer();
  }
  return "<valid>";
}
const Json kSchema = Json::parse(R"({
  "type": "object", "additionalProperties": false, "required": ["levels"],
  "properties": {
    "levels": {"type": "array", "minItems": 1, "items": {
      "type": "object", "additionalProperties": false, "required": ["horizon"],
      "properties": {"horizon": {"type": "integer", "minimum": 1}, "role": {"enum": ["parent", "child"]},
                     "K": {"type": "array"}}}},
    "name": {"type": "string", "default": "x"}
  }})");
}  // namespace

TEST(JsonSchema, ValidDocumentPassesAndDefaultsAreFilled) {
  const Json v = Json::parse(R"({"levels": [{"horizon": 3, "role": "child"}]})");
  EXPECT_EQ(pointerOf(v, kSchema), "<valid>");
  EXPECT_EQ(applyDefaults(v, kSchema)["name"], "x");
}

TEST(JsonSchema, EachViolationNamesItsPointer) {
  EXPECT_EQ(pointerOf(Json::parse(R"({})"), kSchema), "/levels");
  EXPECT_EQ(pointerOf(Json::parse(R"({"levels": []})"), kSchema), "/levels");
  EXPECT_EQ(pointerOf(Json::parse(R"({"levels": [{"horizon": 3}, {"horizon": 0}]})"), kSchema), "/levels/1/horizon");
  EXPECT_EQ(pointerOf(Json::parse(R"({"levels": [{"horizon": 2.5}]})"), kSchema), "/levels/0/horizon");
  EXPECT_EQ(pointerOf(Json::parse(R"({"levels": [{"horizon": 2, "role": "boss"}]})"), kSchema), "/levels/0/role");
  EXPECT_EQ(pointerOf(Json::parse(R"({"levels": [{"horizon": 2, "horizn": 3}]})"), kSchema), "/levels/0/horizn");
  EXPECT_EQ(pointerOf(Json::parse(R"({"levels": [{"horizon": 2}], "name": 3})"), kSchema), "/name");
}

// A missing required key next to an unknown one is usually a misspelling: the message names both.
TEST(JsonSchema, AMissingKeyNamesTheUnknownKeysOfItsObject) {
  try {
    validate(Json::parse(R"({"levels": [{"horizn": 3}]})"), kSchema, "");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.pointer(), "/levels/0/horizon");
    EXPECT_NE(std::string(e.what()).find("required key is missing (this object has the unknown key(s) 'horizn': misspelt?)"),
              std::string::npos)
        << e.what();
  }
  try {  // no unknown key: the message as before
    validate(Json::parse(R"({"levels": [{"role": "child"}]})"), kSchema, "");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), "/levels/0/horizon: required key is missing");
  }
}

TEST(JsonSchema, IntegersTooLargeForTheirTypeAreErrors) {
  const Json schema = Json::parse(R"({"type": "object", "properties": {
    "n": {"type": "integer", "minimum": 1}, "seed": {"type": "integer", "minimum": 0, "maximum": 18446744073709551615}}})");
  auto message = [&](const std::string& text) {
    try {
      validate(Json::parse(text), schema, "");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("<valid>");
  };
  EXPECT_EQ(message(R"({"n": 1e300})"), "/n: expected integer, got number");
  EXPECT_EQ(message(R"({"n": 3000000000})"), "/n: must be <= 2147483647, got 3000000000");
  EXPECT_EQ(message(R"({"n": 2147483647, "seed": 18446744073709551615})"), "<valid>");
  EXPECT_EQ(message(R"({"n": 4.0})"), "<valid>");
}

TEST(JsonSchema, MatrixReadsCheckShapeAndName) {
  EXPECT_EQ(readMatrix(Json::parse("[[1, 2], [3, 4]]"), "/A", 2, 2)(1, 0), 3);
  try {
    readMatrix(Json::parse("[[1, 2], [3]]"), "/system/A");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.pointer(), "/system/A/1");
  }
  try {
    readMatrix(Json::parse("[[1, 2], [3, 4]]"), "/K", 1, 2);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("expected a 1x2 matrix, got 2x2"), std::string::npos) << e.what();
  }
  EXPECT_EQ(ptr("/a", "b/c"), "/a/b~1c");
}

namespace {
// "pointer | message" of the ConfigError `f` throws.
template <class F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.pointer() + " | " + e.message();
  }
  return "<no error>";
}
}  // namespace

TEST(JsonSchema, OnlyBoxBoundsMayBeInfinite) {
  const Eigen::VectorXd b = readBoundVector(Json::parse(R"([1, "inf", "-inf", "+inf"])"), "/upper", 4);
  EXPECT_TRUE(std::isinf(b(1)) && b(1) > 0);
  EXPECT_TRUE(std::isinf(b(2)) && b(2) < 0);
  EXPECT_TRUE(std::isinf(b(3)) && b(3) > 0);
  EXPECT_EQ(errorOf([] { readBoundVector(Json::parse(R"([1, "nan"])"), "/upper", 2); }),
            "/upper/1 | expected a finite number or \"inf\"/\"-inf\", got \"nan\"");
  EXPECT_EQ(errorOf([] { readVector(Json::parse(R"([1, "inf"])"), "/x0"); }),
            "/x0/1 | expected a finite number, got \"inf\" (\"inf\" is accepted in box bounds only)");
  EXPECT_EQ(errorOf([] { readVector(Json::parse(R"([1, "big"])"), "/v"); }), "/v/1 | expected a finite number, got the string \"big\"");
  EXPECT_EQ(errorOf([] { readMatrix(Json::parse(R"([[1, "nan"]])"), "/Q"); }), "/Q/0/1 | expected a finite number, got the string \"nan\"");
  EXPECT_EQ(errorOf([] { readNumber(Json(std::numeric_limits<double>::infinity()), "/a"); }), "/a | expected a finite number, got inf");
  EXPECT_EQ(errorOf([] { readMatrix(Json::parse("[[1, null]]"), "/Q"); }), "/Q/0/1 | expected a number, got null");
}

TEST(JsonSchema, MatrixShapeMessagesShowFreeDimensions) {
  EXPECT_EQ(errorOf([] { readMatrix(Json::parse("[[1], [2], [3]]"), "/B", 2, -1); }),
            "/B | expected 2 rows (any number of columns), got 3x1");
  EXPECT_EQ(errorOf([] { readMatrix(Json::parse("[[1, 2, 3]]"), "/C", -1, 2); }),
            "/C | expected 2 columns (any number of rows), got 1x3");
  EXPECT_EQ(errorOf([] { readMatrix(Json::parse("[]"), "/A"); }), "/A | expected a matrix (array of rows), got an empty array");
  EXPECT_EQ(errorOf([] { readMatrix(Json::parse("[[1, 2], 3]"), "/A"); }),
            "/A/1 | expected a row of 2 numbers like row 0 (all rows the same length), got integer");
}

TEST(JsonSchema, ConfigErrorsMoveUnderAPrefix) {
  const ConfigError e("/A/0", "expected a number, got null");
  EXPECT_EQ(e.message(), "expected a number, got null");
  const ConfigError moved = e.under("/system/model/options");
  EXPECT_EQ(moved.pointer(), "/system/model/options/A/0");
  EXPECT_STREQ(moved.what(), "/system/model/options/A/0: expected a number, got null");
  const ConfigError root("", "expected object, got array");
  EXPECT_EQ(root.message(), "expected object, got array");
  EXPECT_EQ(root.under("/m/options").pointer(), "/m/options");
}

TEST(JsonSchema, ParseErrorsNameTheSourceLineAndColumn) {
  auto message = [](const std::string& text) {
    try {
      parseText(text, "h.json");
    } catch (const pcmpc::Error& e) {
      return std::string(e.what());
    }
    return std::string("<parsed>");
  };
  EXPECT_EQ(message("{\n  \"a\": [1,\n    1e400]\n}"),
            "h.json:3:5: the number 1e400 is out of range (a double holds magnitudes up to about 1.8e308)");
  EXPECT_EQ(message("{\"x\": -2e999}"), "h.json:1:7: the number -2e999 is out of range (a double holds magnitudes up to about 1.8e308)");
  const std::string syntax = message("{\n  \"a\": [1,\n  }");
  EXPECT_EQ(syntax.rfind("h.json:3:3: not valid JSON: syntax error", 0), 0u) << syntax;
  EXPECT_EQ(message("{\"a\": NaN}").rfind("h.json:1:7: not valid JSON:", 0), 0u) << message("{\"a\": NaN}");
  EXPECT_EQ(message("").rfind("h.json:1:1: not valid JSON:", 0), 0u) << message("");
  EXPECT_EQ(message("{\"a\": 1e300}"), "<parsed>");
}

TEST(JsonSchema, ReadFileNamesTheFile) {
  try {
    readFile("/nonexistent/h.json");
    FAIL();
  } catch (const pcmpc::Error& e) {
    EXPECT_STREQ(e.what(), "cannot open '/nonexistent/h.json' for reading");
  }
}
