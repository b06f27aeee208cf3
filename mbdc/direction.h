#pragma once
// Direction of the reference for direction-dependent gains (controllers.md §2, §5):
// "open" gains while the reference rises or dwells, "close" gains while it falls. The closed
// period after the fall (the landing and the valve held shut) keeps the close gains; the open
// gains take over at the start of the rise.

#include "core/lift_profile.h"

namespace digihyd {

inline bool ReferenceFalling(ProfilePhase phase) {
  return phase == ProfilePhase::kClosing || phase == ProfilePhase::kClosed;
}

}  // namespace digihyd
