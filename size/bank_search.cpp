#include "size/bank_search.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <numeric>
#include <set>

#include <fmt/format.h>
#include <nlopt.hpp>

#include "core/config.h"

namespace digihyd {

namespace {

// Installed flow of the reference edges (the shipped binary 3+3).
constexpr double kReferenceSupplyLpm = 17.5;
constexpr double kReferenceTankLpm = 31.5;
constexpr double kBoxLow = 0.4, kBoxHigh = 3.0;

// To 0.001 L/min, as the double nearest the decimal (so that ids print short).
double RoundToMilli(double v) { return std::stod(fmt::format("{:.3f}", v)); }

// Index of the entry of `grid` nearest to q on a log scale.
std::size_t NearestIndex(const std::vector<double>& grid, double q) {
  std::size_t best = 0;
  for (std::size_t i = 1; i < grid.size(); ++i) {
    if (std::abs(std::log(grid[i] / q)) < std::abs(std::log(grid[best] / q))) best = i;
  }
  return best;
}

std::vector<double> InRange(const RatingCatalogue& c, double lo, double hi) {
  std::vector<double> v;
  for (double q : c.ratings_lpm) {
    if (q >= lo * (1 - 1e-9) && q <= hi * (1 + 1e-9)) v.push_back(q);
  }
  return v;
}

// `k` entries of `v` evenly spaced by index, the ends included.
std::vector<double> Spread(const std::vector<double>& v, int k) {
  if (k >= static_cast<int>(v.size())) return v;
  if (k <= 1) return {v[v.size() / 2]};
  std::vector<double> out;
  for (int i = 0; i < k; ++i) {
    const std::size_t j = static_cast<std::size_t>(
        std::lround(static_cast<double>(i) * static_cast<double>(v.size() - 1) / (k - 1)));
    if (out.empty() || out.back() != v[j]) out.push_back(v[j]);
  }
  return out;
}

// Non-decreasing n-tuples of `values`.
void Tuples(const std::vector<double>& values, int n, std::size_t from, std::vector<double>* cur,
            std::vector<std::vector<double>>* out) {
  if (static_cast<int>(cur->size()) == n) {
    out->push_back(*cur);
    return;
  }
  for (std::size_t i = from; i < values.size(); ++i) {
    cur->push_back(values[i]);
    Tuples(values, n, i, cur, out);
    cur->pop_back();
  }
}

std::vector<std::vector<double>> Tuples(const std::vector<double>& values, int n) {
  std::vector<std::vector<double>> out;
  std::vector<double> cur;
  Tuples(values, n, 0, &cur, &out);
  return out;
}

double Multiples(const BankShape& s, int count) {
  const std::vector<double> m = CodingMultiples(s.free ? CodingScheme::kBinary : s.scheme, count);
  return std::accumulate(m.begin(), m.end(), 0.0);
}

// The catalogue values next to `lpm` (below and above; one when it is an entry or outside).
std::vector<double> Neighbours(const RatingCatalogue& c, double lpm) {
  const auto& r = c.ratings_lpm;
  const auto it = std::lower_bound(r.begin(), r.end(), lpm);
  std::vector<double> v;
  if (it != r.begin()) v.push_back(*(it - 1));
  if (it != r.end()) v.push_back(*it);
  return v;
}

bool InCatalogue(const RatingCatalogue& c, const BankCandidate& b) {
  auto in = [&](double q) {
    return std::find(c.ratings_lpm.begin(), c.ratings_lpm.end(), q) != c.ratings_lpm.end();
  };
  return std::all_of(b.supply_lpm.begin(), b.supply_lpm.end(), in) &&
         std::all_of(b.tank_lpm.begin(), b.tank_lpm.end(), in);
}

int Dimensions(const BankShape& s) { return s.free ? s.supply_valves + s.tank_valves : 2; }

}  // namespace

BankShape ParseBankShape(const std::string& text, const std::string& coding) {
  BankShape s;
  int p = 0, t = 0;
  char plus = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &p, &plus, &t, &extra) != 3 || plus != '+' || p < 1 ||
      p > kMaxBankValves || t < 1 || t > kMaxBankValves) {
    throw InputError(fmt::format("--bank '{}': expected nP+nT with 1..{} valves per edge, e.g. 3+3",
                                 text, kMaxBankValves));
  }
  s.supply_valves = p;
  s.tank_valves = t;
  if (coding == "free") {
    s.free = true;
  } else if (coding == "binary") {
    s.scheme = CodingScheme::kBinary;
  } else if (coding == "fibonacci") {
    s.scheme = CodingScheme::kFibonacci;
  } else if (coding == "equal") {
    s.scheme = CodingScheme::kEqual;
  } else {
    throw InputError(
        fmt::format("--coding '{}': expected binary, fibonacci, equal or free", coding));
  }
  return s;
}

