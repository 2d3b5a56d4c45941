#pragma once
// The one way the commands print a table: columns with a header and a width, cells as text.
#include <cstdio>
#include <string>
#include <vector>

namespace pcmpc::cli {

struct Column {
  std::string header;
  int width = 0;      ///< the cell is padded to this width (0: not padded)
  bool left = false;  ///< left-aligned (names), else right-aligned (numbers)
};

/// Prints rows of cells under a header, one space between columns.
class Table {
 public:
  explicit Table(std::vector<Column> columns, std::FILE* out = stdout) : columns_(std::move(columns)), out_(out) {}
  void header() const;
  /// One row; `tail` is printed right after the last cell (a remark such as "  (failed)").
  void row(const std::vector<std::string>& cells, const std::string& tail = "") const;

 private:
  std::vector<Column> columns_;
  std::FILE* out_;
};

/// One number as printf's `format` (a single conversion, e.g. "%.4g") writes it.
std::string cell(const char* format, double v);
std::string cell(int v);
/// "a, b, c" with each entry as `format`.
std::string cellList(const char* format, const std::vector<double>& v);

}  // namespace pcmpc::cli
