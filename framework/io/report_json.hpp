#pragma once
// JSON of what a design reports (design/report.hpp): the "sets" of sets.json, one object per
// controller (keys in docs/json-reference.md, "sets.json").
#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "design/report.hpp"
#include "tube/tube_designer.hpp"

namespace pcmpc::io {

/// [[row 0], [row 1], ...]
nlohmann::json toJson(const Eigen::MatrixXd& M);
/// A tube's report: the designer's entries, "model_error", "certificate", "designed_for", "same_as".
nlohmann::json toJson(const tube::Tube& t);
nlohmann::json toJson(const design::Box& b);
nlohmann::json toJson(const design::LevelReport& r);
nlohmann::json toJson(const design::ControllerReport& r);

}  // namespace pcmpc::io
