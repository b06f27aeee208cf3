#pragma once
// Cylinder pressure p_cyl(theta) and the gas force it puts on the gas exchange valves
// (ehva-model.md §4):
//
//   F_gas = (p_cyl(theta) - p_port) * A_poppet * n_valves     (closing direction when > 0)
//
// Default generated curve: polytropic expansion (n = 1.35) from the firing peak to EVO, with
// p_cyl(EVO) - p_port = dp_evo; after EVO an exponential decay toward p_port with a constant of
// 20 deg CA. Stored as a periodic table over 0..720 deg and interpolated linearly.

#include <vector>

#include "core/crank_angle.h"

namespace digihyd {

struct GeneratedCylinderPressureParams {
  double dp_evo_pa = 2.0e6;           // load parameter: design max 2.8 MPa; rig runs use 0
  double evo_deg = 110.0;             // exhaust valve opening (the profile's open start)
  double port_pressure_pa = 0.3e6;    // absolute exhaust-port (or charge-air) pressure
  double polytropic_exponent = 1.35;
  double decay_constant_deg = 20.0;
  double peak_deg = 10.0;             // crank angle of the firing peak
  double compression_ratio = 15.0;
  double table_step_deg = 0.5;
};

class CylinderPressureTable {
 public:
  // theta strictly increasing within [0, 720]; interpolation wraps periodically.
  CylinderPressureTable(std::vector<double> theta_deg, std::vector<double> p_cyl_pa,
                        double port_pressure_pa);
  static CylinderPressureTable Generate(const GeneratedCylinderPressureParams& p,
                                        const EngineGeometry& geometry);
  // Constant cylinder pressure equal to the port pressure (no gas force).
  static CylinderPressureTable NoLoad(double port_pressure_pa);

  double PressurePa(double theta_deg) const;
  // p_cyl - p_port.
  double DifferentialPa(double theta_deg) const { return PressurePa(theta_deg) - port_pa_; }
  double PortPressurePa() const { return port_pa_; }

 private:
  std::vector<double> theta_deg_, p_pa_;
  double port_pa_;
};

}  // namespace digihyd
