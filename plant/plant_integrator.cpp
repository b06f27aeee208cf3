#include "plant/plant_integrator.h"

#include <algorithm>

#include "plant/integrator.h"
#include "plant/rosenbrock_integrator.h"

namespace digihyd {

std::unique_ptr<PlantIntegrator> MakePlantIntegrator(const ActuatorPlant& plant,
                                                     const IntegratorSettings& settings) {
  if (settings.kind == IntegratorKind::kReference) {
    return std::make_unique<Rk4Integrator>(plant, settings.reference_step_s);
  }
  RosenbrockOptions o;
  if (settings.fast_second_order) o.method = RosenbrockMethod::kRos2;
  o.max_step_s = settings.fast_max_step_s;
  o.initial_step_s = std::min(o.initial_step_s, o.max_step_s);
  o.relative_tolerance = settings.fast_relative_tolerance;
  o.position_tolerance_m = settings.fast_position_tolerance_m;
  o.pressure_tolerance_pa = settings.fast_pressure_tolerance_pa;
  o.velocity_tolerance_m_s = settings.fast_velocity_tolerance_m_s;
  return std::make_unique<RosenbrockIntegrator>(plant, o);
}

}  // namespace digihyd
