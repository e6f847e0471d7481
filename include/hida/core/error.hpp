// Errors that reach a person: one exception type with a message that names the file, key or
// value at fault, and a printf-style formatter to build such messages.
#pragma once

#include <stdexcept>
#include <string>

namespace hida {

struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// printf into a std::string.
std::string strprintf(const char* fmt, ...) __attribute__((format(printf, 1, 2)));

// Throws hida::Error with a printf-formatted message.
[[noreturn]] void fail(const char* fmt, ...) __attribute__((format(printf, 1, 2)));

}  // namespace hida
