#pragma once
// A user's choice spelled as a name (a command-line flag's value, a Python argument) turned
// into its enumerator, with the one error message every such choice gives:
//
//   "<what> must be a, b or c, got 'x'"
//
// (YAML keys use ConfigNode::Choice, whose message also names the file and line.)

#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>

#include "core/config.h"

namespace digihyd {

// The enumerator named `value` among `choices`; throws InputError naming `what` otherwise.
template <class E>
E NamedChoice(std::string_view what, std::string_view value,
              std::initializer_list<std::pair<std::string_view, E>> choices) {
  std::string list;
  std::size_t i = 0;
  for (const auto& [name, e] : choices) {
    if (name == value) return e;
    if (i > 0) list += i + 1 == choices.size() ? " or " : ", ";
    list += name;
    ++i;
  }
  throw InputError(std::string(what) + " must be " + list + ", got '" + std::string(value) + "'");
}

}  // namespace digihyd
