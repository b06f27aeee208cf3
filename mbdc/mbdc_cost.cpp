#include "mbdc/mbdc_cost.h"

#include <bit>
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

using RowMinimaFn = double (*)(const EdgeCostTerms&, int, const EdgeCostTerms&, int, double*);

template <bool kPressure>
double RowMinima2(const EdgeCostTerms& p, int np, const EdgeCostTerms& t, int nt, double* m) {
  return RowMinima<2, kPressure>(p, np, t, nt, m);
}
#if defined(__x86_64__) && defined(__GNUC__)
template <bool kPressure>
__attribute__((target("avx2"))) double RowMinima4(const EdgeCostTerms& p, int np,
                                                  const EdgeCostTerms& t, int nt, double* m) {
  return RowMinima<4, kPressure>(p, np, t, nt, m);
}
template <bool kPressure>
__attribute__((target("avx512f"))) double RowMinima8(const EdgeCostTerms& p, int np,
                                                     const EdgeCostTerms& t, int nt, double* m) {
  return RowMinima<8, kPressure>(p, np, t, nt, m);
}
#endif

// The widest form this CPU runs (chosen once).
template <bool kPressure>
RowMinimaFn SelectRowMinima() {
#if defined(__x86_64__) && defined(__GNUC__)
  if (__builtin_cpu_supports("avx512f")) return &RowMinima8<kPressure>;
  if (__builtin_cpu_supports("avx2")) return &RowMinima4<kPressure>;
#endif
  return &RowMinima2<kPressure>;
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
// rows whose minimum is J* (usually one) are evaluated again, code by code, and scanned in
// code order for the entry with J = J* and the fewest open valves: the first one found is the
// lowest combined code. Both passes evaluate CodeCost(), so the J compared are bit-equal.
template <bool kPressure>
void ExhaustiveSearch(const EdgeCostTerms& p, int np, const EdgeCostTerms& t, int nt,
                      const std::uint8_t* open_p, const std::uint8_t* open_t, double* row_buffer,
                      std::uint32_t* best_p, std::uint32_t* best_t) {
  static const RowMinimaFn row_minima = SelectRowMinima<kPressure>();
  const double j_min = row_minima(p, np, t, nt, row_buffer);
  // Key of a code: open valves, then the combined code c_P | c_T << nP (< 2^16): the smallest
  // key among the codes with J = J* is the tie-break's choice. Branch-free within a row.
  const int p_bits = std::countr_zero(static_cast<unsigned>(np));
  std::uint32_t best_key = ~0u;
  for (int ct = 0; ct < nt; ++ct) {
    if (!(row_buffer[ct] == j_min)) continue;
    const TankCodeTerms<double> row = TankTermsOf(t, static_cast<std::uint32_t>(ct));
    const std::uint32_t row_key =
        (static_cast<std::uint32_t>(open_t[ct]) << 16) | (static_cast<std::uint32_t>(ct) << p_bits);
    for (int cp = 0; cp < np; ++cp) {
      const double j = CodeCost<kPressure>(row, p.velocity[cp], p.cross_flow[cp], p.pressure[cp],
                                           p.switching[cp]);
      const std::uint32_t key =
          row_key + (static_cast<std::uint32_t>(open_p[cp]) << 16) + static_cast<std::uint32_t>(cp);
      best_key = j == j_min && key < best_key ? key : best_key;
    }
  }
  const std::uint32_t combined = best_key == ~0u ? 0u : best_key & 0xFFFFu;
  *best_p = combined & static_cast<std::uint32_t>(np - 1);
  *best_t = combined >> p_bits;
}

template void ExhaustiveSearch<false>(const EdgeCostTerms&, int, const EdgeCostTerms&, int,
                                      const std::uint8_t*, const std::uint8_t*, double*,
                                      std::uint32_t*, std::uint32_t*);
template void ExhaustiveSearch<true>(const EdgeCostTerms&, int, const EdgeCostTerms&, int,
                                     const std::uint8_t*, const std::uint8_t*, double*,
                                     std::uint32_t*, std::uint32_t*);

}  // namespace digihyd
