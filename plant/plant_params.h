#pragma once
// Parameters of the nonlinear EHVA plant (ehva-model.md §1-6). Plain structs, SI units with the
// unit in the name; the defaults are the "w20-exhaust" set of §6. Where the spec is silent the
// value chosen here is marked "(assumed)".

#include <string>

#include "core/units.h"

namespace digihyd {

// Friction on one body (ehva-model.md §2): Karnopp stick-slip with a small velocity band, and a
// Stribeck decay from the break-away force to the Coulomb force so that the friction is
// continuous where a breaking-away body leaves the band:
//   |v| >= band:  F = sign(v) [F_c + (F_s - F_c) exp(-((|v| - band)/v_st)^2)] + b*v   (slip)
//   |v| <  band:  stuck if |F_applied| < F_s: F = F_applied + m*v/tau (holds the body and
//                 drives v to 0 with the time constant tau, see KarnoppFriction);
//                 else breakaway: F = F_s*sign(F_applied) + b*v.
// A jump from F_s to F_c at the band edge would put an O(h) error into every break-away at a
// fixed step (850 m/s^2 on the actuator); the Stribeck decay removes it.
struct FrictionParams {
  double stiction_n = 0.0;
  double coulomb_n = 0.0;
  double viscous_n_s_per_m = 0.0;
  // Half-width of the stick band. It must exceed the velocity change of one step under the
  // decelerating friction (F_s/m * h = 1e-2 m/s for the actuator at 10 us would be the worst
  // case, F_c/m * h = 1.5e-3 m/s the typical one) so that a body that stops lands inside the
  // band instead of jumping across it. (assumed)
  double stick_velocity_m_s = 5e-3;
  double stribeck_velocity_m_s = 0.02;  // decay from stiction to Coulomb above the band (assumed)
};

struct BodyParams {
  double actuator_mass_kg = 0.5;     // m_a
  double valve_train_mass_kg = 2.2;  // m_v: yoke 0.6 + 2 GEVs 0.8 (1/3 spring mass included)
  FrictionParams actuator_friction{500.0, 75.0, 100.0, 5e-3, 0.02};
  // The spec lists stiction and viscous only for the valve train: Coulomb = 0.
  FrictionParams valve_train_friction{60.0, 0.0, 65.0, 5e-3, 0.02};
  // Time constant with which a stuck body's residual velocity is driven to zero. 1e-4 s is
  // 10 steps of 10 us (lambda*h = 0.1, far inside RK4's stability region). (assumed)
  double stick_restoring_time_s = 1e-4;
};

// Elastic contact with progressive damping (§2), used by every contact:
//   F_c = k_c*x + r_c*(1 - exp(-3*x/e_c))*v_c  for x > 0, else 0;  F_c >= 0 (never pulls).
// The GEV seat has its own stiffness and damping (seat_*); e_c is shared.
//
// Why the seat is stiffer than the spec's 1e8 N/m: the closed poppets carry the firing load.
// The generated cylinder pressure (core/cylinder_pressure.h) peaks at about 50 MPa with the
// spec's n = 1.35 expansion back from dp_evo = 2 MPa at EVO, i.e. about 240 kN on the two
// poppets; at 1e8 N/m the valve train would sink 2.4 mm into its seat and, with lash 0, push
// the actuator 0.6 mm below its inner stop (and store ~290 J of elastic energy that pollutes the
// energy metrics). A steel poppet on its seat ring is a short, massive contact: 1e10 N/m (for the
// pair) keeps the penetration at ~25 um at the default peak and ~35 um at the design-maximum
// dp_evo = 2.8 MPa, below 0.05 mm. The seat damping keeps the character of the spec's contact:
// 1e8 N/m with 5e4 N s/m is over-damped on the 2.2 kg valve train (zeta = 1.7, no rebound);
// 1e10 N/m with the same 5e4 would ring (zeta = 0.17, a 3 m/s slam rebounds at ~1.7 m/s), so the
// seat gets critical damping, 2 sqrt(k m_v) = 3e5 N s/m. RK4 at 10 us: the stiffest rest mode
// (actuator between inner stop and yoke, valve on the seat) has lambda = -2.24e5 1/s, lambda*h =
// -2.24 inside the real-axis limit -2.79; the seat modes are -8.6e4 and -4.7e4 1/s. The firing
// curve itself stays as the spec defines it. (assumed)
struct ContactParams {
  double stiffness_n_per_m = 1e8;  // tappet (actuator-yoke) and the actuator's end stops
  double damping_n_s_per_m = 5e4;
  double full_damping_penetration_m = 1e-5;  // e_c = 0.01 mm
  double seat_stiffness_n_per_m = 1e10;      // valve train on the GEV seats
  double seat_damping_n_s_per_m = 3e5;       // critical on the 2.2 kg valve train
  // The seat's contact (its stiffness and damping, the shared e_c).
  ContactParams Seat() const {
    ContactParams c = *this;
    c.stiffness_n_per_m = seat_stiffness_n_per_m;
    c.damping_n_s_per_m = seat_damping_n_s_per_m;
    return c;
  }
};

struct GeometryParams {
  double area_a_m2 = 7.07e-4;  // A_A, upper piston D 30 mm
  double area_b_m2 = 9.1e-5;   // A_B, lower annulus
  // V_A0: chamber, drillings and the 0.2 m x 10 mm line (so the control-valve-to-actuator
  // pipe volume is already in here and is not added again).
  double dead_volume_a_m3 = 4.7e-5;
  double stroke_max_m = 0.020;      // actuator outer stop
  double max_valve_lift_m = 0.017;  // design GEV lift (reference, §8)
  double lash_m = 0.0;              // actuator-yoke lash (option 1 mm)
};

struct SpringParams {
  double stiffness_n_per_m = 1.2e5;  // 2 x 60 N/mm
  double preload_n = 2000.0;         // 2 x 1000 N
};

// Gas force F_gas = (p_cyl - p_port) * A_poppet * n (§4).
struct GasLoadParams {
  double poppet_diameter_m = 0.0555;  // exhaust; intake 57.7 mm
  int valve_count = 2;
  double PoppetAreaM2() const { return 0.25 * units::kPi * poppet_diameter_m * poppet_diameter_m; }
};

struct OilParams {
  double density_kg_m3 = 850.0;
  double viscosity_pa_s = 0.040;          // 40 cP at 40 C
  double bulk_modulus_pa = 1.2e9;         // effective (0.1 % air)
  double vapour_pressure_pa = 1e3;        // p_min, cavitation floor (absolute)
  double orifice_transition_pa = 0.05e6;  // dp_t of the orifice law
};

// Lumped pipe: Darcy-Weisbach loss, volume added to the adjacent node.
struct PipeParams {
  double diameter_m = 0.019;
  double length_m = 2.0;
  double relative_roughness = 1e-5;
  double AreaM2() const { return 0.25 * units::kPi * diameter_m * diameter_m; }
  double VolumeM3() const { return AreaM2() * length_m; }
};

struct PipesParams {
  PipeParams actuator_line{0.010, 0.2, 1e-5};  // control valve <-> chamber A
  PipeParams pump_line{0.019, 2.0, 1e-5};      // pump -> manifold (rail); volume -> rail node
  PipeParams tank_line{0.019, 2.0, 1e-5};      // control valve T -> reservoir; volume -> tank node
};

// Pressure-compensated pump, rail with accumulator, relief valve (§3).
struct SupplyParams {
  double set_pressure_pa = 25e6;
  double pump_max_flow_m3s = units::Lpm(40.0);
  // Q = Q_max below p_set - band, falling linearly to 0 at p_set (so the unloaded rail rests at
  // the set pressure). The compensator senses the rail (manifold) pressure.
  double compensator_band_pa = 0.5e6;
  double rail_volume_m3 = 0.1e-3;            // manifold drillings, without the pump line (assumed)
  double accumulator_volume_m3 = 0.35e-3;    // V_0 (gas volume at precharge)
  double accumulator_precharge_ratio = 0.8;  // p_0 = ratio * p_set
  double accumulator_polytropic_exponent = 1.4;
  double relief_crack_offset_pa = 2e6;  // cracks at p_set + 2 MPa
  // Relief flow rises linearly from the crack pressure: rating flow at crack + overpressure.
  double relief_rating_flow_m3s = units::Lpm(80.0);  // (assumed)
  double relief_rating_overpressure_pa = 1e6;        // (assumed)
  double reservoir_pressure_pa = units::kAtmosphericPa;
  double tank_node_volume_m3 = 0.05e-3;  // valve T port and drillings, plus the tank line (assumed)
  double PrechargePressurePa() const { return accumulator_precharge_ratio * set_pressure_pa; }
  double ReliefCrackPressurePa() const { return set_pressure_pa + relief_crack_offset_pa; }
};

enum class ChamberBMode { kRail, kDynamic };

struct ChamberBParams {
  ChamberBMode mode = ChamberBMode::kRail;
  // Dynamic option: V_B = V_B0 + A_B*(stroke_max - y_a), and a line to the rail. The defaults
  // keep the B node time constant (line resistance x capacitance, ~1e-5 s) resolvable at a
  // 10 us step; a shorter, wider line needs a smaller step. (assumed)
  double dead_volume_m3 = 2e-5;
  PipeParams line{0.006, 0.5, 1e-5};
};

enum class PlantMode { kTwoBody, kLumped };
enum class ValveKind { kProportional, kBanks };

// Voice-coil 4/3 proportional valve used 3-way (§6). Spool x in [-1, 1]: x > 0 opens P->A,
// x < 0 opens A->T (zero lap). Second order: x'' = w^2 (u - x) - 2 d w x', saturated at +-1.
struct ProportionalValveParams {
  double rating_flow_m3s = units::Lpm(100.0);  // per control edge ...
  double rating_dp_pa = 3.5e6;                 // ... at this pressure drop
  double natural_frequency_hz = 200.0;
  double damping_ratio = 0.5;
  double zero_offset = 0.0;        // spool zero offset: opening uses x + zero_offset
  double FlowCoefficient() const;  // K = Q_N / sqrt(dp_N)
};

// The hydraulic circuit the one plant evaluates (ehva-model.md; metrics.md energy per edge):
// the chambers, the control edges and what feeds each.
//   3way: P->A (spool x > 0) and A->T (x < 0), both through the actuator line; chamber B is
//         part of the rail (chamber_b rail) or fed from it through its line (dynamic).
//   4way: also P->B (x < 0) and B->T (x > 0), both through the chamber-B line; chamber B is a
//         node of its own (dynamic) and closes the valve. One spool: x > 0 opens P->A and
//         B->T, x < 0 opens A->T and P->B. Proportional valve only (a bank per edge is not
//         implemented).
enum class CircuitKind { k3Way, k4Way };

// Stepped (two-stage) actuator piston: the effective area of chamber A is A_A up to the switch
// lift (valve lift y_a - lash) and area_ratio A_A beyond, blended linearly over blend_m so the
// force stays continuous. V_A = V_A0 + integral of A(y) dy, so p_A dV_A = F dy and the energy
// balance closes. Chamber B is unchanged.
struct TwoStageParams {
  bool enabled = false;
  double switch_lift_m = 5e-3;
  double area_ratio = 0.5;
  double blend_m = 0.2e-3;  // (assumed)
};

struct CircuitParams {
  CircuitKind kind = CircuitKind::k3Way;
  // Without a return spring nothing holds the valve train on the actuator: the two are one
  // body (plant mode lumped), closed by chamber B.
  bool return_spring = true;
  TwoStageParams two_stage;
};

struct PlantParams {
  PlantMode mode = PlantMode::kTwoBody;
  CircuitParams circuit;
  ValveKind valve_kind = ValveKind::kProportional;
  BodyParams bodies;
  ContactParams contact;
  GeometryParams geometry;
  SpringParams springs;
  GasLoadParams gas;
  OilParams oil;
  PipesParams pipes;
  SupplyParams supply;
  ChamberBParams chamber_b;
  ProportionalValveParams proportional_valve;

  // Returns false and says why (first problem found) for a non-physical set: non-positive
  // masses, areas, volumes, stiffnesses, negative friction, stiction below Coulomb, lash out
  // of the stroke, precharge at or above the set pressure, ...
  bool Validate(std::string* why) const;
};

}  // namespace digihyd
