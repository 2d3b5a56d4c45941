#pragma once
// Disturbance sequences of a closed-loop run.
#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "sets/polytope.hpp"

namespace pcmpc::sim {

/// How a run's disturbance w_k is drawn (hierarchy file: /simulation/disturbance).
struct DisturbanceSpec {
  enum class Kind {
    Uniform,   ///< uniform in the bounding box of W
    Vertices,  ///< a random vertex of W's bounding box per step
    Zero,
    File,      ///< CSV, one row per step, one column per state (a header line is skipped)
  };
  Kind kind = Kind::Uniform;
  std::uint64_t seed = 0;  ///< same seed, same sequence, for every controller
  std::string file;        ///< Kind::File: the path (relative paths against the run's base folder)
};

/// "uniform", "vertices", "zero", "file".
const char* toString(DisturbanceSpec::Kind k);

/// The disturbance sequence (n x steps) of `spec` for the disturbance set W. Throws pcmpc::Error
/// naming the file and line of a bad CSV file (/simulation/disturbance/file when it cannot be opened).
Eigen::MatrixXd makeDisturbance(const DisturbanceSpec& spec, const sets::Polytope& W, int steps,
                                const std::string& baseDirectory);

}  // namespace pcmpc::sim
