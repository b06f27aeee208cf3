// _digihyd: the C++ part of the `digihyd` Python module (python/digihyd/__init__.py is the
// interface users see). Each call releases the GIL while it runs, so threads run simulations
// in parallel. Bad input raises digihyd.InputError (a ValueError) and a diverged run
// digihyd.SimulationDiverged (a RuntimeError), with the message the CLI prints after
// "digihyd: ".

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <memory>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "calibration/fit_choices.h"
#include "calibration/fit_report.h"
#include "calibration/rig_log.h"
#include "calibration/valve_fit.h"
#include "cli/linearize_command.h"
#include "core/config.h"
#include "core/config_overrides.h"
#include "core/version.h"
#include "mbdc/controller_config.h"
#include "sim/closed_loop.h"
#include "sim/run_config.h"
#include "sim/run_output.h"
#include "valvebank/valve_bank.h"

namespace py = pybind11;

namespace digihyd {
namespace {

// A loaded run configuration; immutable, so threads may share it.
struct PyConfig {
  std::shared_ptr<const RunConfig> run;
};

PyConfig LoadConfig(const std::string& path) {
  py::gil_scoped_release release;
  return {std::make_shared<const RunConfig>(LoadRunConfig(path))};
}

PyConfig ParseConfig(const std::string& yaml_text, const std::string& name) {
  py::gil_scoped_release release;
  return {std::make_shared<const RunConfig>(ParseRunConfig(yaml_text, name))};
}

std::vector<ConfigOverride> Overrides(const std::vector<std::string>& texts) {
  std::vector<ConfigOverride> overrides;
  for (const std::string& t : texts) overrides.push_back(ParseConfigOverride(t));
  return overrides;
}

// A file with "KEY=VALUE" overrides (sim/run_config.h): the file's own errors keep their line,
// an error about an overridden key names the override.
PyConfig LoadConfigWithOverrides(const std::string& path, const std::vector<std::string>& texts) {
  py::gil_scoped_release release;
  const std::vector<ConfigOverride> overrides = Overrides(texts);
  const RunConfig base = LoadRunConfig(path);
  return {std::make_shared<const RunConfig>(ParseRunConfig(base.yaml_text, path, overrides))};
}

// A loaded configuration with further overrides on top.
PyConfig OverrideConfig(const PyConfig& config, const std::vector<std::string>& texts) {
  py::gil_scoped_release release;
  return {std::make_shared<const RunConfig>(
      ParseRunConfig(config.run->yaml_text, config.run->source, Overrides(texts)))};
}

// A row-major vector handed to numpy without a copy: the array owns it.
py::array_t<double> RowMajorArray(std::vector<double>&& values, std::size_t cols) {
  auto* owned = new std::vector<double>(std::move(values));
  py::capsule owner(owned, [](void* p) { delete static_cast<std::vector<double>*>(p); });
  const std::size_t rows = cols == 0 ? 0 : owned->size() / cols;
  return py::array_t<double>({rows, cols}, {cols * sizeof(double), sizeof(double)}, owned->data(),
                             owner);
}

// (summary.json text, trace column names, trace rows x columns).
py::tuple Simulate(const PyConfig& config, int cycles, const std::string& out_dir) {
  RunResult r;
  std::string summary;
  {
    py::gil_scoped_release release;
    RunOptions options;
    options.cycles = cycles;
    r = RunClosedLoop(*config.run, options);
    const nlohmann::json j =
        SummaryJson(r, config.run->yaml_text, config.run->simulation.settled_cycles);
    if (!out_dir.empty()) WriteRunOutputs(r, out_dir, j);
    summary = j.dump();
  }
  const std::size_t cols = r.trace.columns.size();
  return py::make_tuple(summary, r.trace.columns, RowMajorArray(std::move(r.trace.values), cols));
}

// The JSON object of `digihyd linearize --json`.
std::string Linearize(const std::string& path, const std::string& out_dir) {
  py::gil_scoped_release release;
  LinearizeOptions options;
  options.config_path = path;
  options.json = true;
  options.out_dir = out_dir;
  std::ostringstream out;
  RunLinearize(options, out);
  return out.str();
}

// The JSON object of `digihyd fit --json`.
std::string Fit(const PyConfig& config, const std::vector<std::string>& log_paths,
                const FitChoices& choices, const std::string& out_dir) {
  py::gil_scoped_release release;
  const RunConfig& cfg = *config.run;
  if (log_paths.empty()) throw InputError("fit: give at least one rig log");
  const FitOptions fo = FitOptionsFromChoices(choices, ChoiceSpelling::kArguments);
  if (cfg.plant.valve_kind != ValveKind::kBanks) {
    throw InputError(cfg.source + ": fit needs a valve-bank configuration (valves.kind: banks)");
  }
  const FitModel model = FitModelFromConfig(cfg.plant, cfg.banks);
  std::vector<RigLog> logs;
  for (const std::string& path : log_paths) logs.push_back(ReadRigLog(path, RigLogLayoutOf(model)));
  const FitSummary summary = FitValveBanks(model, logs, fo);
  if (!out_dir.empty()) WriteFitOutputs(out_dir, summary, model);
  return FitSummaryJson(summary);
}

// The healthy flow-state table of one bank: the distinct states sorted by flow.
py::dict FlowStateTableOf(const PyConfig& config, const std::string& edge) {
  const RunConfig& cfg = *config.run;
  if (edge != "supply" && edge != "tank") {
    throw InputError("flow_state_table: edge must be 'supply' or 'tank', got '" + edge + "'");
  }
  if (cfg.plant.valve_kind != ValveKind::kBanks) {
    throw InputError(cfg.source +
                     ": flow_state_table needs a valve-bank configuration (valves.kind: banks)");
  }
  const ValveBank bank(edge == "supply" ? cfg.banks.supply_bank : cfg.banks.tank_bank);
  const FlowStateTable& table = bank.healthy_table();
  const auto entries = table.entries();
  const auto n = static_cast<py::ssize_t>(entries.size());
  py::array_t<double> k_sum(n), flow_lpm(n);
  py::array_t<std::uint32_t> code(n);
  py::array_t<int> open_valves(n), merged_codes(n);
  // Flow of each state at the bank's rating pressure drop (the first valve's).
  const double dp_n = bank.valve(0).params().rating_dp_pa;
  for (py::ssize_t i = 0; i < n; ++i) {
    const FlowState& s = entries[static_cast<std::size_t>(i)];
    k_sum.mutable_at(i) = s.k_sum;
    flow_lpm.mutable_at(i) = s.k_sum * std::sqrt(dp_n) * 6e4;
    code.mutable_at(i) = s.code;
    open_valves.mutable_at(i) = s.open_valves;
    merged_codes.mutable_at(i) = s.merged_codes;
  }
  py::dict d;
  d["k_sum"] = k_sum;
  d["flow_lpm"] = flow_lpm;
  d["code"] = code;
  d["open_valves"] = open_valves;
  d["merged_codes"] = merged_codes;
  d["rating_dp_pa"] = dp_n;
  d["valve_count"] = bank.valve_count();
  d["resolution"] = table.resolution();
  return d;
}

}  // namespace
}  // namespace digihyd

