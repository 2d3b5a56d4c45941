#pragma once
// SHA-256 (FIPS 180-4) of bytes and of files: the fingerprint of each plugin library a run loaded
// (summary.json's "plugins"). Written here to need no cryptography library; not for secrets (no
// constant-time guarantees are needed for a checksum of a public file).
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace pcmpc {

/// Incremental SHA-256: update() any number of times, then hex() (once; the object is then spent).
class Sha256 {
 public:
  Sha256();
  void update(const void* data, std::size_t size);
  void update(const std::string& bytes) { update(bytes.data(), bytes.size()); }
  /// The digest as 64 lowercase hex digits.
  std::string hex();

 private:
  void block(const std::uint8_t* p);
  std::array<std::uint32_t, 8> h_;
  std::array<std::uint8_t, 64> buffer_{};
  std::size_t used_ = 0;       ///< bytes in buffer_
  std::uint64_t length_ = 0;   ///< message length in bytes
};

/// The SHA-256 of `bytes`, as 64 lowercase hex digits.
std::string sha256Hex(const std::string& bytes);
/// The SHA-256 of the file's contents; throws pcmpc::Error naming the file when it cannot be read.
std::string sha256File(const std::string& path);

}  // namespace pcmpc
