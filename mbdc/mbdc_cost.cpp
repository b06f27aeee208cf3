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

// popcount(j ^ low) for the lanes j of a block, per low bits `low` of the previous code.
constexpr std::array<std::array<double, kMaxCostLanes>, kMaxCostLanes> kLanePopCount = [] {
  std::array<std::array<double, kMaxCostLanes>, kMaxCostLanes> a{};
  for (int low = 0; low < kMaxCostLanes; ++low) {
    for (int j = 0; j < kMaxCostLanes; ++j) {
      a[low][j] = static_cast<double>(std::popcount(static_cast<unsigned>(j ^ low)));
    }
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

// x in every lane: one broadcast (from memory where x is loaded), per lane width.
template <int kLanes>
[[gnu::always_inline]] inline typename LanesOf<kLanes>::type Broadcast(double x) {
  if constexpr (kLanes == 2) {
    return typename LanesOf<2>::type{x, x};
  } else if constexpr (kLanes == 4) {
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
    // (Only ever inlined into the AVX2 kernels.) GCC 12 builds a broadcast of a register from
    // lane shuffles (vunpcklpd, vinsertf128) and one of adjacent loads as a vector load and
    // vpermpd, all on the shuffle unit: a 3+3 step spent 15 ns of its 128 there (BM_MbdcStep).
    // Clang emits the one vbroadcastsd by itself.
    typename LanesOf<4>::type v;
    asm("vbroadcastsd %1, %0" : "=x"(v) : "xm"(x));
    return v;
#else
    return typename LanesOf<4>::type{x, x, x, x};
#endif
  } else {
    return typename LanesOf<8>::type{x, x, x, x, x, x, x, x};
  }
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
// supply codes of a row kLanes at a time, then the row's smallest lane. Few (np < 4 kLanes):
// kLanes rows at a time, one per lane, against each supply code broadcast, so the lane-wise
// minimum is the rows' minima (rows past nt are padding, J = +inf). Same CodeCost() either way.
template <int kLanes, bool kPressure, int kNp = 0, int kNt = 0>
[[gnu::always_inline]] inline double RowMinima(const EdgeCostTerms& p, int np_arg,
                                               const EdgeCostTerms& t, int nt_arg,
                                               double* row_min) {
  using V = typename LanesOf<kLanes>::type;
  const int np = kNp > 0 ? kNp : np_arg, nt = kNt > 0 ? kNt : nt_arg;
  if (np >= 4 * kLanes) {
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
template <int kLanes, bool kPressure, int kNp = 0>
[[gnu::always_inline]] inline double RowBestKey(const EdgeCostTerms& p, int np_arg,
                                                const TankCodeTerms<double>& tank, double row_key,
                                                double j_min) {
  using V = typename LanesOf<kLanes>::type;
  const int np = kNp > 0 ? kNp : np_arg;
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
// kNp, kNt > 0: the sizes known at compile time (the common small banks: loops unrolled).
template <int kLanes, bool kPressure, int kNp = 0, int kNt = 0>
[[gnu::always_inline]] inline double SearchKey(const EdgeCostTerms& p, int np_arg,
                                               const EdgeCostTerms& t, int nt_arg,
                                               double* row_min) {
  const int np = kNp > 0 ? kNp : np_arg, nt = kNt > 0 ? kNt : nt_arg;
  const double j_min = RowMinima<kLanes, kPressure, kNp, kNt>(p, np, t, nt, row_min);
  double best = kInf;
  auto row = [&](int ct) {
    const double row_key = (kSupplyKey[ct] - ct) + static_cast<double>(ct) * np;  // open(c_T)
    const double k = RowBestKey<kLanes, kPressure, kNp>(
        p, np, TankTermsOf(t, static_cast<std::uint32_t>(ct)), row_key, j_min);
    best = k < best ? k : best;
  };
  // The rows that reach J* (usually one), as a bit set built without branches, 64 at a time.
  for (int base = 0; base < nt; base += 64) {
    std::uint64_t rows = 0;
    const int n = nt - base < 64 ? nt - base : 64;
    for (int i = 0; i < n; ++i) {
      rows |= static_cast<std::uint64_t>(row_min[base + i] == j_min) << i;
    }
    for (; rows != 0; rows &= rows - 1) row(base + std::countr_zero(rows));
  }
  return best;
}

// Crossfree: the codes (c_P, 0) for every c_P (row 0) and (0, c_T) for every c_T > 0 (column
// 0, tank codes in the lanes against supply code 0 broadcast). Same two passes: J* over both,
// then the smallest key with J = J*. Returns the key, or +inf.
template <int kLanes, bool kPressure>
[[gnu::always_inline]] inline typename LanesOf<kLanes>::type ColumnCost(const EdgeCostTerms& p,
                                                                        const EdgeCostTerms& t,
                                                                        int k) {
  const TankCodeTerms<typename LanesOf<kLanes>::type> rows{
      Load<kLanes>(t.velocity, k), Load<kLanes>(t.cross_flow, k), Load<kLanes>(t.pressure, k),
      Load<kLanes>(t.switching, k)};
  return CodeCost<kPressure>(rows, Broadcast<kLanes>(p.velocity[0]),
                             Broadcast<kLanes>(p.cross_flow[0]), Broadcast<kLanes>(p.pressure[0]),
                             Broadcast<kLanes>(p.switching[0]));
}

template <int kLanes, bool kPressure>
[[gnu::always_inline]] inline double CrossFreeKey(const EdgeCostTerms& p, int np,
                                                  const EdgeCostTerms& t, int nt) {
  using V = typename LanesOf<kLanes>::type;
  using M = decltype(V{} < V{});
  const TankCodeTerms<double> row0 = TankTermsOf(t, 0);
  const TankCodeTerms<V> row{Broadcast<kLanes>(row0.a), Broadcast<kLanes>(row0.x),
                             Broadcast<kLanes>(row0.b), Broadcast<kLanes>(row0.s)};
  const int padded_p = np < kLanes ? kLanes : np, padded_t = nt < kLanes ? kLanes : nt;
  V m = Broadcast<kLanes>(kInf);
  for (int k = 0; k < padded_p; k += kLanes) {
    const V j = CodeCost<kPressure>(row, Load<kLanes>(p.velocity, k), Load<kLanes>(p.cross_flow, k),
                                    Load<kLanes>(p.pressure, k), Load<kLanes>(p.switching, k));
    m = j < m ? j : m;
  }
  for (int k = 0; k < padded_t; k += kLanes) {
    const V j = ColumnCost<kLanes, kPressure>(p, t, k);
    m = j < m ? j : m;
  }
  const double j_min = LaneMin<kLanes>(m);
  double best = RowBestKey<kLanes, kPressure>(p, np, row0, 0.0, j_min);
  // Column keys: open(c_T) * 2^16 + c_T * np (supply code 0 adds nothing).
  const V jm = Broadcast<kLanes>(j_min), count = Broadcast<kLanes>(nt), npv = Broadcast<kLanes>(np);
  const V none = Broadcast<kLanes>(kInf);
  V key_min = none;
  for (int k = 0; k < padded_t; k += kLanes) {
    const V j = ColumnCost<kLanes, kPressure>(p, t, k);
    const V index = Load<kLanes>(kCodeIndex, k);
    const M match = (j == jm) & (index < count);
    const V key = (Load<kLanes>(kSupplyKey, k) - index) + index * npv;
    const V candidate = reinterpret_cast<V>((reinterpret_cast<M>(key) & match) |
                                            (reinterpret_cast<M>(none) & ~match));
    key_min = candidate < key_min ? candidate : key_min;
  }
  const double column = LaneMin<kLanes>(key_min);
  return column < best ? column : best;
}

// FillEdgeCostTerms, kLanes codes at a time (count a multiple of kLanes). The switching term
// of a block of kLanes codes c = b + j (b a multiple of kLanes) is
// w_s (popcount((b ^ prev) & ~(kLanes-1)) + popcount(j ^ (prev & (kLanes-1)))): one lookup
// per block plus a lane pattern fixed for the step.
template <class V>
[[gnu::always_inline]] inline V LoadVector(const double* a) {
  V v;
  std::memcpy(&v, a, sizeof(V));
  return v;
}
template <class V>
[[gnu::always_inline]] inline void StoreVector(double* a, const V& v) {
  std::memcpy(a, &v, sizeof(V));
}

// kNoPressure: the caller knows k.with_pressure is false (the fused search).
template <int kLanes, bool kNoPressure = false>
[[gnu::always_inline]] inline void FillLanes(const CostScales& k, bool supply_edge,
                                             const double* code_k, double g, int count,
                                             std::uint32_t prev, double* q, EdgeCostTerms* out) {
  using V = typename LanesOf<kLanes>::type;
  // No lambdas here: GCC does not give a lambda the target("avx2") of the kernel it sits in, and
  // one left out of line would pass a 4-lane vector across the non-AVX ABI.
  const V gv = Broadcast<kLanes>(g), v0 = Broadcast<kLanes>(supply_edge ? 0.0 : k.velocity_offset);
  const V kv = Broadcast<kLanes>(k.velocity_per_flow), kx = Broadcast<kLanes>(k.cross_per_flow);
  const V p0 = Broadcast<kLanes>(supply_edge ? 0.0 : k.pressure_offset);
  const V kp = Broadcast<kLanes>(supply_edge ? k.pressure_per_flow : -k.pressure_per_flow);
  const V ks = Broadcast<kLanes>(k.switching);
  const std::uint32_t low = prev & static_cast<std::uint32_t>(kLanes - 1);
  // (Loaded whole: a pattern assembled lane by lane on the stack and read back as one vector
  // missed store forwarding, 40 % of the fill.)
  const V pattern = LoadVector<V>(kLanePopCount[low].data());
  const std::uint32_t high = prev & ~static_cast<std::uint32_t>(kLanes - 1);
  for (int c = 0; c < count; c += kLanes) {
    const V qc = LoadVector<V>(code_k + c) * gv;
    StoreVector<V>(q + c, qc);
    StoreVector<V>(out->velocity.data() + c, v0 + kv * qc);
    StoreVector<V>(out->cross_flow.data() + c, kx * qc);
    if (!kNoPressure && k.with_pressure) {
      StoreVector<V>(out->pressure.data() + c, p0 + kp * qc);
    }
    const V pop = Broadcast<kLanes>(kPopCount[static_cast<std::uint32_t>(c) ^ high]) + pattern;
    StoreVector<V>(out->switching.data() + c, ks * pop);
  }
}

// Tie-break keys of every (c_P, c_T) of an np x nt search (index c_T * np + c_P): open valves
// * 2^16 + combined code c_P | c_T << nP, the key SearchKey() builds (exact integers).
template <int kNp, int kNt>
constexpr std::array<double, kNp * kNt> kCodeKeys = [] {
  std::array<double, kNp * kNt> a{};
  for (int ct = 0; ct < kNt; ++ct) {
    for (int cp = 0; cp < kNp; ++cp) {
      a[ct * kNp + cp] =
          (std::popcount(static_cast<unsigned>(cp)) + std::popcount(static_cast<unsigned>(ct))) *
              65536.0 +
          (cp + ct * kNp);
    }
  }
  return a;
}();

// FusedSearchFn for np = kNp (a multiple of 4) and nt = kNt codes, 4 lanes. Pass 1: J of every
// code, the supply codes in the lanes (kNp / 4 vectors of CodeCost() per tank code, its terms
// broadcast), into j_buffer, and the minimum J* (codes with NaN J never win, as in
// RowMinima()). Pass 2: the smallest key among the codes with J == J*, from the key table:
// the code SearchKey() chooses. No branches.
template <int kNp, int kNt, bool kClamp>
[[gnu::always_inline]] inline double FusedSearch(const FusedExhaustiveArgs& a) {
  using V = typename LanesOf<4>::type;
  static_assert(kNp % 4 == 0 && kNp <= 16);
  constexpr int kVectors = kNp / 4;
  FillLanes<4, true>(*a.scales, true, a.code_k_p, a.g_p, kNp, a.previous_p, a.q_p, a.terms_p);
  if constexpr (kNt >= 4) {
    FillLanes<4, true>(*a.scales, false, a.code_k_t, a.g_t, kNt, a.previous_t, a.q_t, a.terms_t);
  } else {
    FillLanes<2, true>(*a.scales, false, a.code_k_t, a.g_t, kNt, a.previous_t, a.q_t, a.terms_t);
  }
  const EdgeCostTerms& p = *a.terms_p;
  const EdgeCostTerms& t = *a.terms_t;
  V u[kVectors], x[kVectors], s[kVectors], m[kVectors];
  for (int v = 0; v < kVectors; ++v) {
    u[v] = Load<4>(p.velocity, 4 * v);
    x[v] = Load<4>(p.cross_flow, 4 * v);
    s[v] = Load<4>(p.switching, 4 * v);
    m[v] = Broadcast<4>(kInf);
  }
  double* jb = a.j_buffer;
#pragma GCC unroll 8
  for (int ct = 0; ct < kNt; ++ct) {
    const TankCodeTerms<V> row{Broadcast<4>(t.velocity[ct]), Broadcast<4>(t.cross_flow[ct]), V{},
                               Broadcast<4>(t.switching[ct])};
    for (int v = 0; v < kVectors; ++v) {
      const V j = CodeCost<false, kClamp>(row, u[v], x[v], V{}, s[v]);
      StoreVector<V>(jb + ct * kNp + 4 * v, j);
      m[v] = j < m[v] ? j : m[v];
    }
  }
  V overall = m[0];
  for (int v = 1; v < kVectors; ++v) overall = m[v] < overall ? m[v] : overall;
  const V jm = Broadcast<4>(LaneMin<4>(overall)), none = Broadcast<4>(kInf);
  const double* keys = kCodeKeys<kNp, kNt>.data();
  V best0 = none, best1 = none;
  for (int k = 0; k < kNp * kNt; k += 8) {
    const V k0 = LoadVector<V>(keys + k), k1 = LoadVector<V>(keys + k + 4);
    const V c0 = LoadVector<V>(jb + k) == jm ? k0 : none;
    const V c1 = LoadVector<V>(jb + k + 4) == jm ? k1 : none;
    best0 = c0 < best0 ? c0 : best0;
    best1 = c1 < best1 ? c1 : best1;
  }
  return LaneMin<4>(best1 < best0 ? best1 : best0);
}

using CrossFreeKeyFn = double (*)(const EdgeCostTerms&, int, const EdgeCostTerms&, int);

// The kernels for one lane width, built for the instruction set it needs.
#define DIGIHYD_SEARCH_KERNELS(LANES, TARGET)                                                    \
  template <bool kPressure>                                                                      \
  TARGET double SearchKey##LANES(const EdgeCostTerms& p, int np, const EdgeCostTerms& t, int nt, \
                                 double* m) {                                                    \
    if (np == 8 && nt == 8) return SearchKey<LANES, kPressure, 8, 8>(p, np, t, nt, m);           \
    if (np == 4 && nt == 4) return SearchKey<LANES, kPressure, 4, 4>(p, np, t, nt, m);           \
    return SearchKey<LANES, kPressure>(p, np, t, nt, m);                                         \
  }                                                                                              \
  template <bool kPressure>                                                                      \
  TARGET double CrossFreeKey##LANES(const EdgeCostTerms& p, int np, const EdgeCostTerms& t,      \
                                    int nt) {                                                    \
    return CrossFreeKey<LANES, kPressure>(p, np, t, nt);                                         \
  }
#define DIGIHYD_FILL_KERNEL(LANES, TARGET)                                                  \
  TARGET void Fill##LANES(const CostScales& k, bool supply, const double* code_k, double g, \
                          int count, std::uint32_t prev, double* q, EdgeCostTerms* out) {   \
    if (count < LANES) {                                                                    \
      FillLanes<2>(k, supply, code_k, g, count, prev, q, out);                              \
    } else {                                                                                \
      FillLanes<LANES>(k, supply, code_k, g, count, prev, q, out);                          \
    }                                                                                       \
  }

DIGIHYD_SEARCH_KERNELS(2, )
DIGIHYD_FILL_KERNEL(2, )
#if defined(__x86_64__) && defined(__GNUC__)
DIGIHYD_SEARCH_KERNELS(4, __attribute__((target("avx2"))))
DIGIHYD_FILL_KERNEL(4, __attribute__((target("avx2"))))
DIGIHYD_SEARCH_KERNELS(8, __attribute__((target("avx512f"))))
__attribute__((target("avx2"))) double Fused8x8(const FusedExhaustiveArgs& a) {
  return a.flows_nonnegative ? FusedSearch<8, 8, false>(a) : FusedSearch<8, 8, true>(a);
}
__attribute__((target("avx2"))) double Fused16x16(const FusedExhaustiveArgs& a) {
  return a.flows_nonnegative ? FusedSearch<16, 16, false>(a) : FusedSearch<16, 16, true>(a);
}
__attribute__((target("avx2"))) double Fused4x4(const FusedExhaustiveArgs& a) {
  return a.flows_nonnegative ? FusedSearch<4, 4, false>(a) : FusedSearch<4, 4, true>(a);
}
#endif
#undef DIGIHYD_SEARCH_KERNELS
#undef DIGIHYD_FILL_KERNEL

// The widest lanes this CPU runs (detected once).
int LanesHere() {
  static const int lanes = [] {
#if defined(__x86_64__) && defined(__GNUC__)
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx512f")) return 8;
    if (__builtin_cpu_supports("avx2")) return 4;
#endif
    return 2;
  }();
  return lanes;
}

// Measured on Zen 5 (bench_mbdc): the 8-wide kernels pay off for the exhaustive search from
// 16 supply codes on (6+6: 1.0 vs 1.5 us), and lose below that and in the crossfree search
// (6+6: 440 vs 270 ns), so those run 4 wide.
// The kernel of a lane width (2, 4, 8; narrower where the CPU lacks it).
template <bool kPressure>
SearchKeyFn SearchKeyOnLanes(int lanes) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (lanes >= 8 && LanesHere() == 8) return &SearchKey8<kPressure>;
  if (lanes >= 4 && LanesHere() >= 4) return &SearchKey4<kPressure>;
#endif
  return &SearchKey2<kPressure>;
}
template <bool kPressure>
CrossFreeKeyFn CrossFreeKeyOnLanes(int lanes) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (lanes >= 8 && LanesHere() == 8) return &CrossFreeKey8<kPressure>;
  if (lanes >= 4 && LanesHere() >= 4) return &CrossFreeKey4<kPressure>;
#endif
  return &CrossFreeKey2<kPressure>;
}
// Measured on Zen 5 (bench_mbdc): the 8-wide kernels pay off for the exhaustive search from
// 16 supply codes on (6+6: 1.0 vs 1.5 us) and lose below that and in the crossfree search
// (6+6: 440 vs 270 ns), so those run 4 wide.
}  // namespace

