#include "sim/disturbance.hpp"

#include <cmath>
#include <cstdint>
#include <fstream>
#include <random>
#include <sstream>
#include <vector>

#include "util/error.hpp"

namespace pcmpc::sim {

using Eigen::Index;
using Eigen::MatrixXd;

const char* toString(DisturbanceSpec::Kind k) {
  switch (k) {
    case DisturbanceSpec::Kind::Uniform: return "uniform";
    case DisturbanceSpec::Kind::Vertices: return "vertices";
    case DisturbanceSpec::Kind::Zero: return "zero";
    case DisturbanceSpec::Kind::File: return "file";
  }
  return "?";
}

MatrixXd makeDisturbance(const DisturbanceSpec& spec, const sets::Polytope& W, int steps, const std::string& baseDirectory) {
  const auto bb = W.boundingBox();
  const Index n = W.dim();
  MatrixXd w = MatrixXd::Zero(n, steps);
  std::mt19937_64 rng(spec.seed);
  std::uniform_real_distribution<double> ud(0.0, 1.0);
  if (spec.kind == DisturbanceSpec::Kind::Zero) return w;
  if (spec.kind == DisturbanceSpec::Kind::Uniform || spec.kind == DisturbanceSpec::Kind::Vertices) {
    for (int k = 0; k < steps; ++k)
      for (Index i = 0; i < n; ++i) {
        const double t = spec.kind == DisturbanceSpec::Kind::Uniform ? ud(rng) : (ud(rng) < 0.5 ? 0.0 : 1.0);
        w(i, k) = bb.first(i) + t * (bb.second(i) - bb.first(i));
      }
    return w;
  }
  {  // DisturbanceSpec::Kind::File
    std::string path = spec.file;
    if (!path.empty() && path[0] != '/' && !baseDirectory.empty()) path = baseDirectory + "/" + path;
    std::ifstream in(path);
    if (!in) throw Error("/simulation/disturbance/file: cannot open '" + path + "'");
    std::string line;
    int k = 0, lineNo = 0;
    while (k < steps && std::getline(in, line)) {
      ++lineNo;
      if (line.empty() || line[0] == '#') continue;
      std::stringstream ss(line);
      std::string cell;
      std::vector<double> vals;
      while (std::getline(ss, cell, ',')) {
        try {
          vals.push_back(std::stod(cell));
        } catch (const std::out_of_range&) {
          throw Error(path + ":" + std::to_string(lineNo) + ": '" + cell + "' is out of range for a double");
        } catch (const std::exception&) {
          if (k == 0 && vals.empty()) break;  // a header line
          throw Error(path + ":" + std::to_string(lineNo) + ": '" + cell + "' is not a number");
        }
        if (!std::isfinite(vals.back()))
          throw Error(path + ":" + std::to_string(lineNo) + ": '" + cell + "' is not a finite number");
      }
      if (vals.empty()) continue;
      if (static_cast<Index>(vals.size()) != n)
        throw Error(path + ":" + std::to_string(lineNo) + ": expected " + std::to_string(n) + " columns (one per state), got " +
                    std::to_string(vals.size()));
      for (Index i = 0; i < n; ++i) w(i, k) = vals[static_cast<size_t>(i)];
      ++k;
    }
    if (k < steps)
      throw Error(path + ": holds " + std::to_string(k) + " disturbance rows, the run needs " + std::to_string(steps));
    return w;
  }
}

}  // namespace pcmpc::sim
