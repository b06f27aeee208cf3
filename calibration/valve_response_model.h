#pragma once
// The on/off valve switching dynamics of valvebank/on_off_valve.h, replayed from a recorded
// command history and templated on the scalar so that the four times can be Ceres Jets:
//
//   an edge at t_e takes effect at t_e + delay (of its direction); from then on x moves from its
//   current value toward the commanded end at a full stroke per transition time (linear), or
//   along the 3-4-5 polynomial over the remaining stroke (smooth); until then the motion in
//   force continues; an edge withdrawn before its delay elapsed is cancelled.
//
// Branches are taken on the value part (plant/scalar.h), so x(t) is piecewise smooth in the
// times and Jets follow the branch of the double they extend. The replay allocates nothing.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "plant/scalar.h"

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

// The four switching times of one valve [s]; T = double or ceres::Jet.
template <typename T>
struct ValveTimes {
  T delay_on;
  T transition_on;
  T delay_off;
  T transition_off;
};

// Replays one valve's edges forward in time. Start() puts the valve at rest at x = 0 or 1
// (the command before the first edge given); At(t) must be called with non-decreasing t.
template <typename T>
class ValveResponseReplay {
 public:
  void Start(const CommandEdge* edges, std::size_t count, bool initially_open,
             const ValveTimes<T>& times, bool smooth_ramp) {
    edges_ = edges;
    count_ = count;
    next_ = 0;
    times_ = times;
    smooth_ = smooth_ramp;
    commanded_open_ = initially_open;
    motion_open_ = initially_open;
    motion_t0_ = T(0.0);
    motion_x0_ = T(initially_open ? 1.0 : 0.0);
    pending_ = false;
    pending_t_ = T(0.0);
  }

  // Opening fraction at time t (t >= every earlier call).
  T At(double t) {
    while (next_ < count_ && edges_[next_].time_s <= t) {
      Command(edges_[next_].open, edges_[next_].time_s);
      ++next_;
    }
    if (pending_ && internal::Value(pending_t_) <= t) {
      const T x_p = Motion(motion_open_, motion_t0_, motion_x0_, pending_t_);
      return Motion(commanded_open_, pending_t_, x_p, T(t));
    }
    return Motion(motion_open_, motion_t0_, motion_x0_, T(t));
  }

 private:
  void Command(bool open, double t) {
    if (open == commanded_open_) return;
    if (pending_ && internal::Value(pending_t_) <= t) {
      motion_x0_ = Motion(motion_open_, motion_t0_, motion_x0_, pending_t_);
      motion_open_ = commanded_open_;
      motion_t0_ = pending_t_;
      pending_ = false;
    }
    commanded_open_ = open;
    if (pending_) {
      pending_ = false;  // withdrawn before its delay elapsed: cancelled
    } else {
      pending_ = true;
      pending_t_ = T(t) + (open ? times_.delay_on : times_.delay_off);
    }
  }

  // x(t) of the motion from (t0, x0) toward the open (1) or closed (0) end.
  T Motion(bool toward_open, const T& t0, const T& x0, const T& t) const {
    const double target = toward_open ? 1.0 : 0.0;
    const double stroke_value = target - internal::Value(x0);
    if (stroke_value == 0.0 || internal::Value(t) < internal::Value(t0)) return x0;
    const T& transition = toward_open ? times_.transition_on : times_.transition_off;
    const T stroke = target - x0;
    const T duration = transition * (stroke_value > 0.0 ? stroke : T(-stroke));
    if (internal::Value(duration) <= 0.0) return T(target);
    const T tau = (t - t0) / duration;
    if (internal::Value(tau) >= 1.0) return T(target);
    if (!smooth_) return x0 + stroke * tau;
    const T tau2 = tau * tau;
    return x0 + stroke * (tau2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau)));
  }

  const CommandEdge* edges_ = nullptr;
  std::size_t count_ = 0;
  std::size_t next_ = 0;
  ValveTimes<T> times_{};
  bool smooth_ = false;
  bool commanded_open_ = false;
  bool motion_open_ = false;
  T motion_t0_{};
  T motion_x0_{};
  bool pending_ = false;
  T pending_t_{};
};

}  // namespace digihyd