FillFn SelectFillKernel() {
#if defined(__x86_64__) && defined(__GNUC__)
  if (LanesHere() >= 4) return &Fill4;
#endif
  return &Fill2;
}

FusedSearchFn SelectFusedExhaustiveKernel(int np, int nt) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (LanesHere() >= 4) {
    if (np == 8 && nt == 8) return &Fused8x8;
    if (np == 4 && nt == 4) return &Fused4x4;
    if (np == 16 && nt == 16) return &Fused16x16;
  }
#endif
  (void)np;
  (void)nt;
  return nullptr;
}

namespace {

void DecodeKey(double key, int np, std::uint32_t* best_p, std::uint32_t* best_t) {
  DecodeSearchKey(key, np, best_p, best_t);
}

}  // namespace

int ExhaustiveSearchLanes() { return LanesHere(); }

void PadEdgeCostTerms(int count, EdgeCostTerms* out) {
  for (int c = count; c < kMaxCostLanes; ++c) {
    out->velocity[c] = out->cross_flow[c] = out->pressure[c] = 0.0;
    out->switching[c] = kInf;
  }
}

void FillEdgeCostTerms(const CostScales& k, bool supply_edge, const double* code_k, double g,
                       int count, std::uint32_t previous_code, double* q, EdgeCostTerms* out) {
  static const FillFn fill = SelectFillKernel();
  fill(k, supply_edge, code_k, g, count, previous_code, q, out);
}

