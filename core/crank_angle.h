#pragma once
// Crank angle <-> time at a given rpm (ehva-model.md §1): dtheta/dt = 6 * rpm [deg/s].
// theta runs over 0..720 deg per four-stroke cycle; 0 = firing TDC, 360 = gas-exchange TDC.

namespace digihyd {

inline constexpr double kDegPerCycle = 720.0;

// Degrees per second at `rpm`.
constexpr double CrankRateDegPerS(double rpm) { return 6.0 * rpm; }
// Duration of one four-stroke cycle [s] (133.3 ms at 900 rpm).
constexpr double CycleDurationS(double rpm) { return kDegPerCycle / CrankRateDegPerS(rpm); }

// Maps theta into [0, 720).
double WrapCrankAngleDeg(double theta_deg);

// Constant-speed engine clock: theta(t) = theta0 + 6*rpm*t.
struct CrankClock {
  double rpm = 900.0;
  double theta0_deg = 0.0;
  double AngleDeg(double t_s) const;            // unwrapped
  double WrappedAngleDeg(double t_s) const;     // in [0, 720)
  double TimeAtAngleS(double theta_deg) const;  // unwrapped angle -> time
};

// Crank-slider geometry of a W20-class engine (ehva-model.md §5).
struct EngineGeometry {
  double bore_m = 0.200;
  double stroke_m = 0.280;
  double rod_length_m = 0.580;
  double valve_clearance_at_tdc_m = 0.006;  // assumed value (spec)
  double safety_zone_m = 0.001;
};

// Throws InputError unless bore, stroke > 0, rod > stroke / 2, clearance and safety zone >= 0.
void ValidateEngineGeometry(const EngineGeometry& g);

// Piston distance below TDC [m] at crank angle theta (TDC at 0 and 360 deg), crank-slider:
//   x = r (1 - cos theta) + l - sqrt(l^2 - r^2 sin^2 theta),  r = stroke / 2, l = rod length.
double PistonDistanceFromTdcM(const EngineGeometry& g, double theta_deg);
// The piston curve in valve-lift coordinates: clearance_TDC + piston distance from TDC.
double PistonCurveM(const EngineGeometry& g, double theta_deg);
// Cylinder volume above the piston [m^3] for a compression ratio (used by the gas curve):
//   V = V_d / (cr - 1) + (pi/4) bore^2 x(theta). Throws InputError unless cr > 1.
double CylinderVolumeM3(const EngineGeometry& g, double compression_ratio, double theta_deg);

}  // namespace digihyd
