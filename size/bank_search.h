#pragma once
// The search over candidate banks of one shape nP+nT (valve-banks.md §3 "Search"):
//
//   decision variables  coded banks (binary, fibonacci, equal): Q_1 of each edge (2 variables);
//                       free: every valve's rating (nP + nT variables, each edge kept sorted)
//   box                 per edge, the smallest ratings whose coded bank installs 0.4x to 3x the
//                       reference edge's flow (shipped 3+3: P->A 17.5, A->T 31.5 L/min); a free
//                       edge's valves lie between the smallest Q_1 and the largest valve of the
//                       binary bank in that box; catalogue entries in the box are the grid
//
// Exhaustive (the baseline): a coarse grid of catalogue values in the box, about budget^(1/d)
// per variable evenly spaced (log), at most `budget` candidates.
// Optimizer (the efficient path): NLopt's Subplex (LN_SBPLX, derivative-free, deterministic) on
// the log of the continuous variables within the box, starting at the box's geometric centre,
// ratings rounded to 0.001 L/min so that a resumed study proposes the same candidates, with half
// the budget. Then the best continuous candidate is rounded to the catalogue (every floor/ceil
// rounding of Q_1 per edge for coded banks, the nearest entry per valve for free ones), and for
// coded banks polished on the catalogue grid: Q_1 of one edge one entry up or down while that
// ranks better, until the budget is spent. `budget` caps the distinct candidates evaluated.

#include <string>
#include <vector>

#include "size/bank_candidate.h"
#include "size/sizing_study.h"

namespace digihyd {

struct BankShape {
  int supply_valves = 3, tank_valves = 3;
  bool free = false;  // free ratings, else `scheme`
  CodingScheme scheme = CodingScheme::kBinary;
};
// "3+3" (each 1..8); throws InputError otherwise.
BankShape ParseBankShape(const std::string& text, const std::string& coding);

struct SearchBox {
  // Per edge: the catalogue values the grid takes, and the continuous bounds [L/min].
  std::vector<double> supply_grid, tank_grid;
  double supply_lo = 0, supply_hi = 0, tank_lo = 0, tank_hi = 0;
};
// Throws InputError when the catalogue has no value in an edge's box.
SearchBox MakeSearchBox(const BankShape& shape, const RatingCatalogue& catalogue);

// The candidate of the variables: coded (Q1_P, Q1_T) or free (ratings, sorted per edge).
BankCandidate CandidateFromVariables(const BankShape& shape, const std::vector<double>& lpm);

// Each candidate's ratings rounded to the catalogue (a coded bank's Q_1 * m_i need not be one).
std::vector<BankCandidate> ExhaustiveCandidates(const BankShape& shape, const SearchBox& box,
                                                const RatingCatalogue& catalogue, int budget);

struct SearchResult {
  std::vector<CandidateScore> ranking;  // every scored candidate, best first
  int best = -1;      // index in ranking of the best candidate whose ratings are catalogue values
  int evaluated = 0;  // candidates evaluated in this search
  bool interrupted = false;
  std::string method;  // "exhaustive" | "optimizer (NLopt LN_SBPLX)"
};

SearchResult RunExhaustiveSearch(const BankShape& shape, const SearchBox& box,
                                 const RatingCatalogue& catalogue, int budget,
                                 SizingEvaluator* evaluator);
SearchResult RunOptimizerSearch(const BankShape& shape, const SearchBox& box,
                                const RatingCatalogue& catalogue, int budget,
                                SizingEvaluator* evaluator);

// Every candidate the evaluator scored, best first (RanksBefore).
std::vector<CandidateScore> RankScored(const SizingEvaluator& evaluator);
// Index of the first candidate of `ranking` whose ratings are all catalogue values; -1: none.
int BestInCatalogue(const std::vector<CandidateScore>& ranking, const RatingCatalogue& catalogue);

}  // namespace digihyd