// Two passes. First the minimum J* of J over every code, row by row (RowMinima). Then the
// rows whose minimum is J* (usually one) are evaluated again and the smallest tie-break key
// among their codes with J = J* is taken (RowBestKey): the fewest open valves, then the lowest
// combined code. Both passes evaluate CodeCost(), so the J compared are bit-equal.
SearchKeyFn SelectExhaustiveKernel(bool with_pressure, int np) {
  const int lanes = np >= 16 ? 8 : 4;
  return with_pressure ? SearchKeyOnLanes<true>(lanes) : SearchKeyOnLanes<false>(lanes);
}

template <bool kPressure>
void ExhaustiveSearch(const EdgeCostTerms& p, int np, const EdgeCostTerms& t, int nt,
                      double* row_buffer, std::uint32_t* best_p, std::uint32_t* best_t) {
  static const SearchKeyFn narrow = SearchKeyOnLanes<kPressure>(4);
  static const SearchKeyFn wide = SearchKeyOnLanes<kPressure>(8);
  DecodeKey((np >= 16 ? wide : narrow)(p, np, t, nt, row_buffer), np, best_p, best_t);
}

template <bool kPressure>
void CrossFreeSearch(const EdgeCostTerms& p, int np, const EdgeCostTerms& t, int nt,
                     std::uint32_t* best_p, std::uint32_t* best_t) {
  static const CrossFreeKeyFn search = CrossFreeKeyOnLanes<kPressure>(4);
  DecodeKey(search(p, np, t, nt), np, best_p, best_t);
}

