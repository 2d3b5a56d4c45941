#include "util/shape.hpp"

namespace pcmpc {

Eigen::VectorXd sizedAt(Eigen::VectorXd v, const std::string& pointer, Eigen::Index size) {
  if (v.size() != size)
    throw ConfigError(pointer, "expected a vector of size " + std::to_string(size) + ", got size " + std::to_string(v.size()));
  return v;
}

Eigen::MatrixXd shapedAt(Eigen::MatrixXd M, const std::string& pointer, Eigen::Index rows, Eigen::Index cols) {
  if ((rows >= 0 && M.rows() != rows) || (cols >= 0 && M.cols() != cols)) {
    // one dimension free: "expected 2 rows (any number of columns), got 3x1"
    std::string what;
    if (rows < 0)
      what = "expected " + std::to_string(cols) + " columns (any number of rows)";
    else if (cols < 0)
      what = "expected " + std::to_string(rows) + " rows (any number of columns)";
    else
      what = "expected a " + shapeString(rows, cols) + " matrix";
    throw ConfigError(pointer, what + ", got " + shapeString(M.rows(), M.cols()));
  }
  return M;
}

}  // namespace pcmpc
