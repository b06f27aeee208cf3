#pragma once
// Flow-state table of one control edge (valve-banks.md §2).
//
//   K_sum(c) = sum_i [bit i of c] * K_open_i + (1 - [bit i of c]) * K_closed_i,  c = 0 .. 2^N-1
//
// K_open_i / K_closed_i are what valve i passes when commanded open / closed: (K, 0) healthy,
// (0, 0) stuck closed, (K, K) stuck open, (factor*K, 0) degraded (ValveBank fills them).
// Every valve on an edge sees the same dp, so the order of flows is the order of K_sum
// whatever the pressures: the sorted entries are the distinct flow states of the edge.
//
// Merging: codes sorted by K_sum form one state while they lie within
// merge_tolerance * K_full of the group's smallest K_sum (K_full = largest K_sum). The state
// keeps the code with the fewest commanded-open valves (less switching and wear), then the
// lowest code; its K_sum is that code's own K_sum.
// Resolution: the largest gap between neighbouring states divided by K_full (1/(2^N-1) for a
// binary bank); 1 when there is only one state.
//
// Fixed capacity: Rebuild() never allocates, so a controller can rebuild at run time after a
// fault.

#include <array>
#include <cstdint>
#include <span>

#include "valvebank/coding.h"

namespace digihyd {

// Default relative merge tolerance (of full flow).
inline constexpr double kDefaultMergeTolerance = 1e-6;

// Number of valves that change state between two codes.
inline int SwitchesBetween(std::uint32_t code_a, std::uint32_t code_b) {
  std::uint32_t d = code_a ^ code_b;
  int n = 0;
  for (; d != 0; d &= d - 1) ++n;
  return n;
}

struct FlowState {
  double k_sum = 0.0;      // [m^3/s/sqrt(Pa)]
  std::uint32_t code = 0;  // representative code (fewest open valves, then lowest)
  int open_valves = 0;     // commanded-open valves of `code`
  int merged_codes = 1;    // how many codes share this state
};

class FlowStateTable {
 public:
  FlowStateTable() = default;  // no valves: one state, code 0, K_sum 0
  // Healthy valves with flow coefficients k_i (1 .. 8 of them, each >= 0).
  explicit FlowStateTable(std::span<const double> k_i,
                          double merge_tolerance = kDefaultMergeTolerance);

  // Rebuilds in place, no allocation. k_open and k_closed have the same length N in 1..8,
  // entries >= 0, merge_tolerance >= 0; throws std::invalid_argument otherwise.
  void Rebuild(std::span<const double> k_open, std::span<const double> k_closed,
               double merge_tolerance = kDefaultMergeTolerance);
  void Rebuild(std::span<const double> k_i, double merge_tolerance = kDefaultMergeTolerance);

  int valve_count() const { return valve_count_; }
  int code_count() const { return 1 << valve_count_; }
  double merge_tolerance() const { return merge_tolerance_; }

  // K_sum of any code 0 .. 2^N-1 (not merged). Throws std::out_of_range for a bad code.
  double KSum(std::uint32_t code) const;
  // Sorted ascending by K_sum, merged: distinct_state_count() entries.
  std::span<const FlowState> entries() const {
    return {entries_.data(), static_cast<std::size_t>(entry_count_)};
  }
  int distinct_state_count() const { return entry_count_; }
  // Index into entries() of the state that `code` belongs to.
  int EntryIndexOfCode(std::uint32_t code) const;

  double min_k() const { return entries_[0].k_sum; }
  double full_k() const { return entries_[entry_count_ - 1].k_sum; }
  double resolution() const { return resolution_; }

  // Index of the entry whose K_sum is nearest to k_target (binary search, O(log n)); on a tie
  // the lower one. Targets outside the range give the first or last entry.
  int NearestIndex(double k_target) const;
  // Index of the largest entry with K_sum <= k_target (0 if none), and of the smallest with
  // K_sum >= k_target (last if none): the two candidates that bracket a target.
  int FloorIndex(double k_target) const;
  int CeilIndex(double k_target) const;

 private:
  int valve_count_ = 0;
  int entry_count_ = 1;
  double merge_tolerance_ = kDefaultMergeTolerance;
  double resolution_ = 1.0;
  std::array<double, kMaxBankCodes> k_of_code_{};
  std::array<std::uint8_t, kMaxBankCodes> entry_of_code_{};
  std::array<FlowState, kMaxBankCodes> entries_{};
  std::array<std::uint16_t, kMaxBankCodes> scratch_{};  // sort buffer
};

}  // namespace digihyd
