#pragma once
// Test helpers for bad-input checks: the message of the error a call throws.

#include <string>

#include <gtest/gtest.h>

#include "core/config.h"

namespace digihyd::test_support {

// Runs `f` and returns the message of the Error it throws; fails the test if nothing is thrown.
template <typename Error = InputError, typename F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected an exception";
  return "";
}

inline bool Contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

}  // namespace digihyd::test_support
