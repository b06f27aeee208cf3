#include "sim/requirements.h"

#include <cmath>

namespace digihyd {
namespace {

// A limit check on a value that must exist: NaN is a miss.
Verdict AtMost(double value, double limit) {
  return std::isfinite(value) && value <= limit ? Verdict::kMet : Verdict::kMissed;
}

Verdict Duration(double measured_s, double target_s, double limit_s) {
  if (!std::isfinite(target_s) || target_s > limit_s) return Verdict::kNotApplicable;
  return AtMost(measured_s, limit_s);
}

}  // namespace

std::string_view RequirementName(Requirement r) {
  switch (r) {
    case Requirement::kTracking:
      return "tracking";
    case Requirement::kSeatingVelocity:
      return "seating_velocity";
    case Requirement::kSeated:
      return "seated";
    case Requirement::kOpeningDuration:
      return "opening_duration";
    case Requirement::kClosingDuration:
      return "closing_duration";
  }
  return "?";
}

bool CycleVerdict::met() const {
  for (const Verdict v : verdicts) {
    if (v == Verdict::kMissed) return false;
  }
  return true;
}

std::string CycleVerdict::MissedNames() const {
  std::string s;
  for (int i = 0; i < kRequirementCount; ++i) {
    if (verdicts[i] != Verdict::kMissed) continue;
    if (!s.empty()) s += ", ";
    s += RequirementName(static_cast<Requirement>(i));
  }
  return s;
}

CycleVerdict JudgeCycle(const CycleMetrics& m, const Requirements& req) {
  CycleVerdict v;
  auto set = [&v](Requirement r, Verdict x) { v.verdicts[static_cast<int>(r)] = x; };
  // An event: the target rose above the event threshold (the tracking error has a window).
  const bool event = std::isfinite(m.max_abs_tracking_error_m);
  set(Requirement::kTracking, event ? AtMost(m.max_abs_tracking_error_m, req.max_tracking_error_m)
                                    : Verdict::kNotApplicable);
  const double seat = std::abs(m.seating_velocity_m_s);
  set(Requirement::kSeatingVelocity, !event ? Verdict::kNotApplicable
                                     : std::isfinite(seat) && seat < req.max_seating_velocity_m_s
                                         ? Verdict::kMet
                                         : Verdict::kMissed);
  set(Requirement::kSeated, !m.closed_phase.judged    ? Verdict::kNotApplicable
                            : m.closed_phase.seated() ? Verdict::kMet
                                                      : Verdict::kMissed);
  set(Requirement::kOpeningDuration,
      event ? Duration(m.opening_duration_s, m.target_opening_duration_s, req.max_duration_s)
            : Verdict::kNotApplicable);
  set(Requirement::kClosingDuration,
      event ? Duration(m.closing_duration_s, m.target_closing_duration_s, req.max_duration_s)
            : Verdict::kNotApplicable);
  return v;
}

}  // namespace digihyd