template <bool kPressure>
void ExhaustiveSearchOnLanes(int lanes, const EdgeCostTerms& p, int np, const EdgeCostTerms& t,
                             int nt, double* row_buffer, std::uint32_t* best_p,
                             std::uint32_t* best_t) {
  DecodeKey(SearchKeyOnLanes<kPressure>(lanes)(p, np, t, nt, row_buffer), np, best_p, best_t);
}

template <bool kPressure>
void CrossFreeSearchOnLanes(int lanes, const EdgeCostTerms& p, int np, const EdgeCostTerms& t,
                            int nt, std::uint32_t* best_p, std::uint32_t* best_t) {
  DecodeKey(CrossFreeKeyOnLanes<kPressure>(lanes)(p, np, t, nt), np, best_p, best_t);
}

template void ExhaustiveSearch<false>(const EdgeCostTerms&, int, const EdgeCostTerms&, int, double*,
                                      std::uint32_t*, std::uint32_t*);
template void ExhaustiveSearch<true>(const EdgeCostTerms&, int, const EdgeCostTerms&, int, double*,
                                     std::uint32_t*, std::uint32_t*);
template void CrossFreeSearch<false>(const EdgeCostTerms&, int, const EdgeCostTerms&, int,
                                     std::uint32_t*, std::uint32_t*);
template void CrossFreeSearch<true>(const EdgeCostTerms&, int, const EdgeCostTerms&, int,
                                    std::uint32_t*, std::uint32_t*);

template void ExhaustiveSearchOnLanes<false>(int, const EdgeCostTerms&, int, const EdgeCostTerms&,
                                             int, double*, std::uint32_t*, std::uint32_t*);
template void ExhaustiveSearchOnLanes<true>(int, const EdgeCostTerms&, int, const EdgeCostTerms&,
                                            int, double*, std::uint32_t*, std::uint32_t*);
template void CrossFreeSearchOnLanes<false>(int, const EdgeCostTerms&, int, const EdgeCostTerms&,
                                            int, std::uint32_t*, std::uint32_t*);
template void CrossFreeSearchOnLanes<true>(int, const EdgeCostTerms&, int, const EdgeCostTerms&,
                                           int, std::uint32_t*, std::uint32_t*);

}  // namespace digihyd
