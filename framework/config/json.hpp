#pragma once
// JSON helpers: typed reads with errors that name the JSON pointer, and a small JSON-Schema
// subset validator (type, properties, required, additionalProperties, items, minItems, maxItems,
// minimum, maximum, exclusiveMinimum, enum, default) used for plugin options and configs.
#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>

#include "util/error.hpp"

namespace pcmpc::config {

using Json = nlohmann::json;

/// A configuration error at a JSON pointer, e.g. "/levels/1/horizon: expected an integer >= 1".
class ConfigError : public Error {
 public:
  ConfigError(std::string pointer, const std::string& message)
      : Error((pointer.empty() ? std::string("/") : pointer) + ": " + message), pointer_(std::move(pointer)) {}
  const std::string& pointer() const { return pointer_; }

 private:
  std::string pointer_;
};

/// Pointer to a child: ptr("/a", "b") == "/a/b" (escapes '~' and '/').
std::string ptr(const std::string& parent, const std::string& key);
std::string ptr(const std::string& parent, size_t index);

/// Validates `value` against `schema`; throws ConfigError naming the first bad key.
void validate(const Json& value, const Json& schema, const std::string& pointer = "");
/// `value` with every missing key that has a schema default filled in (recursively for objects).
Json applyDefaults(const Json& value, const Json& schema);

Eigen::MatrixXd readMatrix(const Json& j, const std::string& pointer);
Eigen::VectorXd readVector(const Json& j, const std::string& pointer);
double readNumber(const Json& j, const std::string& pointer);
int readInt(const Json& j, const std::string& pointer, int minimum);
/// Matrix of a required shape (rows/cols < 0: any).
Eigen::MatrixXd readMatrix(const Json& j, const std::string& pointer, Eigen::Index rows, Eigen::Index cols);
Eigen::VectorXd readVector(const Json& j, const std::string& pointer, Eigen::Index size);

/// Reads a JSON file; parse errors name the file, line and column.
Json readFile(const std::string& path);

}  // namespace pcmpc::config
