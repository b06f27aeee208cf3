#pragma once
// Reports of a valve-bank fit: the text table, the JSON object of `digihyd fit --json`, the
// YAML fragment for the simulator configuration's `valves` section, and the output folder.
//
// JSON: {valves: [{edge: "P"|"T", index (1-based), rating_lpm, rating_dp_mpa, rating_lpm_sigma,
//        delay_on_s, transition_on_s, delay_off_s, transition_off_s, ..._sigma}],
//        bulk_modulus_per_log, bulk_modulus_pa (the first log's or the shared one),
//        bulk_modulus_pa_sigma, logs: [{file, bulk_modulus_pa, bulk_modulus_pa_sigma[_sandwich],
//        samples_used, residual_rms, noise_floor_pa, quiet_samples}], samples_used,
//        samples_discounted, residual_rms, residual_unit, ...}. Unknown sigmas are null.
//
// YAML: valves: {kind: banks, supply_bank: {coding: custom, ratings_lpm: [...], rating_dp_mpa,
//        delay_on_ms, transition_on_ms, delay_off_ms, transition_off_ms, ramp}, tank_bank: ...}.
// The bank sections carry one set of switching times per bank (valvebank/bank_config.h); the
// fragment gives the median over the bank's valves and lists the per-valve times in comments.

#include <string>
#include <vector>

#include "calibration/valve_fit.h"

namespace digihyd {

// "model mismatch: residual 5.6x the noise floor, estimates biased; see residuals.png; largest
// residuals at ..." when FitSummary::model_mismatch, else empty.
std::string ModelMismatchWarning(const FitSummary& summary);
std::string FitSummaryTable(const FitSummary& summary);
std::string FitSummaryJson(const FitSummary& summary, int indent = 2);
std::string FitYamlFragment(const FitSummary& summary, const FitModel& model);

struct FitOutputFiles {
  std::vector<std::string> files;  // written, relative to the folder
  bool plot_written = false;
  std::string plot_message;  // why the plot was skipped
};

// Writes fit.json, valves_fit.yaml, fit_table.txt, residuals.csv and (with gnuplot)
// residuals.png into `out_dir`, all or nothing (core/staging_dir.h: a temporary sibling folder
// swapped into place; an existing folder is replaced). Throws InputError when the folder cannot
// be written.
FitOutputFiles WriteFitOutputs(const std::string& out_dir, const FitSummary& summary,
                               const FitModel& model);

}  // namespace digihyd
