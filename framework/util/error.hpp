#pragma once
// Errors raised by pcmpc. Every message names what a user can fix.
#include <stdexcept>
#include <string>

namespace pcmpc {

/// Base class of every error pcmpc throws on purpose.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Matrix or vector of the wrong shape; the message names both shapes.
class ShapeError : public Error {
 public:
  using Error::Error;
};

/// A numerical algorithm could not produce a trustworthy answer (not converged, ill-posed).
class NumericalError : public Error {
 public:
  using Error::Error;
};

/// A configuration error at a JSON pointer, e.g. "/levels/1/horizon: expected an integer >= 1".
class ConfigError : public Error {
 public:
  ConfigError(std::string pointer, const std::string& message)
      : Error((pointer.empty() ? std::string("/") : pointer) + ": " + message), pointer_(std::move(pointer)) {}
  const std::string& pointer() const { return pointer_; }
  /// The message without the leading "pointer: ".
  std::string message() const {
    const std::string w = what();
    const size_t k = (pointer_.empty() ? 1 : pointer_.size()) + 2;
    return w.size() >= k ? w.substr(k) : w;
  }
  /// The same error below `prefix`: a plugin reports pointers relative to its options object
  /// ("/A"), the host knows where that object is ("/system/model/options").
  ConfigError under(const std::string& prefix) const { return ConfigError(prefix + pointer_, message()); }

 private:
  std::string pointer_;
};

/// Pointer to a child: ptr("/a", "b") == "/a/b" (escapes '~' and '/').
std::string ptr(const std::string& parent, const std::string& key);
std::string ptr(const std::string& parent, size_t index);

}  // namespace pcmpc
