#pragma once
// Cylinder pressure p_cyl(theta) and the gas force it puts on the gas exchange valves
// (ehva-model.md §4):
//
//   F_gas = (p_cyl(theta) - p_port) * A_poppet * n_valves     (closing direction when > 0)
//
// Default generated curve: polytropic expansion (n = 1.35) from the firing peak to EVO, with
// p_cyl(EVO) - p_port = dp_evo; after EVO an exponential decay toward p_port with a constant of
// 20 deg CA. Stored as a periodic table over 0..720 deg and interpolated by monotone cubic
// Hermite (PCHIP, Fritsch-Butland slopes): C1, so the gas force has no kink at every table point
// (a linear table put one every 0.5 deg into the right-hand side the integrators see), and no
// overshoot between points.
//
// Generated closed cycle, in the angle a = theta - peak_deg (wrapped into [0, 720)), with
// V(theta) = CylinderVolumeM3(geometry, compression_ratio, theta):
//   expansion   peak -> EVO:  p = p_evo (V(EVO) / V(theta))^n,   p_evo = p_port + dp_evo
//   after EVO   EVO -> CS:    p = p_port + dp_evo exp(-(theta - EVO) / decay_constant_deg)
//   compression CS -> SOC:    p = p_cs (V(CS) / V(theta))^n,     p_cs = the decay value at CS
//   combustion  SOC -> peak:  p = p_comp + s(tau) (p_peak - p_comp), s = 3-4-5 smooth step,
//                             tau = (theta - SOC) / combustion_duration_deg
// CS = compression_start_deg (default 540 = BDC before firing TDC), SOC = peak_deg -
// combustion_duration_deg. Only the part after the valve opening (EVO) acts on an open valve;
// before it the valve is seated and the curve is a plausible closed cycle that is continuous
// everywhere. The firing peak follows from dp_evo and the volume ratio (about 50 MPa with the
// defaults: dp_evo = 2 MPa at EVO 110 deg is a design-maximum load, not a typical one).
//
// Intake valves: the same curve with evo_deg = the intake opening angle, port_pressure_pa = the
// charge-air pressure and a negative dp_evo_pa (down to about -0.75 MPa; p_port + dp_evo must
// stay > 0). The gas force then opens the valve and decays with the same constant as the
// cylinder fills.

#include <vector>

#include "core/crank_angle.h"

namespace digihyd {

struct GeneratedCylinderPressureParams {
  double dp_evo_pa = 2.0e6;           // load parameter: design max 2.8 MPa; rig runs use 0
  double evo_deg = 110.0;             // exhaust valve opening (the profile's open start)
  double port_pressure_pa = 0.3e6;    // absolute exhaust-port (or charge-air) pressure
  double polytropic_exponent = 1.35;  // expansion and compression
  double decay_constant_deg = 20.0;
  double peak_deg = 10.0;  // crank angle of the firing peak
  double compression_ratio = 15.0;
  double table_step_deg = 0.5;
  double combustion_duration_deg = 20.0;  // smooth rise to the peak (closed valve)
  double compression_start_deg = 540.0;   // end of the decay, start of compression
};

class CylinderPressureTable {
 public:
  // theta strictly increasing within [0, 720]; interpolation wraps periodically. A single point
  // is a constant pressure. Throws InputError for bad input (sizes, order, p < 0; 0 is allowed so
  // that NoLoad(0) can stand as a placeholder).
  CylinderPressureTable(std::vector<double> theta_deg, std::vector<double> p_cyl_pa,
                        double port_pressure_pa);
  // Throws InputError for inconsistent parameters (see the header comment for the order of the
  // angles: peak < EVO < CS < SOC in one cycle, p_port + dp_evo > 0).
  static CylinderPressureTable Generate(const GeneratedCylinderPressureParams& p,
                                        const EngineGeometry& geometry);
  // Constant cylinder pressure equal to the port pressure (no gas force).
  static CylinderPressureTable NoLoad(double port_pressure_pa);
  // Constant differential p_cyl - p_port = dp_pa at every angle (p_port + dp_pa > 0).
  static CylinderPressureTable ConstantDifferential(double dp_pa, double port_pressure_pa);

  // Monotone cubic interpolation in the periodic table; allocation-free, O(1): a uniform bucket
  // grid built at construction gives the interval to start from (the same interval a binary
  // search finds). Exact at the table points.
  double PressurePa(double theta_deg) const;
  // p_cyl - p_port.
  double DifferentialPa(double theta_deg) const { return PressurePa(theta_deg) - port_pa_; }
  double PortPressurePa() const { return port_pa_; }
  // The table as stored (periodic closure point at theta0 + 720 included when added).
  const std::vector<double>& ThetaDeg() const { return theta_deg_; }
  const std::vector<double>& PressuresPa() const { return p_pa_; }

 private:
  void ComputeSlopes();
  std::vector<double> theta_deg_, p_pa_;
  std::vector<double> slope_pa_per_deg_;  // PCHIP slope at each table point
  // bucket_first_[b]: the last table index k with theta_deg_[k] <= the lower edge of bucket b
  // (buckets of equal width over [theta_deg_[0], theta_deg_[0] + 720)).
  std::vector<int> bucket_first_;
  double buckets_per_deg_ = 0.0;
  double port_pa_;
};

}  // namespace digihyd
