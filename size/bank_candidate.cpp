#include "size/bank_candidate.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "core/config.h"
#include "valvebank/flow_state_table.h"

namespace digihyd {

namespace {

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::string JoinNumbers(const std::vector<double>& v, const char* sep) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += fmt::format("{}{}", i ? sep : "", v[i]);
  return s;
}

// A positive finite number, the whole text.
bool ParsePositive(const std::string& text, double* out) {
  const std::string t = Trim(text);
  if (t.empty()) return false;
  std::size_t used = 0;
  try {
    *out = std::stod(t, &used);
  } catch (const std::exception&) {
    return false;
  }
  return used == t.size() && std::isfinite(*out) && *out > 0.0;
}

}  // namespace

std::string CandidateId(const BankCandidate& c) {
  return "P=" + JoinNumbers(c.supply_lpm, ",") + ";T=" + JoinNumbers(c.tank_lpm, ",");
}

BankCandidate ParseCandidate(const std::string& text) {
  const std::string expected = "expected \"P=Q1,Q2,...;T=Q1,Q2,...\" (L/min at the rating dp)";
  BankCandidate c;
  bool has_p = false, has_t = false;
  std::stringstream edges(text);
  std::string edge;
  while (std::getline(edges, edge, ';')) {
    edge = Trim(edge);
    const auto eq = edge.find('=');
    const std::string name = eq == std::string::npos ? edge : Trim(edge.substr(0, eq));
    if (eq == std::string::npos || (name != "P" && name != "T")) {
      throw InputError(fmt::format("bank '{}': '{}' is not an edge: {}", text, edge, expected));
    }
    std::vector<double>& ratings = name == "P" ? c.supply_lpm : c.tank_lpm;
    bool& seen = name == "P" ? has_p : has_t;
    if (seen) throw InputError(fmt::format("bank '{}': edge {} given twice", text, name));
    seen = true;
    std::stringstream values(edge.substr(eq + 1));
    std::string v;
    while (std::getline(values, v, ',')) {
      double q = 0.0;
      if (!ParsePositive(v, &q)) {
        throw InputError(fmt::format("bank '{}': edge {}: '{}' is not a positive rating in L/min",
                                     text, name, Trim(v)));
      }
      ratings.push_back(q);
    }
    if (ratings.empty() || ratings.size() > static_cast<std::size_t>(kMaxBankValves)) {
      throw InputError(fmt::format("bank '{}': edge {} needs 1..{} ratings, got {}", text, name,
                                   kMaxBankValves, ratings.size()));
    }
    std::sort(ratings.begin(), ratings.end());
  }
  if (!has_p || !has_t) {
    throw InputError(fmt::format("bank '{}': both edges are needed: {}", text, expected));
  }
  return c;
}

namespace {

// One bank section as a YAML flow mapping: the ratings, and the timing of the base's first valve.
std::string BankSection(const std::vector<double>& ratings_lpm, const ValveBankParams& base) {
  const OnOffValveParams v = base.valves.empty() ? OnOffValveParams{} : base.valves[0];
  constexpr double kM3sPerPaPerLpmPerMpa = units::kM3sPerLpm / units::kPaPerMPa;
  return fmt::format(
      "{{coding: custom, ratings_lpm: [{}], rating_dp_mpa: {}, delay_on_ms: {}, "
      "transition_on_ms: {}, delay_off_ms: {}, transition_off_ms: {}, leakage_lpm_per_mpa: {}, "
      "ramp: {}, rated_switching_cycles: {}, merge_tolerance: {}}}",
      JoinNumbers(ratings_lpm, ", "), units::ToMPa(v.rating_dp_pa), units::ToMs(v.delay_on_s),
      units::ToMs(v.transition_on_s), units::ToMs(v.delay_off_s), units::ToMs(v.transition_off_s),
      v.leakage_m3s_per_pa / kM3sPerPaPerLpmPerMpa,
      v.ramp == ValveRamp::kSmooth ? "smooth" : "linear", v.rated_switching_cycles,
      base.merge_tolerance);
}

}  // namespace

