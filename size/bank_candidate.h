#pragma once
// One candidate of a sizing study (valve-banks.md §3): the ratings of the nP supply (P->A) and
// nT tank (A->T) valves, in L/min at the configuration's rating pressure drop (0.5 MPa in the
// shipped configurations). A candidate becomes a set of configuration overrides
// (core/config_overrides.h) on the base configuration:
//
//   valves.supply_bank={coding: custom, ratings_lpm: [2.5, 5, 10], rating_dp_mpa: 0.5,
//                       delay_on_ms: 0.5, ...}
//   valves.tank_bank={coding: custom, ratings_lpm: [4.5, 9, 18], ...}
//
// Each section is replaced whole (so a base's first_rating_lpm or count does not clash with
// coding: custom), and carries the base's own valve timing, leakage, ramp and rated cycles.
//
// Its flow-state properties per edge (valvebank/flow_state_table.h) are those the report shows:
// the number of distinct states and the resolution (largest gap relative to full flow).

#include <string>
#include <vector>

#include "core/config_overrides.h"
#include "valvebank/bank_config.h"
#include "valvebank/coding.h"

namespace digihyd {

struct BankCandidate {
  std::vector<double> supply_lpm;  // ascending
  std::vector<double> tank_lpm;    // ascending
  bool operator==(const BankCandidate&) const = default;
  bool operator<(const BankCandidate& o) const {
    return supply_lpm != o.supply_lpm ? supply_lpm < o.supply_lpm : tank_lpm < o.tank_lpm;
  }
};

// "P=2.5,5,10;T=4.5,9,18" (shortest round-trip numbers): the --evaluate syntax and the
// candidate's part of a study job id.
std::string CandidateId(const BankCandidate& c);
// Parses CandidateId's form (whitespace allowed, either edge first). Throws InputError naming
// what is wrong: a missing edge, a rating that is not a positive number, more than 8 valves.
BankCandidate ParseCandidate(const std::string& text);

// The overrides that install the candidate's banks into a configuration whose banks are `base`
// (its valve timing is kept; see above).
std::vector<ConfigOverride> CandidateOverrides(const BankCandidate& c,
                                               const ValveBanksConfig& base);

// Sum of the ratings of one edge [L/min at the rating dp].
double InstalledFlowLpm(const std::vector<double>& ratings_lpm);

struct EdgeFlowStates {
  int distinct_states = 0;
  double resolution = 1.0;         // largest gap / full flow (flow_state_table.h)
  double smallest_step_lpm = 0.0;  // smallest gap between neighbouring states
  double installed_lpm = 0.0;      // full flow
};
EdgeFlowStates FlowStatesOfEdge(const std::vector<double>& ratings_lpm);

// Ratings from a coding and the smallest rating (valvebank/coding.h), in L/min.
std::vector<double> CodedRatingsLpm(CodingScheme scheme, int count, double first_rating_lpm);

// A catalogue of available valve ratings [L/min at the rating dp], ascending and distinct.
struct RatingCatalogue {
  std::string name;  // "default (R20 series 1 - 40 L/min)" or the file
  std::vector<double> ratings_lpm;
};
// The preferred-number series R20 (ISO 3, ratio 10^(1/20)) from 1 to 40 L/min, rounded as
// usual (1, 1.12, 1.25, 1.4, 1.6, 1.8, 2, 2.24, 2.5, 2.8, 3.15, 3.55, 4, 4.5, 5, 5.6, 6.3, 7.1,
// 8, 9, 10, ...): it holds the default bank's 2.5/5/10 and 4.5/9/18 and doubles every 6 steps.
RatingCatalogue DefaultCatalogue();
// A text file with one rating per line (L/min; '#' starts a comment; blank lines skipped).
// Throws InputError (FILE:LINE: ...) for a value that is not a positive number, a repeated
// value, or a file without ratings.
RatingCatalogue ReadCatalogueFile(const std::string& path);
// The catalogue entry nearest to `lpm` on a log scale.
double RoundToCatalogue(const RatingCatalogue& catalogue, double lpm);
// Every rating of the candidate rounded to the catalogue (then sorted).
BankCandidate RoundCandidate(const RatingCatalogue& catalogue, const BankCandidate& c);

}  // namespace digihyd
