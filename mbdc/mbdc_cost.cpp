#include "mbdc/mbdc_cost.h"

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

namespace digihyd {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

template <int kLanes>
struct LanesOf;
template <>
struct LanesOf<2> {
  typedef double type __attribute__((vector_size(16)));
};
template <>
struct LanesOf<4> {
  typedef double type __attribute__((vector_size(32)));
};
template <>
struct LanesOf<8> {
  typedef double type __attribute__((vector_size(64)));
};

// Set bits of every code of one edge as double (std::popcount is a library call without
// -mpopcnt).
constexpr std::array<double, kMaxBankCodes> kPopCount = [] {
  std::array<double, kMaxBankCodes> a{};
  for (int c = 0; c < kMaxBankCodes; ++c) {
    a[c] = static_cast<double>(std::popcount(static_cast<unsigned>(c)));
  }
  return a;
}();

template <int kLanes>
[[gnu::always_inline]] inline typename LanesOf<kLanes>::type Load(
    const std::array<double, kMaxBankCodes>& a, int k) {
  typename LanesOf<kLanes>::type v;
  std::memcpy(&v, a.data() + k, sizeof(v));
  return v;
}

// x in every lane. (0 + x turns -0 into +0, which changes no J: every term squares or adds
// it; written this way GCC 12 emits one broadcast, where an initializer list became a lane-by-
// lane insert inside the search loops.)
template <int kLanes>
[[gnu::always_inline]] inline typename LanesOf<kLanes>::type Broadcast(double x) {
  return typename LanesOf<kLanes>::type{} + x;
}

// Smallest lane, by halving (log2(kLanes) steps).
template <int kLanes>
[[gnu::always_inline]] inline double LaneMin(typename LanesOf<kLanes>::type v) {
  if constexpr (kLanes == 2) {
    return v[1] < v[0] ? v[1] : v[0];
  } else {
    using H = typename LanesOf<kLanes / 2>::type;
    H lo, hi;
    std::memcpy(&lo, &v, sizeof(H));
    std::memcpy(&hi, reinterpret_cast<const char*>(&v) + sizeof(H), sizeof(H));
    return LaneMin<kLanes / 2>(hi < lo ? hi : lo);
  }
}

// Pass 1 of the exhaustive search: the minimum of J of every row (one tank code) into
// row_min, and the overall minimum, with no branch in the loops. Many supply codes: the
// supply codes of a row kLanes at a time, then the row's smallest lane. Few (np < 2 kLanes):
// kLanes rows at a time, one per lane, against each supply code broadcast, so the lane-wise
// minimum is the rows' minima (rows past nt are padding, J = +inf). Same CodeCost() either way.
template <int kLanes, bool kPressure>
[[gnu::always_inline]] inline double RowMinima(const EdgeCostTerms& p, int np,
                                               const EdgeCostTerms& t, int nt, double* row_min) {
  using V = typename LanesOf<kLanes>::type;
  if (np >= 2 * kLanes) {
    double overall = kInf;
    for (int ct = 0; ct < nt; ++ct) {
      const TankCodeTerms<V> row{
          Broadcast<kLanes>(t.velocity[ct]), Broadcast<kLanes>(t.cross_flow[ct]),
          Broadcast<kLanes>(t.pressure[ct]), Broadcast<kLanes>(t.switching[ct])};
      V m0 = Broadcast<kLanes>(kInf), m1 = m0;
      for (int k = 0; k < np; k += 2 * kLanes) {
        const V j0 =
            CodeCost<kPressure>(row, Load<kLanes>(p.velocity, k), Load<kLanes>(p.cross_flow, k),
                                Load<kLanes>(p.pressure, k), Load<kLanes>(p.switching, k));
        const int k1 = k + kLanes;
        const V j1 =
            CodeCost<kPressure>(row, Load<kLanes>(p.velocity, k1), Load<kLanes>(p.cross_flow, k1),
                                Load<kLanes>(p.pressure, k1), Load<kLanes>(p.switching, k1));
        m0 = j0 < m0 ? j0 : m0;
        m1 = j1 < m1 ? j1 : m1;
      }
      const double r = LaneMin<kLanes>(m1 < m0 ? m1 : m0);
      row_min[ct] = r;
      overall = r < overall ? r : overall;
    }
    return overall;
  }
  const int padded = nt < kLanes ? kLanes : nt;
  V overall = Broadcast<kLanes>(kInf);
  for (int ct = 0; ct < padded; ct += kLanes) {
    const TankCodeTerms<V> rows{Load<kLanes>(t.velocity, ct), Load<kLanes>(t.cross_flow, ct),
                                Load<kLanes>(t.pressure, ct), Load<kLanes>(t.switching, ct)};
    V m = Broadcast<kLanes>(kInf);
    for (int cp = 0; cp < np; ++cp) {
      const V j = CodeCost<kPressure>(
          rows, Broadcast<kLanes>(p.velocity[cp]), Broadcast<kLanes>(p.cross_flow[cp]),
          Broadcast<kLanes>(p.pressure[cp]), Broadcast<kLanes>(p.switching[cp]));
      m = j < m ? j : m;
    }
    std::memcpy(row_min + ct, &m, sizeof(V));
    overall = m < overall ? m : overall;
  }
  return LaneMin<kLanes>(overall);
}

// Tie-break key of a supply code: open valves * 2^16 + code (as double, exact), and the index.
// The key of (c_P, c_T) adds open(c_T) * 2^16 + c_T * np: open valves, then the combined code.
constexpr std::array<double, kMaxBankCodes> kSupplyKey = [] {
  std::array<double, kMaxBankCodes> a{};
  for (int c = 0; c < kMaxBankCodes; ++c) {
    a[c] = std::popcount(static_cast<unsigned>(c)) * 65536.0 + c;
  }
  return a;
}();
constexpr std::array<double, kMaxBankCodes> kCodeIndex = [] {
  std::array<double, kMaxBankCodes> a{};
  for (int c = 0; c < kMaxBankCodes; ++c) a[c] = c;
  return a;
}();

// Pass 2 for one row: the smallest key among its codes with J = J*, or +inf. Lanes over the
// supply codes (padding lanes past np masked off), no branches.
template <int kLanes, bool kPressure>
[[gnu::always_inline]] inline double RowBestKey(const EdgeCostTerms& p, int np,
                                                const TankCodeTerms<double>& tank, double row_key,
                                                double j_min) {
  using V = typename LanesOf<kLanes>::type;
  using M = decltype(V{} < V{});
  const TankCodeTerms<V> row{Broadcast<kLanes>(tank.a), Broadcast<kLanes>(tank.x),
                             Broadcast<kLanes>(tank.b), Broadcast<kLanes>(tank.s)};
  const V jm = Broadcast<kLanes>(j_min), rk = Broadcast<kLanes>(row_key);
  const V count = Broadcast<kLanes>(np), none = Broadcast<kLanes>(kInf);
  V best = none;
  const int padded = np < kLanes ? kLanes : np;
  for (int k = 0; k < padded; k += kLanes) {
    const V j = CodeCost<kPressure>(row, Load<kLanes>(p.velocity, k), Load<kLanes>(p.cross_flow, k),
                                    Load<kLanes>(p.pressure, k), Load<kLanes>(p.switching, k));
    const M match = (j == jm) & (Load<kLanes>(kCodeIndex, k) < count);
    const V key = Load<kLanes>(kSupplyKey, k) + rk;
    // Bit select (a vector ?: may become per-lane branches without a blend instruction).
    const V candidate = reinterpret_cast<V>((reinterpret_cast<M>(key) & match) |
                                            (reinterpret_cast<M>(none) & ~match));
    best = candidate < best ? candidate : best;
  }
  return LaneMin<kLanes>(best);
}

// Both passes: the key of the chosen code, or +inf when no J is comparable (all NaN).
template <int kLanes, bool kPressure>
[[gnu::always_inline]] inline double SearchKey(const EdgeCostTerms& p, int np,
                                               const EdgeCostTerms& t, int nt, double* row_min) {
  const double j_min = RowMinima<kLanes, kPressure>(p, np, t, nt, row_min);
  double best = kInf;
  for (int ct = 0; ct < nt; ++ct) {
    if (!(row_min[ct] == j_min)) continue;  // usually one row reaches J*
    const double row_key = (kSupplyKey[ct] - ct) + static_cast<double>(ct) * np;  // open(c_T)
    const double k = RowBestKey<kLanes, kPressure>(
        p, np, TankTermsOf(t, static_cast<std::uint32_t>(ct)), row_key, j_min);
    best = k < best ? k : best;
  }
  return best;
}

using SearchKeyFn = double (*)(const EdgeCostTerms&, int, const EdgeCostTerms&, int, double*);

template <bool kPressure>
double SearchKey2(const EdgeCostTerms& p, int np, const EdgeCostTerms& t, int nt, double* m) {
  return SearchKey<2, kPressure>(p, np, t, nt, m);
}
#if defined(__x86_64__) && defined(__GNUC__)
template <bool kPressure>
__attribute__((target("avx2"))) double SearchKey4(const EdgeCostTerms& p, int np,
                                                  const EdgeCostTerms& t, int nt, double* m) {
  return SearchKey<4, kPressure>(p, np, t, nt, m);
}
template <bool kPressure>
__attribute__((target("avx512f"))) double SearchKey8(const EdgeCostTerms& p, int np,
                                                     const EdgeCostTerms& t, int nt, double* m) {
  return SearchKey<8, kPressure>(p, np, t, nt, m);
}
#endif

// The widest form this CPU runs (chosen once).
template <bool kPressure>
SearchKeyFn SelectSearchKey() {
#if defined(__x86_64__) && defined(__GNUC__)
  if (__builtin_cpu_supports("avx512f")) return &SearchKey8<kPressure>;
  if (__builtin_cpu_supports("avx2")) return &SearchKey4<kPressure>;
#endif
  return &SearchKey2<kPressure>;
}

}  // namespace

