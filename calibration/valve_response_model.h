#pragma once
// The on/off valve switching dynamics of valvebank/on_off_valve.h, replayed from a recorded
// command history with the valve bank's own templated switching law
// (valvebank/valve_switching.h), so that the four times can be Ceres Jets. The replay
// allocates nothing.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "valvebank/valve_switching.h"

namespace digihyd {

// A change of one valve's command, at the first sample that shows the new value.
struct CommandEdge {
  double time_s = 0.0;
  bool open = false;  // command after the edge
};

// Command edges of one valve from a sampled 0/1 command column; *initial = the first command.
// Samples with a NaN time are skipped.
inline std::vector<CommandEdge> ExtractCommandEdges(const std::vector<double>& time_s,
                                                    const std::vector<std::uint8_t>& command,
                                                    bool* initial_open) {
  std::vector<CommandEdge> edges;
  bool current = false;
  bool have_first = false;
  *initial_open = false;
  for (std::size_t k = 0; k < command.size() && k < time_s.size(); ++k) {
    if (std::isnan(time_s[k])) continue;
    const bool c = command[k] != 0;
    if (!have_first) {
      current = c;
      *initial_open = c;
      have_first = true;
    } else if (c != current) {
      edges.push_back({time_s[k], c});
      current = c;
    }
  }
  return edges;
}

// Replays one valve's edges forward in time through the valve's own switching law
// (valvebank/valve_switching.h, which valvebank/on_off_valve.cpp runs with doubles). Start()
// puts the valve at rest at x = 0 or 1 (the command before the first edge given); At(t) must be
// called with non-decreasing t.
template <typename T>
class ValveResponseReplay {
 public:
  void Start(const CommandEdge* edges, std::size_t count, bool initially_open,
             const ValveTimes<T>& times, bool smooth_ramp) {
    edges_ = edges;
    count_ = count;
    next_ = 0;
    law_ = SwitchingLaw<T>{times, smooth_ramp};
    SwitchingRest<T>(initially_open, &state_);
  }

  // Opening fraction at time t (t >= every earlier call).
  T At(double t) {
    while (next_ < count_ && edges_[next_].time_s <= t) {
      SwitchingCommand(edges_[next_].open, edges_[next_].time_s, law_, &state_);
      ++next_;
    }
    return SwitchingOpening(state_, T(t), law_);
  }

 private:
  const CommandEdge* edges_ = nullptr;
  std::size_t count_ = 0;
  std::size_t next_ = 0;
  SwitchingLaw<T> law_{};
  SwitchingState<T> state_{};
};

}  // namespace digihyd
