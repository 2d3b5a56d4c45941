#include "util/error.hpp"

namespace pcmpc {

std::string ptr(const std::string& parent, const std::string& key) {
  std::string k;
  for (char c : key) {
    if (c == '~')
      k += "~0";
    else if (c == '/')
      k += "~1";
    else
      k += c;
  }
  return parent + "/" + k;
}

std::string ptr(const std::string& parent, size_t index) { return parent + "/" + std::to_string(index); }

}  // namespace pcmpc
