// Unit: framework/config/json -- typed reads and the schema validator, errors with JSON pointers.
#include <gtest/gtest.h>

#include "config/json.hpp"

using namespace pcmpc::config;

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
  EXPECT_TRUE(std::isinf(readVector(Json::parse(R"([1, "inf"])"), "/v")(1)));
  EXPECT_THROW(readVector(Json::parse(R"([1, "big"])"), "/v"), ConfigError);
  EXPECT_EQ(ptr("/a", "b/c"), "/a/b~1c");
}
