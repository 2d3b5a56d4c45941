#include "io/files.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <system_error>

#include "util/error.hpp"

namespace pcmpc::io {

void ensureOutputDirectory(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) throw Error("cannot create output folder '" + dir + "': " + ec.message());
  const fs::path probe = fs::path(dir) / ".pcmpc-write-test";
  FILE* f = std::fopen(probe.c_str(), "w");
  if (!f) throw Error("output folder '" + dir + "' is not writable");
  std::fclose(f);
  fs::remove(probe, ec);
}

void writeFileAtomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) throw Error("cannot write '" + tmp + "' (is the output folder writable?)");
    out << text;
    out.flush();
    if (!out) throw Error("writing '" + tmp + "' failed (disk full?)");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw Error("cannot rename '" + tmp + "' to '" + path + "': " + ec.message());
}

}  // namespace pcmpc::io
