#include "sim/variability.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/units.h"

namespace digihyd {

VariabilityParams DefaultNoise(std::uint64_t seed) {
  VariabilityParams p;
  p.position_noise_m = 5e-6;
  p.pressure_noise_pa = 20e3;
  p.cylinder_pressure_variation = 0.03;
  p.supply_variation_pa = 0.1e6;
  p.supply_ripple_pa = 0.2e6;
  p.supply_ripple_hz = 225.0;
  p.seed = seed;
  return p;
}

VariabilityParams LoadNoiseSection(const ConfigNode& n, double position_noise_m,
                                   double pressure_noise_pa, std::uint64_t seed) {
  const std::string level = n.Choice("level", "none", {"none", "default"});
  const std::uint64_t s =
      static_cast<std::uint64_t>(n.Integer("seed", static_cast<int>(seed), 0, 2147483647));
  VariabilityParams d;
  if (level == "default") {
    d = DefaultNoise(s);
  } else {
    d.position_noise_m = position_noise_m;
    d.pressure_noise_pa = pressure_noise_pa;
    d.seed = s;
  }
  const Range nn = Range::NonNegative();
  VariabilityParams p = d;
  p.position_noise_m = n.Number("position_um", d.position_noise_m * 1e6, nn) * 1e-6;
  p.pressure_noise_pa = n.Number("pressure_kpa", d.pressure_noise_pa * 1e-3, nn) * 1e3;
  p.cylinder_pressure_variation =
      n.Number("cylinder_pressure_variation", d.cylinder_pressure_variation, {0.0, 0.5});
  p.supply_variation_pa =
      n.Number("supply_variation_mpa", d.supply_variation_pa * 1e-6, {0.0, 5.0}) * 1e6;
  p.supply_ripple_pa = n.Number("supply_ripple_mpa", d.supply_ripple_pa * 1e-6, {0.0, 5.0}) * 1e6;
  p.supply_ripple_hz = n.Number("supply_ripple_hz", d.supply_ripple_hz, {0.1, 100000.0});
  return p;
}

RunVariability::RunVariability(const VariabilityParams& params, const PlantParams& plant,
                               const CylinderPressureTable& cylinder_pressure)
    : params_(params),
      plant_params_(plant),
      nominal_table_(cylinder_pressure),
      cycle_table_(cylinder_pressure),
      sensor_rng_(params.seed),
      cycle_rng_(params.seed ^ 0x9e3779b97f4a7c15ULL),
      supply_pa_(plant.supply.set_pressure_pa) {
  std::uniform_real_distribution<double> phase(0.0, 2.0 * units::kPi);
  ripple_phase_ = phase(cycle_rng_);
}

void RunVariability::Rebuild(double set_pressure_pa, ActuatorPlant* plant) const {
  PlantParams p = plant_params_;
  const SupplyParams& nominal = plant_params_.supply;
  // The setting moves; the accumulator's gas charge and the relief valve do not.
  p.supply.set_pressure_pa = set_pressure_pa;
  p.supply.accumulator_precharge_ratio = nominal.PrechargePressurePa() / set_pressure_pa;
  p.supply.relief_crack_offset_pa = nominal.ReliefCrackPressurePa() - set_pressure_pa;
  *plant = ActuatorPlant(p, cycle_table_);
}

void RunVariability::BeginCycle(ActuatorPlant* plant) {
  if (!params_.VariesPlant()) return;
  // Both draws every cycle, so that one source's setting does not shift the other's sequence.
  const double n_load = normal_(cycle_rng_);
  const double n_supply = normal_(cycle_rng_);
  load_scale_ = std::max(0.0, 1.0 + params_.cylinder_pressure_variation * n_load);
  supply_pa_ = plant_params_.supply.set_pressure_pa + params_.supply_variation_pa * n_supply;
  if (params_.cylinder_pressure_variation > 0.0) {
    const double port = nominal_table_.PortPressurePa();
    std::vector<double> theta = nominal_table_.ThetaDeg();
    std::vector<double> p = nominal_table_.PressuresPa();
    if (theta.size() > 1 && theta.back() >= theta.front() + 720.0 - 1e-9) {
      theta.pop_back();  // the periodic closure point (added again by the table)
      p.pop_back();
    }
    for (double& v : p) v = std::max(1.0, port + load_scale_ * (v - port));
    cycle_table_ = CylinderPressureTable(std::move(theta), std::move(p), port);
  }
  Rebuild(supply_pa_, plant);
}

double RunVariability::SupplyRipplePa(double t) const {
  if (!(params_.supply_ripple_pa > 0.0)) return 0.0;
  return params_.supply_ripple_pa *
         std::sin(2.0 * units::kPi * params_.supply_ripple_hz * t + ripple_phase_);
}

}  // namespace digihyd
