#include "cli/table.hpp"

namespace pcmpc::cli {

namespace {
std::string pad(const std::string& s, const Column& c) {
  if (static_cast<int>(s.size()) >= c.width) return s;
  const std::string fill(static_cast<size_t>(c.width) - s.size(), ' ');
  return c.left ? s + fill : fill + s;
}
}  // namespace

void Table::header() const {
  std::string line;
  for (size_t i = 0; i < columns_.size(); ++i) line += (i ? " " : "") + pad(columns_[i].header, columns_[i]);
  std::fprintf(out_, "%s\n", line.c_str());
}

void Table::row(const std::vector<std::string>& cells, const std::string& tail) const {
  std::string line;
  for (size_t i = 0; i < cells.size(); ++i) {
    const Column c = i < columns_.size() ? columns_[i] : Column{};
    line += (i ? " " : "") + pad(cells[i], c);
  }
  std::fprintf(out_, "%s%s\n", line.c_str(), tail.c_str());
}

std::string cell(const char* format, double v) {
  char b[64];
  std::snprintf(b, sizeof b, format, v);
  return b;
}

std::string cell(int v) { return std::to_string(v); }

std::string cellList(const char* format, const std::vector<double>& v) {
  std::string t;
  for (size_t i = 0; i < v.size(); ++i) t += (i ? ", " : "") + cell(format, v[i]);
  return t;
}

}  // namespace pcmpc::cli
