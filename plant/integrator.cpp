#include "plant/integrator.h"

#include <cmath>
#include <sstream>

#include "core/config.h"
#include "plant/rk4_step.h"

namespace digihyd {

namespace {

constexpr int kPressureStates[] = {kPa, kPb, kPrail, kPtank};

}  // namespace

Rk4Integrator::Rk4Integrator(const ActuatorPlant& plant, double step_s, int contact_substeps)
    : plant_(plant),
      step_s_(step_s),
      contact_substeps_(contact_substeps),
      max_pressure_pa_(2.0 * plant.HighestSupplyPressurePa()) {
  if (!(step_s > 0.0) || !std::isfinite(step_s)) {
    throw InputError("plant integrator: step must be > 0 s");
  }
  if (contact_substeps < 1 || contact_substeps > 1000) {
    throw InputError("plant integrator: contact sub-steps must be in [1, 1000]");
  }
}

void Rk4Integrator::Rk4(double t, double h, const PlantInput& u, const StateVector& x0,
                        StateVector* next) const {
  *next = Rk4Step(t, h, x0, [&](double ts, const StateVector& x) {
    StateVector k;
    plant_.Derivative(ts, x, u, &k);
    return k;
  });
}

IntegrationReport Rk4Integrator::Step(double t, double h, const PlantInput& u,
                                      StateVector* x) const {
  StateVector next;
  Rk4(t, h, u, *x, &next);
  if (contact_substeps_ > 1 && plant_.ContactTransition(*x, next)) {
    // A contact starts, ends or runs through its damping ramp in this step: redo it in fine
    // sub-steps (a few steps per impact, so the cost is negligible).
    const double hs = h / contact_substeps_;
    StateVector sub = *x;
    for (int i = 0; i < contact_substeps_; ++i) {
      Rk4(t + i * hs, hs, u, sub, &next);
      sub = next;
    }
  }

  ClampToPhysicalLimits(plant_, &next);
  IntegrationReport report = CheckState(t + h, next, max_pressure_pa_);
  if (!report.ok()) return report;
  *x = next;
  return report;
}

IntegrationReport Rk4Integrator::Advance(double t, double t_end, const PlantInput& u,
                                         StateVector* x) const {
  IntegrationReport report;
  report.t_s = t;
  const double span = t_end - t;
  if (!(span > 0.0)) return report;
  const long n = std::max(1L, static_cast<long>(std::ceil(span / step_s_ - 1e-9)));
  const double h = span / static_cast<double>(n);
  for (long i = 0; i < n; ++i) {
    report = Step(t + static_cast<double>(i) * h, h, u, x);
    if (!report.ok()) return report;
  }
  report.t_s = t_end;
  return report;
}

IntegrationReport Rk4Integrator::Advance(double t, double t_end, const PlantInput& u,
                                         StateVector* x, StepObserver* observer) {
  IntegrationReport report;
  report.t_s = t;
  const double span = t_end - t;
  if (!(span > 0.0)) return report;
  const long n = std::max(1L, static_cast<long>(std::ceil(span / step_s_ - 1e-9)));
  const double h = span / static_cast<double>(n);
  for (long i = 0; i < n; ++i) {
    const double t_i = t + static_cast<double>(i) * h;
    report = Step(t_i, h, u, x);
    ++stats_.steps;
    stats_.derivative_calls += 4;
    if (!report.ok()) return report;
    if (observer != nullptr) observer->OnStep(i + 1 == n ? t_end : t_i + h, *x);
  }
  report.t_s = t_end;
  return report;
}

void ClampToPhysicalLimits(const ActuatorPlant& plant, StateVector* x) {
  StateVector& next = *x;
  // Vapour floor: a stage may overshoot below p_min; the node pressure never does.
  const double floor = plant.FloorPressurePa();
  for (int i : kPressureStates) {
    if (next[i] < floor) next[i] = floor;
  }
  if (plant.params().chamber_b.mode == ChamberBMode::kRail) next[kPb] = next[kPrail];
  // Spool stops.
  if (next[kSpoolX] > 1.0) {
    next[kSpoolX] = 1.0;
    next[kSpoolV] = std::min(next[kSpoolV], 0.0);
  } else if (next[kSpoolX] < -1.0) {
    next[kSpoolX] = -1.0;
    next[kSpoolV] = std::max(next[kSpoolV], 0.0);
  }
}

IntegrationReport CheckState(double t, const StateVector& x, double max_pressure_pa) {
  IntegrationReport report;
  report.t_s = t;
  for (int i = 0; i < kStateSize; ++i) {
    if (!std::isfinite(x[i])) {
      report.status = IntegrationStatus::kNonFinite;
      report.state_index = i;
      report.value = x[i];
      report.state = x;
      return report;
    }
  }
  for (int i : kPressureStates) {
    if (x[i] > max_pressure_pa) {
      report.status = IntegrationStatus::kOverPressure;
      report.state_index = i;
      report.value = x[i];
      report.state = x;
      return report;
    }
  }
  return report;
}

const char* StateName(int index) {
  switch (index) {
    case kYa:
      return "y_a_m";
    case kVa:
      return "v_a_m_s";
    case kYv:
      return "y_v_m";
    case kVv:
      return "v_v_m_s";
    case kPa:
      return "p_a_pa";
    case kPb:
      return "p_b_pa";
    case kPrail:
      return "p_rail_pa";
    case kPtank:
      return "p_tank_pa";
    case kSpoolX:
      return "spool_x";
    case kSpoolV:
      return "spool_v_1_s";
    case kEPump:
      return "e_pump_j";
    case kEInA:
      return "e_in_a_j";
    case kEOutA:
      return "e_out_a_j";
    case kELossSupplyEdge:
      return "e_loss_supply_edge_j";
    case kELossTankEdge:
      return "e_loss_tank_edge_j";
    case kELossPipes:
      return "e_loss_pipes_j";
    case kELossRelief:
      return "e_loss_relief_j";
    case kEReservoir:
      return "e_reservoir_j";
    case kEFriction:
      return "e_friction_j";
    case kEContactDamping:
      return "e_contact_damping_j";
    case kEGasWork:
      return "e_gas_work_j";
    case kECompression:
      return "e_compression_j";
    case kECavitation:
      return "e_cavitation_j";
    case kEInB:
      return "e_in_b_j";
    case kELossActuatorLine:
      return "e_loss_actuator_line_j";
    case kELossPumpLine:
      return "e_loss_pump_line_j";
    case kELossTankLine:
      return "e_loss_tank_line_j";
    case kELossBLine:
      return "e_loss_b_line_j";
    case kELossSupplyEdgeB:
      return "e_loss_supply_edge_b_j";
    case kELossTankEdgeB:
      return "e_loss_tank_edge_b_j";
    default:
      return "unknown";
  }
}

std::string DescribeDivergence(const IntegrationReport& report, double crank_angle_deg,
                               double max_pressure_pa) {
  std::ostringstream os;
  os.precision(6);
  os << "plant diverged at t = " << report.t_s << " s (crank angle " << crank_angle_deg
     << " deg): " << StateName(report.state_index) << " = " << report.value;
  if (report.status == IntegrationStatus::kNonFinite) {
    os << " is not finite";
  } else if (report.status == IntegrationStatus::kOverPressure) {
    os << " Pa is above " << max_pressure_pa << " Pa (twice the supply pressure)";
  } else if (report.status == IntegrationStatus::kStepTooSmall) {
    os << " needed a step below the minimum step size";
  }
  os << "; state:";
  for (int i = 0; i < kSpoolV + 1; ++i) os << " " << StateName(i) << "=" << report.state[i];
  os << " (a smaller plant step, or check the valve sizes and pressures)";
  return os.str();
}

}  // namespace digihyd
