#include "valvebank/flow_state_table.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <stdexcept>
#include <string>

namespace digihyd {

FlowStateTable::FlowStateTable(std::span<const double> k_i, double merge_tolerance) {
  Rebuild(k_i, merge_tolerance);
}

void FlowStateTable::Rebuild(std::span<const double> k_i, double merge_tolerance) {
  const std::array<double, kMaxBankValves> zeros{};
  if (k_i.size() > zeros.size()) {
    throw std::invalid_argument("flow-state table: at most 8 valves");
  }
  Rebuild(k_i, std::span<const double>(zeros.data(), k_i.size()), merge_tolerance);
}

void FlowStateTable::Rebuild(std::span<const double> k_open, std::span<const double> k_closed,
                             double merge_tolerance) {
  const std::size_t n = k_open.size();
  if (n < 1 || n > static_cast<std::size_t>(kMaxBankValves) || k_closed.size() != n) {
    throw std::invalid_argument(
        "flow-state table: needs 1..8 valves with as many open as closed coefficients");
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(k_open[i]) || k_open[i] < 0.0 || !std::isfinite(k_closed[i]) ||
        k_closed[i] < 0.0) {
      throw std::invalid_argument("flow-state table: flow coefficients must be finite and >= 0");
    }
  }
  if (!std::isfinite(merge_tolerance) || merge_tolerance < 0.0) {
    throw std::invalid_argument("flow-state table: merge tolerance must be finite and >= 0");
  }
  valve_count_ = static_cast<int>(n);
  merge_tolerance_ = merge_tolerance;
  const int codes = 1 << valve_count_;

  // K_sum of every code, summed in valve order.
  for (int c = 0; c < codes; ++c) {
    double k = 0.0;
    for (std::size_t i = 0; i < n; ++i) k += ((c >> i) & 1) ? k_open[i] : k_closed[i];
    k_of_code_[c] = k;
    scratch_[c] = static_cast<std::uint16_t>(c);
  }
  // Sort codes by K_sum, then fewest open valves, then code (std::sort does not allocate).
  const auto less = [this](std::uint16_t a, std::uint16_t b) {
    if (k_of_code_[a] != k_of_code_[b]) return k_of_code_[a] < k_of_code_[b];
    const int pa = std::popcount(static_cast<unsigned>(a));
    const int pb = std::popcount(static_cast<unsigned>(b));
    if (pa != pb) return pa < pb;
    return a < b;
  };
  std::sort(scratch_.begin(), scratch_.begin() + codes, less);

  const double k_full = k_of_code_[scratch_[codes - 1]];
  const double merge_width = merge_tolerance * k_full;
  entry_count_ = 0;
  int g = 0;
  while (g < codes) {
    // Group: codes within merge_width of the group's smallest K_sum.
    const double k_first = k_of_code_[scratch_[g]];
    std::uint16_t best = scratch_[g];
    int j = g + 1;
    while (j < codes && k_of_code_[scratch_[j]] - k_first <= merge_width) {
      const std::uint16_t c = scratch_[j];
      const int pc = std::popcount(static_cast<unsigned>(c));
      const int pb = std::popcount(static_cast<unsigned>(best));
      if (pc < pb || (pc == pb && c < best)) best = c;
      ++j;
    }
    FlowState& e = entries_[entry_count_];
    e.k_sum = k_of_code_[best];
    e.code = best;
    e.open_valves = std::popcount(static_cast<unsigned>(best));
    e.merged_codes = j - g;
    for (int m = g; m < j; ++m)
      entry_of_code_[scratch_[m]] = static_cast<std::uint8_t>(entry_count_);
    ++entry_count_;
    g = j;
  }

  // Resolution: largest gap between neighbouring states relative to full flow.
  if (entry_count_ < 2 || k_full <= 0.0) {
    resolution_ = 1.0;
  } else {
    double gap = 0.0;
    for (int i = 1; i < entry_count_; ++i) {
      gap = std::max(gap, entries_[i].k_sum - entries_[i - 1].k_sum);
    }
    resolution_ = gap / k_full;
  }
}

double FlowStateTable::KSum(std::uint32_t code) const {
  if (code >= static_cast<std::uint32_t>(code_count())) {
    throw std::out_of_range("flow-state table: code " + std::to_string(code) + " out of range 0.." +
                            std::to_string(code_count() - 1));
  }
  return k_of_code_[code];
}

int FlowStateTable::EntryIndexOfCode(std::uint32_t code) const {
  if (code >= static_cast<std::uint32_t>(code_count())) {
    throw std::out_of_range("flow-state table: code " + std::to_string(code) + " out of range 0.." +
                            std::to_string(code_count() - 1));
  }
  return entry_of_code_[code];
}

namespace {
// First index with k_sum >= k (entry_count if none).
int LowerBound(const std::array<FlowState, kMaxBankCodes>& e, int count, double k) {
  int lo = 0, hi = count;
  while (lo < hi) {
    const int mid = (lo + hi) / 2;
    if (e[mid].k_sum < k) {
      lo = mid + 1;
    } else {
      hi = mid;
    }
  }
  return lo;
}
}  // namespace

int FlowStateTable::NearestIndex(double k_target) const {
  const int i = LowerBound(entries_, entry_count_, k_target);
  if (i == 0) return 0;
  if (i == entry_count_) return entry_count_ - 1;
  const double below = k_target - entries_[i - 1].k_sum;
  const double above = entries_[i].k_sum - k_target;
  return below <= above ? i - 1 : i;
}

int FlowStateTable::FloorIndex(double k_target) const {
  const int i = LowerBound(entries_, entry_count_, k_target);
  if (i < entry_count_ && entries_[i].k_sum == k_target) return i;
  return i == 0 ? 0 : i - 1;
}

int FlowStateTable::CeilIndex(double k_target) const {
  const int i = LowerBound(entries_, entry_count_, k_target);
  return i == entry_count_ ? entry_count_ - 1 : i;
}

}  // namespace digihyd
