#pragma once
// Shape checks with messages that name the argument and both shapes.
#include <Eigen/Core>
#include <sstream>
#include <string>

#include "util/error.hpp"

namespace pcmpc {

inline std::string shapeString(Eigen::Index rows, Eigen::Index cols) {
  std::ostringstream os;
  os << rows << "x" << cols;
  return os.str();
}

template <class M>
void requireShape(const M& m, Eigen::Index rows, Eigen::Index cols, const std::string& what) {
  if (m.rows() != rows || m.cols() != cols) {
    throw ShapeError(what + ": expected a " + shapeString(rows, cols) + " matrix, got " +
                     shapeString(m.rows(), m.cols()));
  }
}

template <class V>
void requireSize(const V& v, Eigen::Index size, const std::string& what) {
  if (v.size() != size) {
    throw ShapeError(what + ": expected a vector of size " + std::to_string(size) + ", got size " +
                     std::to_string(v.size()));
  }
}

// The same for a literal name: no string is built unless the check fails (hot paths).
template <class M>
void requireShape(const M& m, Eigen::Index rows, Eigen::Index cols, const char* what) {
  if (m.rows() != rows || m.cols() != cols) requireShape(m, rows, cols, std::string(what));
}
template <class V>
void requireSize(const V& v, Eigen::Index size, const char* what) {
  if (v.size() != size) requireSize(v, size, std::string(what));
}

/// `v` if it has `size` entries, else ConfigError at `pointer` ("expected a vector of size n, got
/// size m"): for inputs whose place is known (a JSON pointer, relative to a plugin's options).
Eigen::VectorXd sizedAt(Eigen::VectorXd v, const std::string& pointer, Eigen::Index size);
/// `M` if it is rows x cols (a negative count: any), else ConfigError at `pointer` naming both shapes.
Eigen::MatrixXd shapedAt(Eigen::MatrixXd M, const std::string& pointer, Eigen::Index rows, Eigen::Index cols);

}  // namespace pcmpc