PYBIND11_MODULE(_digihyd, m) {
  using digihyd::PyConfig;
  m.doc() = "C++ part of the digihyd module; use `import digihyd`.";
  m.attr("__version__") = digihyd::VersionString();
  py::register_exception<digihyd::InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception<digihyd::SimulationDiverged>(m, "SimulationDiverged", PyExc_RuntimeError);

  py::class_<PyConfig>(m, "Config")
      .def_property_readonly("source", [](const PyConfig& c) { return c.run->source; })
      .def_property_readonly("yaml", [](const PyConfig& c) { return c.run->yaml_text; })
      .def_property_readonly(
          "valve_kind",
          [](const PyConfig& c) {
            return c.run->plant.valve_kind == digihyd::ValveKind::kBanks ? "banks" : "proportional";
          })
      .def_property_readonly(
          "controller",
          [](const PyConfig& c) {
            return std::string(digihyd::ControllerKindName(c.run->controller.kind));
          })
      .def_property_readonly("cycles", [](const PyConfig& c) { return c.run->simulation.cycles; })
      .def_property_readonly("rpm", [](const PyConfig& c) { return c.run->engine.rpm; })
      .def("__repr__", [](const PyConfig& c) { return "<digihyd.Config " + c.run->source + ">"; });

  m.def("load_config", &digihyd::LoadConfig, py::arg("path"));
  m.def("parse_config", &digihyd::ParseConfig, py::arg("yaml_text"), py::arg("name"));
  m.def("load_config_with_overrides", &digihyd::LoadConfigWithOverrides, py::arg("path"),
        py::arg("overrides"));
  m.def("override_config", &digihyd::OverrideConfig, py::arg("config"), py::arg("overrides"));
  m.def("simulate", &digihyd::Simulate, py::arg("config"), py::arg("cycles"), py::arg("out_dir"));
  m.def("linearize", &digihyd::Linearize, py::arg("path"), py::arg("out_dir"));
  m.def(
      "fit",
      [](const digihyd::PyConfig& config, const std::vector<std::string>& logs,
         const std::string& loss, double loss_scale, bool fit_dead_volume,
         bool fit_transition_pressure, bool ideal_sensor, const std::string& opening_shape,
         bool equation_error_only, int threads, const std::vector<std::string>& share,
         const std::string& out_dir) {
        digihyd::FitChoices c;
        c.loss = loss;
        c.loss_scale = loss_scale;
        c.fit_dead_volume = fit_dead_volume;
        c.fit_transition_pressure = fit_transition_pressure;
        c.ideal_sensor = ideal_sensor;
        c.opening_shape = opening_shape;
        c.equation_error_only = equation_error_only;
        c.threads = threads;
        c.share = share;
        return digihyd::Fit(config, logs, c, out_dir);
      },
      py::arg("config"), py::arg("logs"), py::arg("loss"), py::arg("loss_scale"),
      py::arg("fit_dead_volume"), py::arg("fit_transition_pressure"), py::arg("ideal_sensor"),
      py::arg("opening_shape"), py::arg("equation_error_only"), py::arg("threads"),
      py::arg("share"), py::arg("out_dir"));
  m.def("flow_state_table", &digihyd::FlowStateTableOf, py::arg("config"), py::arg("edge"));
}
