#include "valvebank/bank_config.h"

#include <climits>
#include <string>

#include "core/units.h"

namespace digihyd {

namespace {

// Leakage conductance: L/min per MPa of pressure drop -> m^3/s/Pa.
constexpr double kM3sPerPaPerLpmPerMpa = units::kM3sPerLpm / units::kPaPerMPa;

CodingScheme SchemeFromName(const std::string& name) {
  if (name == "binary") return CodingScheme::kBinary;
  if (name == "fibonacci") return CodingScheme::kFibonacci;
  if (name == "equal") return CodingScheme::kEqual;
  return CodingScheme::kCustom;  // Choice() has already rejected anything else
}

ValveBankParams DefaultBank(double first_rating_lpm) {
  BankCoding coding;
  coding.scheme = CodingScheme::kBinary;
  coding.count = 3;
  coding.first_rating_m3s = units::Lpm(first_rating_lpm);
  return MakeValveBankParams(coding, OnOffValveParams{});
}

ValveFault FaultFromName(const std::string& name) {
  if (name == "stuck_closed") return ValveFault::kStuckClosed;
  if (name == "stuck_open") return ValveFault::kStuckOpen;
  return ValveFault::kDegraded;
}

}  // namespace

ValveBanksConfig DefaultValveBanksConfig() {
  ValveBanksConfig c;
  c.supply_bank = DefaultBank(2.5);  // P->A 2.5, 5, 10 L/min at 0.5 MPa
  c.tank_bank = DefaultBank(4.5);    // A->T 4.5, 9, 18 L/min at 0.5 MPa
  return c;
}

ValveBankParams LoadValveBankSection(const ConfigNode& bank, const ValveBankParams& defaults) {
  const BankCoding& dc = defaults.coding;
  const OnOffValveParams dv = defaults.valves.empty() ? OnOffValveParams{} : defaults.valves[0];

  BankCoding coding = dc;
  coding.scheme = SchemeFromName(bank.Choice("coding", std::string(CodingSchemeName(dc.scheme)),
                                             {"binary", "fibonacci", "equal", "custom"}));
  coding.fibonacci = bank.Choice("fibonacci_variant",
                                 dc.fibonacci == FibonacciVariant::kOneOne ? "one_one" : "one_two",
                                 {"one_two", "one_one"}) == "one_one"
                         ? FibonacciVariant::kOneOne
                         : FibonacciVariant::kOneTwo;
  const bool has_count = bank.Has("count");
  coding.count = bank.Integer("count", dc.count, 1, kMaxBankValves);
  const bool has_first = bank.Has("first_rating_lpm");
  coding.first_rating_m3s = units::Lpm(
      bank.Number("first_rating_lpm", units::ToLpm(dc.first_rating_m3s), Range::Positive()));

  const bool has_ratings = bank.Has("ratings_lpm");
  std::vector<double> default_ratings_lpm;
  if (dc.scheme == CodingScheme::kCustom) {
    for (double q : dc.custom_ratings_m3s) default_ratings_lpm.push_back(units::ToLpm(q));
  }
  const std::vector<double> ratings_lpm =
      bank.NumberList("ratings_lpm", default_ratings_lpm, Range::Positive());
  if (coding.scheme == CodingScheme::kCustom) {
    if (has_first) {
      bank.Fail("first_rating_lpm",
                "no first_rating_lpm with coding: custom (the ratings come from ratings_lpm)");
    }
    if (ratings_lpm.empty()) {
      bank.Fail("ratings_lpm", "a list of 1.." + std::to_string(kMaxBankValves) +
                                   " ratings in L/min for coding: custom");
    }
    if (ratings_lpm.size() > static_cast<std::size_t>(kMaxBankValves)) {
      bank.Fail("ratings_lpm", "at most " + std::to_string(kMaxBankValves) + " ratings, got " +
                                   std::to_string(ratings_lpm.size()));
    }
    if (has_count && ratings_lpm.size() != static_cast<std::size_t>(coding.count)) {
      bank.Fail("ratings_lpm", "one rating per valve (count: " + std::to_string(coding.count) +
                                   "), got " + std::to_string(ratings_lpm.size()) + " ratings");
    }
    coding.count = static_cast<int>(ratings_lpm.size());
    coding.custom_ratings_m3s.clear();
    for (double q : ratings_lpm) coding.custom_ratings_m3s.push_back(units::Lpm(q));
  } else {
    if (has_ratings) {
      bank.Fail("ratings_lpm", "no ratings_lpm unless coding: custom (coding is " +
                                   std::string(CodingSchemeName(coding.scheme)) + ")");
    }
    coding.custom_ratings_m3s.clear();
  }

  OnOffValveParams v = dv;
  v.rating_dp_pa =
      units::MPa(bank.Number("rating_dp_mpa", units::ToMPa(dv.rating_dp_pa), Range::Positive()));
  v.delay_on_s =
      units::Ms(bank.Number("delay_on_ms", units::ToMs(dv.delay_on_s), Range::NonNegative()));
  v.transition_on_s = units::Ms(
      bank.Number("transition_on_ms", units::ToMs(dv.transition_on_s), Range::NonNegative()));
  v.delay_off_s =
      units::Ms(bank.Number("delay_off_ms", units::ToMs(dv.delay_off_s), Range::NonNegative()));
  v.transition_off_s = units::Ms(
      bank.Number("transition_off_ms", units::ToMs(dv.transition_off_s), Range::NonNegative()));
  v.leakage_m3s_per_pa =
      kM3sPerPaPerLpmPerMpa * bank.Number("leakage_lpm_per_mpa",
                                          dv.leakage_m3s_per_pa / kM3sPerPaPerLpmPerMpa,
                                          Range::NonNegative());
  v.ramp = bank.Choice("ramp", dv.ramp == ValveRamp::kSmooth ? "smooth" : "linear",
                       {"linear", "smooth"}) == "smooth"
               ? ValveRamp::kSmooth
               : ValveRamp::kLinear;
  v.rated_switching_cycles =
      bank.Number("rated_switching_cycles", dv.rated_switching_cycles, Range::Positive());
  const double merge_tolerance =
      bank.Number("merge_tolerance", defaults.merge_tolerance, Range{0.0, 0.5});

  ValveBankParams p = MakeValveBankParams(coding, v);
  p.merge_tolerance = merge_tolerance;
  p.scheduled_faults = defaults.scheduled_faults;
  return p;
}

ValveBanksConfig LoadValveBanksFromValvesSection(const ConfigNode& valves) {
  const ValveBanksConfig defaults = DefaultValveBanksConfig();
  ValveBanksConfig c;
  c.supply_bank = LoadValveBankSection(valves.Section("supply_bank"), defaults.supply_bank);
  c.tank_bank = LoadValveBankSection(valves.Section("tank_bank"), defaults.tank_bank);
  if (!valves.Has("faults")) return c;
  for (const ConfigNode& f : valves.SectionList("faults")) {
    if (!f.Has("edge")) f.Fail("edge", "the edge of the faulty valve: supply or tank");
    const bool supply = f.Choice("edge", "supply", {"supply", "tank"}) == "supply";
    ValveBankParams& bank = supply ? c.supply_bank : c.tank_bank;
    const int n = static_cast<int>(bank.valves.size());
    if (!f.Has("valve")) {
      f.Fail("valve", "the 1-based index of the faulty valve (1.." + std::to_string(n) + ")");
    }
    const int valve = f.Integer("valve", 1, INT_MIN, INT_MAX);
    if (valve < 1 || valve > n) {
      f.Fail("valve", "a 1-based valve index of the " + std::string(supply ? "supply" : "tank") +
                          " bank (1.." + std::to_string(n) + ")");
    }
    if (!f.Has("kind")) f.Fail("kind", "stuck_closed, stuck_open or degraded");
    ScheduledValveFault fault;
    fault.valve = valve - 1;
    fault.kind =
        FaultFromName(f.Choice("kind", "stuck_closed", {"stuck_closed", "stuck_open", "degraded"}));
    if (fault.kind == ValveFault::kDegraded) {
      if (!f.Has("factor")) f.Fail("factor", "the K multiplier (>= 0) of a degraded valve");
      fault.factor = f.Number("factor", 1.0, Range::NonNegative());
    } else if (f.Has("factor")) {
      f.Number("factor", 1.0);
      f.Fail("factor", "no factor unless kind: degraded");
    }
    fault.at_s = f.Number("at_s", 0.0, Range::NonNegative());
    bank.scheduled_faults.push_back(fault);
  }
  return c;
}

ValveBanksConfig LoadValveBanks(const ConfigNode& root) {
  return LoadValveBanksFromValvesSection(root.Section("valves"));
}

}  // namespace digihyd
