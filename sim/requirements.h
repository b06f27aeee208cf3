#pragma once
// The one place where a cycle is judged against the requirements (spec README, metrics.md):
//
//   tracking          max |e| over the event window          <= 0.5 mm
//   seating_velocity  GEV velocity at the seat impact         <  0.5 m/s
//   seated            on its seat between events (metrics.md "Seated between events")
//   opening_duration  2 % -> 98 % of the lift                 <= 15 ms
//   closing_duration  98 % -> 2 %                             <= 15 ms
//
// A duration is judged only where the profile asks for it: where the target's own duration is
// within the limit (at low speed the profile itself is slower than 15 ms, e.g. 33 ms for 80 deg
// CA at 400 rpm, and tracking it is then what the tracking requirement checks). A cycle without
// an event (target never above the event threshold) has nothing to judge but the closed phase;
// a closed phase that was not judged (the first cycle's interval before its event, or an
// interval shorter than the metric's delay) is not applicable. A metric that should exist but
// does not (an event that never seats, a lift that never reaches 98 %) is a miss.
//
// Callers (simulate now; compare, size and envelope) judge whichever cycles they call settled.

#include <array>
#include <string>
#include <string_view>

#include "sim/cycle_metrics.h"

namespace digihyd {

struct Requirements {
  double max_tracking_error_m = 0.5e-3;
  double max_seating_velocity_m_s = 0.5;  // strictly below
  double max_duration_s = 15e-3;
};

enum class Requirement { kTracking, kSeatingVelocity, kSeated, kOpeningDuration, kClosingDuration };
inline constexpr int kRequirementCount = 5;
// snake_case names: tracking, seating_velocity, seated, opening_duration, closing_duration.
std::string_view RequirementName(Requirement r);

enum class Verdict { kMet, kMissed, kNotApplicable };

struct CycleVerdict {
  std::array<Verdict, kRequirementCount> verdicts{};  // indexed by Requirement
  Verdict of(Requirement r) const { return verdicts[static_cast<int>(r)]; }
  // No requirement missed.
  bool met() const;
  // Names of the missed requirements, comma separated in Requirement order ("" if none).
  std::string MissedNames() const;
};

CycleVerdict JudgeCycle(const CycleMetrics& m, const Requirements& req = {});

}  // namespace digihyd
