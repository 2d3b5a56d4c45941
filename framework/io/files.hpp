#pragma once
// Output folders and atomic writes of result files.
#include <string>

namespace pcmpc::io {

/// Creates `dir` (and its parents) and checks that a file can be written in it; throws
/// pcmpc::Error naming the folder otherwise.
void ensureOutputDirectory(const std::string& dir);

/// Writes `text` to `path` atomically (a temporary file, then a rename); throws pcmpc::Error naming
/// the path on failure.
void writeFileAtomic(const std::string& path, const std::string& text);

}  // namespace pcmpc::io
