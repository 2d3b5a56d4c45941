#include "json/json.hpp"

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "util/shape.hpp"

namespace pcmpc::json {

namespace {
std::string typeName(const Json& v) {
  if (v.is_number_integer() || v.is_number_unsigned()) return "integer";
  if (v.is_number()) return "number";
  return v.type_name();
}

bool hasType(const Json& v, const std::string& t) {
  if (t == "object") return v.is_object();
  if (t == "array") return v.is_array();
  if (t == "string") return v.is_string();
  if (t == "boolean") return v.is_boolean();
  if (t == "null") return v.is_null();
  if (t == "number") return v.is_number();
  // a float counts when it is a whole number small enough to be exact (1e300 is no integer option)
  if (t == "integer")
    return v.is_number_integer() || v.is_number_unsigned() ||
           (v.is_number_float() && std::floor(v.get<double>()) == v.get<double>() && std::abs(v.get<double>()) <= 9007199254740992.0);
  return false;
}
}  // namespace

void validate(const Json& value, const Json& schema, const std::string& pointer) {
  if (!schema.is_object()) return;
  if (schema.contains("type")) {
    const Json& t = schema["type"];
    bool ok = false;
    std::string expected;
    if (t.is_string()) {
      ok = hasType(value, t.get<std::string>());
      expected = t.get<std::string>();
    } else {
      for (const auto& ti : t) {
        ok = ok || hasType(value, ti.get<std::string>());
        expected += (expected.empty() ? "" : " or ") + ti.get<std::string>();
      }
    }
    if (!ok) throw ConfigError(pointer, "expected " + expected + ", got " + typeName(value));
  }
  if (schema.contains("enum")) {
    bool found = false;
    for (const auto& e : schema["enum"]) found = found || e == value;
    if (!found) throw ConfigError(pointer, "expected one of " + schema["enum"].dump() + ", got " + value.dump());
  }
  if (value.is_number()) {
    const double x = value.get<double>();
    // an integer option without its own bounds is read as an int: larger values would overflow
    if (schema.value("type", Json()) == "integer") {
      if (!schema.contains("maximum") && x > std::numeric_limits<int>::max())
        throw ConfigError(pointer, "must be <= " + std::to_string(std::numeric_limits<int>::max()) + ", got " + value.dump());
      if (!schema.contains("minimum") && x < std::numeric_limits<int>::min())
        throw ConfigError(pointer, "must be >= " + std::to_string(std::numeric_limits<int>::min()) + ", got " + value.dump());
    }
    if (schema.contains("minimum") && x < schema["minimum"].get<double>())
      throw ConfigError(pointer, "must be >= " + schema["minimum"].dump() + ", got " + value.dump());
    if (schema.contains("maximum") && x > schema["maximum"].get<double>())
      throw ConfigError(pointer, "must be <= " + schema["maximum"].dump() + ", got " + value.dump());
    if (schema.contains("exclusiveMinimum") && x <= schema["exclusiveMinimum"].get<double>())
      throw ConfigError(pointer, "must be > " + schema["exclusiveMinimum"].dump() + ", got " + value.dump());
  }
  if (value.is_array()) {
    if (schema.contains("minItems") && value.size() < schema["minItems"].get<size_t>())
      throw ConfigError(pointer, "expected at least " + schema["minItems"].dump() + " items, got " + std::to_string(value.size()));
    if (schema.contains("maxItems") && value.size() > schema["maxItems"].get<size_t>())
      throw ConfigError(pointer, "expected at most " + schema["maxItems"].dump() + " items, got " + std::to_string(value.size()));
    if (schema.contains("items"))
      for (size_t i = 0; i < value.size(); ++i) validate(value[i], schema["items"], ptr(pointer, i));
  }
  if (value.is_object()) {
    static const Json kNoProperties = Json::object();
    const auto pit = schema.find("properties");  // by reference, not a copy per object
    const Json& props = pit != schema.end() ? *pit : kNoProperties;
    const bool closed = schema.contains("additionalProperties") && schema["additionalProperties"].is_boolean() &&
                        !schema["additionalProperties"].get<bool>();
    if (schema.contains("required"))
      for (const auto& r : schema["required"])
        if (!value.contains(r.get<std::string>())) {
          std::string unknown;  // a misspelt key is the usual reason: name the keys this object has that are unknown
          if (closed)
            for (auto it = value.begin(); it != value.end(); ++it)
              if (!props.contains(it.key())) unknown += (unknown.empty() ? "" : "', '") + it.key();
          throw ConfigError(ptr(pointer, r.get<std::string>()),
                            unknown.empty() ? std::string("required key is missing")
                                            : "required key is missing (this object has the unknown key(s) '" + unknown + "': misspelt?)");
        }
    for (auto it = value.begin(); it != value.end(); ++it) {
      if (props.contains(it.key())) {
        validate(it.value(), props[it.key()], ptr(pointer, it.key()));
      } else if (closed) {
        std::string known;
        for (auto p = props.begin(); p != props.end(); ++p) known += (known.empty() ? "" : ", ") + p.key();
        throw ConfigError(ptr(pointer, it.key()), "unknown key (known keys: " + known + ")");
      } else if (schema.contains("additionalProperties") && schema["additionalProperties"].is_object()) {
        validate(it.value(), schema["additionalProperties"], ptr(pointer, it.key()));
      }
    }
  }
}

Json applyDefaults(const Json& value, const Json& schema) {
  if (!value.is_object() || !schema.is_object() || !schema.contains("properties")) return value;
  Json out = value;
  for (auto p = schema["properties"].begin(); p != schema["properties"].end(); ++p) {
    if (!out.contains(p.key()) && p.value().contains("default"))
      out[p.key()] = p.value()["default"];
    else if (out.contains(p.key()))
      out[p.key()] = applyDefaults(out[p.key()], p.value());
  }
  return out;
}

double readNumber(const Json& j, const std::string& pointer) {
  if (j.is_string())
    throw ConfigError(pointer, "expected a finite number, got the string \"" + j.get<std::string>() + "\"");
  if (!j.is_number()) throw ConfigError(pointer, "expected a number, got " + typeName(j));
  const double x = j.get<double>();
  if (!std::isfinite(x)) throw ConfigError(pointer, "expected a finite number, got " + std::to_string(x));
  return x;
}

int readInt(const Json& j, const std::string& pointer, int minimum) {
  if (!hasType(j, "integer")) throw ConfigError(pointer, "expected an integer, got " + typeName(j));
  const double x = j.get<double>();
  if (x < minimum || x > 1e9) throw ConfigError(pointer, "expected an integer >= " + std::to_string(minimum) + ", got " + j.dump());
  return static_cast<int>(x);
}

namespace {
Eigen::VectorXd readVectorImpl(const Json& j, const std::string& pointer, bool bounds) {
  if (j.is_number()) return Eigen::VectorXd::Constant(1, readNumber(j, pointer));
  if (!j.is_array()) throw ConfigError(pointer, "expected an array of numbers, got " + typeName(j));
  Eigen::VectorXd v(static_cast<Eigen::Index>(j.size()));
  for (size_t i = 0; i < j.size(); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    if (j[i].is_string()) {
      const std::string s = j[i].get<std::string>();
      const bool inf = s == "inf" || s == "+inf", minf = s == "-inf";
      if (bounds && (inf || minf)) {  // unbounded coordinate of a box
        v(k) = (minf ? -1 : 1) * std::numeric_limits<double>::infinity();
        continue;
      }
      if (bounds) throw ConfigError(ptr(pointer, i), "expected a finite number or \"inf\"/\"-inf\", got \"" + s + "\"");
      if (inf || minf)
        throw ConfigError(ptr(pointer, i), "expected a finite number, got \"" + s + "\" (\"inf\" is accepted in box bounds only)");
    }
    v(k) = readNumber(j[i], ptr(pointer, i));
  }
  return v;
}

}  // namespace

Eigen::VectorXd readVector(const Json& j, const std::string& pointer) { return readVectorImpl(j, pointer, false); }

Eigen::VectorXd readVector(const Json& j, const std::string& pointer, Eigen::Index size) {
  return sizedAt(readVectorImpl(j, pointer, false), pointer, size);
}

Eigen::VectorXd readBoundVector(const Json& j, const std::string& pointer, Eigen::Index size) {
  return sizedAt(readVectorImpl(j, pointer, true), pointer, size);
}

Eigen::MatrixXd readMatrix(const Json& j, const std::string& pointer) {
  if (j.is_number()) return Eigen::MatrixXd::Constant(1, 1, readNumber(j, pointer));
  if (!j.is_array()) throw ConfigError(pointer, "expected a matrix (array of rows), got " + typeName(j));
  if (j.empty()) throw ConfigError(pointer, "expected a matrix (array of rows), got an empty array");
  if (!j[0].is_array()) {  // a flat array is a single row
    Eigen::VectorXd v = readVector(j, pointer);
    return v.transpose();
  }
  const size_t cols = j[0].size();
  Eigen::MatrixXd M(static_cast<Eigen::Index>(j.size()), static_cast<Eigen::Index>(cols));
  for (size_t r = 0; r < j.size(); ++r) {
    if (!j[r].is_array() || j[r].size() != cols)
      throw ConfigError(ptr(pointer, r), "expected a row of " + std::to_string(cols) + " numbers like row 0 (all rows the same length), got " +
                                             (j[r].is_array() ? std::to_string(j[r].size()) + " entries" : typeName(j[r])));
    for (size_t c = 0; c < cols; ++c)
      M(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = readNumber(j[r][c], ptr(ptr(pointer, r), c));
  }
  return M;
}

Eigen::MatrixXd readMatrix(const Json& j, const std::string& pointer, Eigen::Index rows, Eigen::Index cols) {
  return shapedAt(readMatrix(j, pointer), pointer, rows, cols);
}


namespace {
// Records where the parser stopped (a byte offset), for errors whose exception carries no position.
class Locator final : public nlohmann::json_sax<Json> {
 public:
  size_t position = 0;
  std::string token;
  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override { return true; }
  bool key(string_t&) override { return true; }
  bool end_object() override { return true; }
  bool start_array(std::size_t) override { return true; }
  bool end_array() override { return true; }
  bool parse_error(std::size_t pos, const std::string& last, const Json::exception&) override {
    position = pos;
    token = last;
    return false;
  }
};

// "source:LINE:COLUMN" of the character that ends at byte `end` (1-based count of bytes read).
std::string where(const std::string& text, const std::string& source, size_t end) {
  size_t line = 1, column = 0;
  for (size_t i = 0; i + 1 < end && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 0;
    } else {
      ++column;
    }
  }
  return source + ":" + std::to_string(line) + ":" + std::to_string(column + 1);
}

// nlohmann's message without "[json.exception.parse_error.101] parse error at line 1, column 5: ".
std::string bareMessage(const std::string& what) {
  std::string m = what;
  if (m.rfind("[json.exception.", 0) == 0 && m.find("] ") != std::string::npos) m = m.substr(m.find("] ") + 2);
  if (m.rfind("parse error", 0) == 0 && m.find(": ") != std::string::npos) m = m.substr(m.find(": ") + 2);
  return m;
}
}  // namespace

Json parseText(const std::string& text, const std::string& source) {
  try {
    return Json::parse(text);
  } catch (const Json::parse_error& e) {
    throw Error(where(text, source, e.byte) + ": not valid JSON: " + bareMessage(e.what()));
  } catch (const Json::exception& e) {
    // number overflow (e.g. 1e400): the exception has no position, a second pass finds it
    Locator loc;
    Json::sax_parse(text, &loc);
    const size_t start = loc.position >= loc.token.size() ? loc.position - loc.token.size() + 1 : loc.position;
    std::string msg = bareMessage(e.what());
    if (e.id == 406) msg = "the number " + loc.token + " is out of range (a double holds magnitudes up to about 1.8e308)";
    throw Error(where(text, source, start) + ": " + msg);
  }
}

Json readFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error("cannot open '" + path + "' for reading");
  std::stringstream ss;
  ss << in.rdbuf();
  return parseText(ss.str(), path);
}

}  // namespace pcmpc::json