int ExhaustiveSearchLanes() {
#if defined(__x86_64__) && defined(__GNUC__)
  if (__builtin_cpu_supports("avx512f")) return 8;
  if (__builtin_cpu_supports("avx2")) return 4;
#endif
  return 2;
}

void FillEdgeCostTerms(const CostScales& k, bool supply_edge, const double* code_k, double g,
                       int count, std::uint32_t previous_code, double* q, EdgeCostTerms* out) {
  for (int c = count; c < kMaxCostLanes; ++c) {
    out->velocity[c] = out->cross_flow[c] = out->pressure[c] = 0.0;
    out->switching[c] = kInf;
  }
  // Two codes at a time (count = 2^N is even, the arrays are aligned).
  using V = CostVector;
  const V gv = Broadcast<2>(g), v0 = Broadcast<2>(supply_edge ? 0.0 : k.velocity_offset);
  const V kv = Broadcast<2>(k.velocity_per_flow), kx = Broadcast<2>(k.cross_per_flow);
  const V p0 = Broadcast<2>(supply_edge ? 0.0 : k.pressure_offset);
  const V kp = Broadcast<2>(supply_edge ? k.pressure_per_flow : -k.pressure_per_flow);
  for (int c = 0; c < count; c += 2) {
    V kc;
    std::memcpy(&kc, code_k + c, sizeof(V));
    const V qc = kc * gv;
    std::memcpy(q + c, &qc, sizeof(V));
    const V vel = v0 + kv * qc, cross = kx * qc;
    std::memcpy(out->velocity.data() + c, &vel, sizeof(V));
    std::memcpy(out->cross_flow.data() + c, &cross, sizeof(V));
    if (k.with_pressure) {
      const V press = p0 + kp * qc;
      std::memcpy(out->pressure.data() + c, &press, sizeof(V));
    }
  }
  double* sw = out->switching.data();
  const double ks = k.switching;
  for (int c = 0; c < count; ++c) {
    sw[c] = ks * kPopCount[static_cast<std::uint32_t>(c) ^ previous_code];
  }
}