std::vector<ConfigOverride> CandidateOverrides(const BankCandidate& c,
                                               const ValveBanksConfig& base) {
  return {{"valves.supply_bank", BankSection(c.supply_lpm, base.supply_bank)},
          {"valves.tank_bank", BankSection(c.tank_lpm, base.tank_bank)}};
}

double InstalledFlowLpm(const std::vector<double>& ratings_lpm) {
  double s = 0.0;
  for (double q : ratings_lpm) s += q;
  return s;
}

EdgeFlowStates FlowStatesOfEdge(const std::vector<double>& ratings_lpm) {
  // K is proportional to the rating (equal rating dp on an edge), so the table of the ratings
  // has the states and relative gaps of the table of the K.
  const FlowStateTable table(ratings_lpm);
  EdgeFlowStates e;
  e.distinct_states = table.distinct_state_count();
  e.resolution = table.resolution();
  e.installed_lpm = table.full_k();
  const auto entries = table.entries();
  e.smallest_step_lpm = entries.size() > 1 ? INFINITY : 0.0;
  for (std::size_t i = 1; i < entries.size(); ++i) {
    e.smallest_step_lpm = std::min(e.smallest_step_lpm, entries[i].k_sum - entries[i - 1].k_sum);
  }
  return e;
}

std::vector<double> CodedRatingsLpm(CodingScheme scheme, int count, double first_rating_lpm) {
  std::vector<double> r;
  for (double m : CodingMultiples(scheme, count)) r.push_back(first_rating_lpm * m);
  return r;
}

RatingCatalogue DefaultCatalogue() {
  // ISO 3 R20 preferred numbers, 1 .. 40.
  return {
      "default (R20 series, 1 - 40 L/min)",
      {1,   1.12, 1.25, 1.4, 1.6,  1.8,  2,  2.24, 2.5, 2.8, 3.15, 3.55, 4,  4.5,  5,    5.6, 6.3,
       7.1, 8,    9,    10,  11.2, 12.5, 14, 16,   18,  20,  22.4, 25,   28, 31.5, 35.5, 40}};
}

RatingCatalogue ReadCatalogueFile(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw InputError(fmt::format("{}: cannot read the catalogue file", path));
  RatingCatalogue c;
  c.name = path;
  std::string line;
  int n = 0;
  while (std::getline(f, line)) {
    ++n;
    const std::string text = Trim(line.substr(0, line.find('#')));
    if (text.empty()) continue;
    double q = 0.0;
    if (!ParsePositive(text, &q)) {
      throw InputError(fmt::format("{}:{}: '{}' is not a positive rating in L/min (one per line)",
                                   path, n, text));
    }
    if (std::find(c.ratings_lpm.begin(), c.ratings_lpm.end(), q) != c.ratings_lpm.end()) {
      throw InputError(fmt::format("{}:{}: rating {} L/min given twice", path, n, q));
    }
    c.ratings_lpm.push_back(q);
  }
  if (c.ratings_lpm.empty()) {
    throw InputError(fmt::format("{}: no ratings (one rating in L/min per line)", path));
  }
  std::sort(c.ratings_lpm.begin(), c.ratings_lpm.end());
  return c;
}

double RoundToCatalogue(const RatingCatalogue& catalogue, double lpm) {
  double best = catalogue.ratings_lpm.front();
  for (double q : catalogue.ratings_lpm) {
    if (std::abs(std::log(q / lpm)) < std::abs(std::log(best / lpm))) best = q;
  }
  return best;
}

BankCandidate RoundCandidate(const RatingCatalogue& catalogue, const BankCandidate& c) {
  BankCandidate r;
  for (double q : c.supply_lpm) r.supply_lpm.push_back(RoundToCatalogue(catalogue, q));
  for (double q : c.tank_lpm) r.tank_lpm.push_back(RoundToCatalogue(catalogue, q));
  std::sort(r.supply_lpm.begin(), r.supply_lpm.end());
  std::sort(r.tank_lpm.begin(), r.tank_lpm.end());
  return r;
}

}  // namespace digihyd