SearchBox MakeSearchBox(const BankShape& shape, const RatingCatalogue& catalogue) {
  SearchBox b;
  auto edge = [&](int n, double reference, const char* name, std::vector<double>* grid, double* lo,
                  double* hi) {
    const double m = Multiples(shape, n);
    double q_lo = kBoxLow * reference / m, q_hi = kBoxHigh * reference / m;
    if (shape.free) q_hi *= std::pow(2.0, n - 1);  // the largest valve of the binary bank
    *grid = InRange(catalogue, q_lo, q_hi);
    if (grid->empty()) {
      throw InputError(fmt::format(
          "catalogue {}: no rating between {:.3g} and {:.3g} L/min for the {} edge's {} (the "
          "box of {:.1f}x to {:.1f}x the reference's {} L/min installed)",
          catalogue.name, q_lo, q_hi, name, shape.free ? "valves" : "smallest valve", kBoxLow,
          kBoxHigh, reference));
    }
    *lo = grid->front();
    *hi = grid->back();
  };
  edge(shape.supply_valves, kReferenceSupplyLpm, "supply", &b.supply_grid, &b.supply_lo,
       &b.supply_hi);
  edge(shape.tank_valves, kReferenceTankLpm, "tank", &b.tank_grid, &b.tank_lo, &b.tank_hi);
  return b;
}

BankCandidate CandidateFromVariables(const BankShape& shape, const std::vector<double>& lpm) {
  BankCandidate c;
  if (shape.free) {
    c.supply_lpm.assign(lpm.begin(), lpm.begin() + shape.supply_valves);
    c.tank_lpm.assign(lpm.begin() + shape.supply_valves, lpm.end());
  } else {
    c.supply_lpm = CodedRatingsLpm(shape.scheme, shape.supply_valves, lpm.at(0));
    c.tank_lpm = CodedRatingsLpm(shape.scheme, shape.tank_valves, lpm.at(1));
  }
  std::sort(c.supply_lpm.begin(), c.supply_lpm.end());
  std::sort(c.tank_lpm.begin(), c.tank_lpm.end());
  return c;
}

std::vector<BankCandidate> ExhaustiveCandidates(const BankShape& shape, const SearchBox& box,
                                                const RatingCatalogue& catalogue, int budget) {
  std::vector<BankCandidate> out;
  if (!shape.free) {
    const int k = std::max(1, static_cast<int>(std::floor(std::sqrt(budget + 1e-9))));
    for (double p : Spread(box.supply_grid, k)) {
      for (double t : Spread(box.tank_grid, k)) {
        const BankCandidate c = RoundCandidate(catalogue, CandidateFromVariables(shape, {p, t}));
        if (std::find(out.begin(), out.end(), c) == out.end()) out.push_back(c);
      }
    }
    return out;
  }
  // Free ratings: the non-decreasing tuples of a coarse subset per edge, the smallest subset
  // size whose product exceeds the budget, then evenly thinned to it.
  std::vector<std::vector<double>> sp, tk;
  for (int k = 1;; ++k) {
    sp = Tuples(Spread(box.supply_grid, k), shape.supply_valves);
    tk = Tuples(Spread(box.tank_grid, k), shape.tank_valves);
    const bool saturated =
        k >= static_cast<int>(std::max(box.supply_grid.size(), box.tank_grid.size()));
    if (static_cast<long>(sp.size() * tk.size()) >= budget || saturated) break;
  }
  std::vector<BankCandidate> all;
  for (const auto& p : sp) {
    for (const auto& t : tk) all.push_back({p, t});
  }
  if (static_cast<int>(all.size()) <= budget) return all;
  for (int i = 0; i < budget; ++i) {
    const std::size_t j = static_cast<std::size_t>(
        std::floor((static_cast<double>(i) + 0.5) * static_cast<double>(all.size()) / budget));
    out.push_back(all[j]);
  }
  return out;
}