// Two passes. First the minimum J* of J over every code, row by row (RowMinima). Then the
// rows whose minimum is J* (usually one) are evaluated again and the smallest tie-break key
// among their codes with J = J* is taken (RowBestKey): the fewest open valves, then the lowest
// combined code. Both passes evaluate CodeCost(), so the J compared are bit-equal.
template <bool kPressure>
void ExhaustiveSearch(const EdgeCostTerms& p, int np, const EdgeCostTerms& t, int nt,
                      double* row_buffer, std::uint32_t* best_p, std::uint32_t* best_t) {
  static const SearchKeyFn search = SelectSearchKey<kPressure>();
  const double key = search(p, np, t, nt, row_buffer);
  const std::uint32_t combined =
      key < kInf ? static_cast<std::uint32_t>(std::fmod(key, 65536.0)) : 0u;
  const int p_bits = std::countr_zero(static_cast<unsigned>(np));
  *best_p = combined & static_cast<std::uint32_t>(np - 1);
  *best_t = combined >> p_bits;
}

template void ExhaustiveSearch<false>(const EdgeCostTerms&, int, const EdgeCostTerms&, int, double*,
                                      std::uint32_t*, std::uint32_t*);
template void ExhaustiveSearch<true>(const EdgeCostTerms&, int, const EdgeCostTerms&, int, double*,
                                     std::uint32_t*, std::uint32_t*);

}  // namespace digihyd
