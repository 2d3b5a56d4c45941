#pragma once
// Plugin options, declared once (the plugin SDK). A plugin lists each option with its key, type,
// default, bounds and description, and the member of its options struct that receives it:
//
//   struct Options { double epsilon; int maxTerms; };
//   const pcmpc::plugin::OptionList<Options> kOptions = pcmpc::plugin::OptionList<Options>()
//       .number("epsilon", &Options::epsilon, 1e-3, "accuracy of the approximation", pcmpc::plugin::above(0))
//       .integer("max_terms", &Options::maxTerms, 5000, "cap on the terms", pcmpc::plugin::atLeast(1));
//
// From that one declaration come the JSON Schema the registry validates the options with (and fills
// the defaults from), the typed struct the plugin is created from (`read`), `pcmpc plugins` and the
// option tables of docs/plugin-options.md (`pcmpc plugins --markdown`). The registration macros of
// plugin/plugin_api.hpp (PCMPC_QP_SOLVER_PLUGIN, ...) take the list.
#include <Eigen/Core>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "json/json.hpp"
#include "plugin/box_option.hpp"

namespace pcmpc::plugin {

/// Bounds of a numeric option (JSON Schema "minimum", "maximum", "exclusiveMinimum").
struct Bounds {
  std::optional<double> minimum, maximum, exclusiveMinimum;
};
inline Bounds atLeast(double m) { return {m, std::nullopt, std::nullopt}; }
inline Bounds above(double m) { return {std::nullopt, std::nullopt, m}; }
inline Bounds between(double lo, double hi) { return {lo, hi, std::nullopt}; }


template <class T>
class OptionList {
 public:
  OptionList() { rebuild(); }

  OptionList& number(const std::string& key, double T::*field, double def, const std::string& description, Bounds b = {}) {
    nlohmann::json s = {{"type", "number"}, {"default", def}, {"description", description}};
    bounds(s, b);
    return add(key, s, false, [key, field](const nlohmann::json& o, T& t) { t.*field = json::readNumber(o.at(key), "/" + key); });
  }
  OptionList& integer(const std::string& key, int T::*field, int def, const std::string& description, Bounds b = {}) {
    nlohmann::json s = {{"type", "integer"}, {"default", def}, {"description", description}};
    bounds(s, b);
    return add(key, s, false, [key, field](const nlohmann::json& o, T& t) { t.*field = o.at(key).get<int>(); });
  }
  OptionList& integer(const std::string& key, long T::*field, long def, const std::string& description, Bounds b = {}) {
    nlohmann::json s = {{"type", "integer"}, {"default", def}, {"description", description}};
    bounds(s, b);
    return add(key, s, false, [key, field](const nlohmann::json& o, T& t) { t.*field = o.at(key).get<long>(); });
  }
  OptionList& flag(const std::string& key, bool T::*field, bool def, const std::string& description) {
    return add(key, {{"type", "boolean"}, {"default", def}, {"description", description}}, false,
               [key, field](const nlohmann::json& o, T& t) { t.*field = o.at(key).get<bool>(); });
  }
  /// One of the names in `values` (a JSON Schema enum); the field receives the value paired with it.
  template <class V>
  OptionList& choice(const std::string& key, V T::*field, const std::vector<std::pair<std::string, V>>& values, const std::string& def,
                     const std::string& description) {
    std::vector<std::string> names;
    for (const auto& v : values) names.push_back(v.first);
    return add(key, {{"enum", names}, {"default", def}, {"description", description}}, false,
               [key, field, values](const nlohmann::json& o, T& t) {
                 const std::string name = o.at(key).get<std::string>();
                 for (const auto& v : values)
                   if (v.first == name) t.*field = v.second;
               });
  }
  /// An array of finite numbers; its size depends on the model, so the plugin checks it
  /// (pcmpc::sizedAt(v, "/key", n), util/shape.hpp). Absent: nullopt (a required one cannot be absent).
  OptionList& vector(const std::string& key, std::optional<Eigen::VectorXd> T::*field, const std::string& description,
                     bool required = false) {
    return add(key, {{"type", "array"}, {"description", description}}, required, [key, field](const nlohmann::json& o, T& t) {
      if (o.contains(key)) t.*field = json::readVector(o.at(key), "/" + key);
    });
  }
  /// An array of rows of finite numbers (shape checked by the plugin: pcmpc::shapedAt).
  OptionList& matrix(const std::string& key, std::optional<Eigen::MatrixXd> T::*field, const std::string& description,
                     bool required = false) {
    return add(key, {{"type", "array"}, {"description", description}}, required, [key, field](const nlohmann::json& o, T& t) {
      if (o.contains(key)) t.*field = json::readMatrix(o.at(key), "/" + key);
    });
  }
  /// A box {"lower": [...], "upper": [...]} of finite numbers.
  OptionList& box(const std::string& key, std::optional<BoxOption> T::*field, const std::string& description) {
    const nlohmann::json s = {{"type", "object"},
                              {"additionalProperties", false},
                              {"required", {"lower", "upper"}},
                              {"properties", {{"lower", {{"type", "array"}}}, {"upper", {{"type", "array"}}}}},
                              {"description", description}};
    return add(key, s, false, [key, field](const nlohmann::json& o, T& t) {
      if (!o.contains(key)) return;
      const nlohmann::json& b = o.at(key);
      t.*field = BoxOption{json::readVector(b.at("lower"), "/" + key + "/lower"), json::readVector(b.at("upper"), "/" + key + "/upper")};
    });
  }

  /// The JSON Schema of the options (closed object: unknown keys are errors).
  const char* schema() const { return schemaText_.c_str(); }
  const nlohmann::json& schemaJson() const { return schema_; }

  /// The typed options from an options object that was validated against schema() with the
  /// defaults filled in (what a plugin's factory receives). Errors name pointers relative to the
  /// options ("/A/1/0"); the registry puts them under the options' place in the file.
  T read(const nlohmann::json& options) const {
    T t{};
    for (const auto& r : readers_) r(options, t);
    return t;
  }
  /// The options with every default, for C++ users who make the plugin's class directly.
  T defaults() const { return read(json::applyDefaults(nlohmann::json::object(), schema_)); }

 private:
  static void bounds(nlohmann::json& s, const Bounds& b) {
    if (b.minimum) s["minimum"] = *b.minimum;
    if (b.maximum) s["maximum"] = *b.maximum;
    if (b.exclusiveMinimum) s["exclusiveMinimum"] = *b.exclusiveMinimum;
  }
  OptionList& add(const std::string& key, const nlohmann::json& s, bool required, std::function<void(const nlohmann::json&, T&)> r) {
    schema_["properties"][key] = s;
    if (required) schema_["required"].push_back(key);
    readers_.push_back(std::move(r));
    rebuild();
    return *this;
  }
  void rebuild() {
    if (!schema_.contains("type")) schema_ = {{"type", "object"}, {"additionalProperties", false}, {"properties", nlohmann::json::object()}};
    schemaText_ = schema_.dump();
  }

  nlohmann::json schema_;
  std::string schemaText_;
  std::vector<std::function<void(const nlohmann::json&, T&)>> readers_;
};

}  // namespace pcmpc::plugin
