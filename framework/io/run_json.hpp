#pragma once
// A closed-loop run's results as files: summary.json (the typed sim::RunSummary; keys in
// docs/json-reference.md, "summary.json") and trajectory.csv (one row per step).
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "plugin/registry.hpp"
#include "sim/closed_loop.hpp"
#include "sim/summary.hpp"

namespace pcmpc::io {

/// {"median", "p95", "p99", "max", "mean", "count"}
nlohmann::json toJson(const sim::TimeStats& t);
/// The object written as summary.json.
nlohmann::json toJson(const sim::RunSummary& s);

/// summary.json's "plugins": per library {"family", "name", "path", "version", "sha256"}.
nlohmann::json toJson(const std::vector<plugin::LoadedPlugin>& plugins);

/// Writes DIR/<controller>/summary.json and trajectory.csv atomically (io::writeFileAtomic);
/// `levelNames` name the per-level columns (Controller::stats() order); `plugins`: the libraries
/// loaded to build the controllers (plugin::Registry::loaded), summary.json's "plugins".
void writeResults(const std::string& dir, const sim::RunResult& r, const std::vector<std::string>& levelNames,
                  const std::vector<plugin::LoadedPlugin>& plugins = {});

}  // namespace pcmpc::io
