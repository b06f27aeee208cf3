// Cost of the plant derivative, one RK4 step and one open-loop engine cycle (133 ms at 900 rpm
// with the default 10 us step).

#include <benchmark/benchmark.h>

#include "core/cylinder_pressure.h"
#include "plant/actuator_plant.h"
#include "plant/integrator.h"

namespace digihyd {
namespace {

ActuatorPlant MakePlant() {
  return ActuatorPlant(PlantParams{}, CylinderPressureTable::Generate({}, EngineGeometry{}));
}

// A mid-stroke state: both edges' series solves, the pipes and the contacts are all active.
StateVector MidStroke(const ActuatorPlant& plant) {
  StateVector x = plant.EquilibriumState();
  x[kYa] = 0.008;
  x[kYv] = 0.00799;
  x[kVa] = 3.0;
  x[kVv] = 3.0;
  x[kPa] = 12e6;
  x[kPrail] = x[kPb] = 24.5e6;
  x[kPtank] = 0.2e6;
  x[kSpoolX] = 0.6;
  return x;
}

void BM_PlantDerivative(benchmark::State& state) {
  const ActuatorPlant plant = MakePlant();
  const StateVector x = MidStroke(plant);
  PlantInput u;
  u.spool_demand = 0.6;
  u.theta0_deg = 130.0;
  StateVector xdot;
  for (auto _ : state) {
    plant.Derivative(0.0, x, u, &xdot);
    benchmark::DoNotOptimize(xdot.data());
  }
}
BENCHMARK(BM_PlantDerivative);

void BM_Rk4Step(benchmark::State& state) {
  const ActuatorPlant plant = MakePlant();
  const Rk4Integrator rk(plant, kDefaultPlantStepS);
  const StateVector x0 = MidStroke(plant);
  PlantInput u;
  u.spool_demand = 0.6;
  u.theta0_deg = 130.0;
  StateVector x = x0;
  for (auto _ : state) {
    x = x0;
    benchmark::DoNotOptimize(rk.Step(0.0, kDefaultPlantStepS, u, &x));
    benchmark::DoNotOptimize(x.data());
  }
}
BENCHMARK(BM_Rk4Step);

// One 133 ms cycle open loop: open after EVO, hold, close, rest (control period 0.2 ms).
void BM_OpenLoopCycle(benchmark::State& state) {
  const ActuatorPlant plant = MakePlant();
  const Rk4Integrator rk(plant, kDefaultPlantStepS);
  const double period = 0.2e-3;
  const int periods = static_cast<int>(720.0 / 5400.0 / period);
  for (auto _ : state) {
    StateVector x = plant.EquilibriumState();
    PlantInput u;
    for (int k = 0; k < periods; ++k) {
      const double t = k * period;
      u.t0_s = t;
      u.theta0_deg = 5400.0 * t;
      u.spool_demand = t < 20e-3   ? -0.1
                       : t < 24e-3 ? 0.8
                       : t < 50e-3 ? 0.0
                       : t < 55e-3 ? -0.7
                                   : -0.1;
      if (!rk.Advance(t, t + period, u, &x).ok()) state.SkipWithError("diverged");
    }
    benchmark::DoNotOptimize(x.data());
  }
  state.counters["steps"] = static_cast<double>(periods) * 20.0;
}
BENCHMARK(BM_OpenLoopCycle)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace digihyd

BENCHMARK_MAIN();
