#include "util/shape.hpp"

namespace pcmpc {

Eigen::VectorXd sizedAt(Eigen::VectorXd v, const std::string& pointer, Eigen::Index size) {
  if (v.size() != size)
    throw ConfigError(pointer, "expected a vector of size " + std::to_string(size) + ", got size " + std::to_string(v.size()));
  return v;
}

Eigen::MatrixXd shapedAt(Eigen::MatrixXd M, const std::string& pointer, Eigen::Index rows, Eigen::Index cols) {
  if ((rows >= 0 && M.rows() != rows) || (cols >= 0 && M.cols() != cols)) {
    // a free dimension is shown as the one given: "expected a 2x1 matrix (2 rows, any number of columns)"
    std::string what = "expected a " + shapeString(rows >= 0 ? rows : M.rows(), cols >= 0 ? cols : M.cols()) + " matrix";
    if (rows < 0) what += " (" + std::to_string(cols) + " columns, any number of rows)";
    if (cols < 0) what += " (" + std::to_string(rows) + " rows, any number of columns)";
    throw ConfigError(pointer, what + ", got " + shapeString(M.rows(), M.cols()));
  }
  return M;
}

}  // namespace pcmpc
