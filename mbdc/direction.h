#pragma once
// Direction of the reference for direction-dependent gains (controllers.md §2, §5):
// "open" gains while the reference rises or dwells, "close" gains while it falls. The closed
// period after the fall (the landing and the valve held shut) keeps the close gains; the open
// gains take over at the start of the rise.

#include "core/lift_profile.h"

namespace digihyd {

inline bool ReferenceFalling(ProfilePhase phase) {
  // kClosed = 0b00 and kClosing = 0b11 are the phases whose two bits are equal: one
  // expression, no branch (GCC branches on the two compares; the controllers' step calls this
  // every period).
  static_assert(static_cast<int>(ProfilePhase::kClosed) == 0 &&
                static_cast<int>(ProfilePhase::kOpening) == 1 &&
                static_cast<int>(ProfilePhase::kDwell) == 2 &&
                static_cast<int>(ProfilePhase::kClosing) == 3);
  const unsigned bits = static_cast<unsigned>(phase);
  return ((bits ^ (bits >> 1)) & 1u) == 0;
}

}  // namespace digihyd
