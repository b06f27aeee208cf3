#pragma once
// Loaders for the valve-bank part of the `valves` section (config-schema.md):
//
//   valves:
//     supply_bank: {coding: binary|fibonacci|equal|custom, count: 3, first_rating_lpm: 2.5,
//                   ratings_lpm: [...] (custom), fibonacci_variant: one_two|one_one,
//                   rating_dp_mpa: 0.5, delay_on_ms: 0.5, transition_on_ms: 0.5,
//                   delay_off_ms: 0.5, transition_off_ms: 0.5, leakage_lpm_per_mpa: 0,
//                   ramp: linear|smooth, rated_switching_cycles: 1e9, merge_tolerance: 1e-6}
//     tank_bank:   {... same keys; default binary 4.5, 9, 18 L/min at 0.5 MPa}
//     faults: [{edge: supply|tank, valve: 1-based index, kind: stuck_closed|stuck_open|degraded,
//               factor: 0.5 (degraded only), at_s: 0}]
//
// Defaults: the default 3+3 binary bank, P->A 2.5/5/10 and A->T 4.5/9/18 L/min at 0.5 MPa,
// 0.5 ms delays and transitions, no leakage, no faults.
// Bad input: ConfigError naming file, line and key.

#include "core/config.h"
#include "valvebank/valve_bank.h"

namespace digihyd {

struct ValveBanksConfig {
  ValveBankParams supply_bank;  // P->A
  ValveBankParams tank_bank;    // A->T
};

// The built-in defaults (as if the keys were absent).
ValveBanksConfig DefaultValveBanksConfig();

// One bank section (e.g. valves.supply_bank) on top of `defaults`. Reads every key.
ValveBankParams LoadValveBankSection(const ConfigNode& bank, const ValveBankParams& defaults);

// valves.supply_bank, valves.tank_bank and valves.faults. The faults go into each bank's
// scheduled_faults. Neither calls Finish() (the composer does, on the root).
ValveBanksConfig LoadValveBanks(const ConfigNode& root);  // reads root.valves
ValveBanksConfig LoadValveBanksFromValvesSection(const ConfigNode& valves);

}  // namespace digihyd
