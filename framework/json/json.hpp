#pragma once
// JSON helpers (the SDK of plugin options and the config loader): typed reads with errors that name the JSON pointer, and a small JSON-Schema
// subset validator (type, properties, required, additionalProperties, items, minItems, maxItems,
// minimum, maximum, exclusiveMinimum, enum, default) used for plugin options and configs.
#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>

#include "util/error.hpp"
#include "util/shape.hpp"

namespace pcmpc::json {

using Json = nlohmann::json;

/// Validates `value` against `schema`; throws ConfigError naming the first bad key. An "integer"
/// is a whole number (a float only up to 2^53), within [INT_MIN, INT_MAX] unless the schema gives
/// its own "minimum"/"maximum".
void validate(const Json& value, const Json& schema, const std::string& pointer = "");
/// `value` with every missing key that has a schema default filled in (recursively for objects).
Json applyDefaults(const Json& value, const Json& schema);

// Typed reads. Every entry must be a finite number; errors name the pointer of the bad entry.
Eigen::MatrixXd readMatrix(const Json& j, const std::string& pointer);
Eigen::VectorXd readVector(const Json& j, const std::string& pointer);
double readNumber(const Json& j, const std::string& pointer);
int readInt(const Json& j, const std::string& pointer, int minimum);
/// Matrix of a required shape (rows/cols < 0: any).
Eigen::MatrixXd readMatrix(const Json& j, const std::string& pointer, Eigen::Index rows, Eigen::Index cols);
Eigen::VectorXd readVector(const Json& j, const std::string& pointer, Eigen::Index size);
/// A vector of box bounds: like readVector, and "inf"/"+inf"/"-inf" stand for unbounded entries.
Eigen::VectorXd readBoundVector(const Json& j, const std::string& pointer, Eigen::Index size);

/// Parses JSON text; errors (syntax, numbers too large for a double) name `source`, the line and
/// the column.
Json parseText(const std::string& text, const std::string& source);
/// Reads a JSON file; errors name the file, line and column.
Json readFile(const std::string& path);

}  // namespace pcmpc::json
