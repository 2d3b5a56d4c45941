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

}  // namespace pcmpc