std::vector<CandidateScore> RankScored(const SizingEvaluator& evaluator) {
  std::vector<CandidateScore> r = evaluator.scored();
  std::stable_sort(r.begin(), r.end(), RanksBefore);
  return r;
}

int BestInCatalogue(const std::vector<CandidateScore>& ranking, const RatingCatalogue& catalogue) {
  for (std::size_t i = 0; i < ranking.size(); ++i) {
    if (InCatalogue(catalogue, ranking[i].candidate)) return static_cast<int>(i);
  }
  return -1;
}

SearchResult RunExhaustiveSearch(const BankShape& shape, const SearchBox& box,
                                 const RatingCatalogue& catalogue, int budget,
                                 SizingEvaluator* evaluator) {
  SearchResult r;
  r.method = "exhaustive";
  const std::vector<BankCandidate> candidates = ExhaustiveCandidates(shape, box, catalogue, budget);
  evaluator->Evaluate(candidates, "exhaustive");
  r.evaluated = static_cast<int>(candidates.size());
  r.interrupted = evaluator->interrupted();
  r.ranking = RankScored(*evaluator);
  r.best = BestInCatalogue(r.ranking, catalogue);
  return r;
}

SearchResult RunOptimizerSearch(const BankShape& shape, const SearchBox& box,
                                const RatingCatalogue& catalogue, int budget,
                                SizingEvaluator* evaluator) {
  SearchResult r;
  r.method = "optimizer (NLopt LN_SBPLX)";
  const int d = Dimensions(shape);
  std::vector<double> lb, ub;
  for (int i = 0; i < d; ++i) {
    const bool supply = shape.free ? i < shape.supply_valves : i == 0;
    lb.push_back(std::log(supply ? box.supply_lo : box.tank_lo));
    ub.push_back(std::log(supply ? box.supply_hi : box.tank_hi));
  }
  const int roundings = d == 2 ? 4 : 1;
  // Half the budget for the continuous phase, the rest for rounding and the catalogue polish.
  const int max_eval = std::max(1, std::min(budget - roundings, budget / 2));
  const std::size_t scored_before = evaluator->scored().size();
  auto used = [&] { return static_cast<int>(evaluator->scored().size() - scored_before); };

  struct Context {
    const BankShape* shape = nullptr;
    SizingEvaluator* evaluator = nullptr;
    int calls = 0;
    std::exception_ptr error;  // what the study threw (NLopt would turn it into its own)
    BankCandidate best;
    double best_f = INFINITY;
  } ctx;
  ctx.shape = &shape;
  ctx.evaluator = evaluator;
  auto objective = [](const std::vector<double>& y, std::vector<double>&, void* data) {
    auto* c = static_cast<Context*>(data);
    std::vector<double> q;
    for (double v : y) q.push_back(RoundToMilli(std::exp(v)));
    const BankCandidate cand = CandidateFromVariables(*c->shape, q);
    ++c->calls;
    CandidateScore s;
    try {
      s = c->evaluator->Evaluate({cand}, "optimizer").front();
    } catch (...) {
      c->error = std::current_exception();
      throw nlopt::forced_stop();
    }
    if (c->evaluator->interrupted()) throw nlopt::forced_stop();
    // The worst-case error (mm, a failed run as 100 mm), then a small share for the points
    // that miss, so that plateaus of equal worst error still lead somewhere.
    const double worst_mm =
        std::isfinite(s.worst_case_error_m) ? s.worst_case_error_m * 1e3 : 100.0;
    const double missing =
        s.points_total > 0 ? 1.0 - static_cast<double>(s.points_meeting) / s.points_total : 1.0;
    const double f = std::min(worst_mm, 100.0) + 0.01 * missing;
    if (f < c->best_f) {
      c->best_f = f;
      c->best = cand;
    }
    return f;
  };

  nlopt::opt opt(nlopt::LN_SBPLX, static_cast<unsigned>(d));
  opt.set_lower_bounds(lb);
  opt.set_upper_bounds(ub);
  opt.set_min_objective(objective, &ctx);
  opt.set_maxeval(max_eval);
  opt.set_xtol_rel(1e-3);
  std::vector<double> step, y;
  for (int i = 0; i < d; ++i) {
    step.push_back((ub[static_cast<std::size_t>(i)] - lb[static_cast<std::size_t>(i)]) / 4.0);
    y.push_back(0.5 * (lb[static_cast<std::size_t>(i)] + ub[static_cast<std::size_t>(i)]));
  }
  if (d > 2) {
    // Free ratings: start from the binary-like spread of the box (distinct valves).
    for (int e = 0; e < 2; ++e) {
      const int n = e == 0 ? shape.supply_valves : shape.tank_valves;
      const int off = e == 0 ? 0 : shape.supply_valves;
      for (int i = 0; i < n; ++i) {
        const std::size_t k = static_cast<std::size_t>(off + i);
        y[k] = lb[k] + (ub[k] - lb[k]) * (i + 1.0) / (n + 1.0);
      }
    }
  }
  opt.set_initial_step(step);
  double f = 0.0;
  try {
    opt.optimize(y, f);
  } catch (const nlopt::forced_stop&) {
  } catch (const std::runtime_error&) {
    // nlopt::roundoff_limited and the like: the best point so far stands.
  }
  if (ctx.error) std::rethrow_exception(ctx.error);
  if (!evaluator->interrupted() && std::isfinite(ctx.best_f)) {
    // Round the best continuous candidate to the catalogue.
    std::vector<BankCandidate> rounded;
    if (!shape.free) {
      const double q1p = ctx.best.supply_lpm.front(), q1t = ctx.best.tank_lpm.front();
      for (double p : Neighbours(catalogue, q1p)) {
        for (double t : Neighbours(catalogue, q1t)) {
          rounded.push_back(RoundCandidate(catalogue, CandidateFromVariables(shape, {p, t})));
        }
      }
    } else {
      rounded.push_back(RoundCandidate(catalogue, ctx.best));
    }
    evaluator->Evaluate(rounded, "rounded");
    // Polish on the catalogue grid of the box (coded banks): move Q_1 of one edge one entry up
    // or down while that ranks better and the budget lasts.
    if (!shape.free) {
      std::vector<CandidateScore> ranked = RankScored(*evaluator);
      const int start = BestInCatalogue(ranked, catalogue);
      if (start >= 0) {
        CandidateScore current = ranked[static_cast<std::size_t>(start)];
        for (bool moved = true; moved && !evaluator->interrupted() && used() < budget;) {
          moved = false;
          const std::size_t ip =
              NearestIndex(box.supply_grid, current.candidate.supply_lpm.front());
          const std::size_t it = NearestIndex(box.tank_grid, current.candidate.tank_lpm.front());
          std::vector<BankCandidate> next;
          auto add = [&](std::size_t p, std::size_t t) {
            if (p >= box.supply_grid.size() || t >= box.tank_grid.size()) return;
            const BankCandidate c = RoundCandidate(
                catalogue, CandidateFromVariables(shape, {box.supply_grid[p], box.tank_grid[t]}));
            const bool known =
                std::any_of(evaluator->scored().begin(), evaluator->scored().end(),
                            [&](const CandidateScore& k) { return k.candidate == c; });
            if (!known && std::find(next.begin(), next.end(), c) == next.end()) next.push_back(c);
          };
          add(ip + 1, it);
          add(ip - 1, it);  // wraps to a huge index at 0: skipped
          add(ip, it + 1);
          add(ip, it - 1);
          next.resize(std::min(next.size(), static_cast<std::size_t>(budget - used())));
          for (const CandidateScore& c : evaluator->Evaluate(next, "polish")) {
            if (c.complete && RanksBefore(c, current)) {
              current = c;
              moved = true;
            }
          }
          if (next.empty()) break;
        }
      }
    }
  }
  r.evaluated = used();
  r.interrupted = evaluator->interrupted();
  r.ranking = RankScored(*evaluator);
  r.best = BestInCatalogue(r.ranking, catalogue);
  return r;
}

}  // namespace digihyd
