// Error types shared by every aerograsp library.
//
// Library code never exits or aborts on bad input. It throws `Error` with a message that names
// the file, field or frame and what is wrong; the command line catches it at the top, prints the
// message and returns exit code 1. `CancelledError` signals a user cancel (Ctrl-C, the studio's
// Cancel button) and is reported as such, never as a failure of the input.
#pragma once

#include <stdexcept>
#include <string>

namespace aerograsp {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

class CancelledError : public Error {
 public:
  CancelledError() : Error("cancelled by the user") {}
};

}  // namespace aerograsp
