#include "sim/event_energy.h"

#include <algorithm>
#include <cmath>

#include "core/crank_angle.h"

namespace digihyd {

namespace {

double Share(double part, double whole) { return whole != 0.0 ? part / whole : EventEnergy::kNaN; }

}  // namespace

EventEnergy EventEnergyBetween(const ActuatorPlant& plant, double start_time_s,
                               const StateVector& start, double end_time_s, const StateVector& end,
                               bool opening, double share_base_j) {
  EventEnergy e;
  auto delta = [&](int i) { return end[i] - start[i]; };
  e.start_time_s = start_time_s;
  e.end_time_s = end_time_s;
  e.balance = ComputeEnergyBalance(plant, start, end);
  // Relative to the cycle's pump energy too: the two events' residuals add up to the cycle's.
  e.balance.relative_residual = Share(e.balance.residual_j, std::abs(share_base_j));
  if (std::isnan(e.balance.relative_residual)) e.balance.relative_residual = 0.0;
  e.hydraulic_j = opening ? delta(kEInA) : delta(kEInB);
  e.efficiency = Share(e.hydraulic_j, e.balance.pump_j);
  e.loss_supply_edge_j = delta(kELossSupplyEdge);
  e.loss_tank_edge_j = delta(kELossTankEdge);
  e.share_supply_edge = Share(e.loss_supply_edge_j, share_base_j);
  e.share_tank_edge = Share(e.loss_tank_edge_j, share_base_j);
  e.share_relief = Share(e.balance.relief_loss_j, share_base_j);
  e.loss_supply_edge_b_j = delta(kELossSupplyEdgeB);
  e.loss_tank_edge_b_j = delta(kELossTankEdgeB);
  e.share_supply_edge_b = Share(e.loss_supply_edge_b_j, share_base_j);
  e.share_tank_edge_b = Share(e.loss_tank_edge_b_j, share_base_j);
  e.line_loss_actuator_j = delta(kELossActuatorLine);
  e.line_loss_pump_j = delta(kELossPumpLine);
  e.line_loss_tank_j = delta(kELossTankLine);
  e.line_loss_b_j = delta(kELossBLine);
  return e;
}

double EventEnergyMeter::ActuatorForceN(const StateVector& x) const {
  const PlantParams& p = plant_->params();
  const double p_min = p.oil.vapour_pressure_pa;
  const double p_a = std::max(x[kPa], p_min);
  const double p_b =
      std::max(p.chamber_b.mode == ChamberBMode::kDynamic ? x[kPb] : x[kPrail], p_min);
  return p_a * plant_->ChamberAAreaM2(x[kYa]) - p_b * p.geometry.area_b_m2;
}

double EventEnergyMeter::SpringForceN(const StateVector& x) const {
  const PlantParams& p = plant_->params();
  const double y_v = p.mode == PlantMode::kLumped ? x[kYa] - p.geometry.lash_m : x[kYv];
  return p.springs.stiffness_n_per_m * y_v + p.springs.preload_n;
}

void EventEnergyMeter::Powers(const StateVector& x, double* p_act, double* p_net) const {
  const double f = ActuatorForceN(x);
  *p_act = f * x[kVa];
  *p_net = (f - SpringForceN(x)) * x[kVa];
}

void EventEnergyMeter::Start(double t_start, double t_split, const StateVector& x_start) {
  t_start_ = t_start;
  t_split_ = t_split;
  t_prev_ = t_start;
  split_seen_ = false;
  x_start_ = x_start;
  x_split_ = x_start;
  t_split_seen_ = t_split;
  v_prev_ = x_start[kVa];
  Powers(x_start, &p_act_prev_, &p_net_prev_);
  accel_j_[0] = accel_j_[1] = decel_j_[0] = decel_j_[1] = 0.0;
}

void EventEnergyMeter::Add(double t, const StateVector& x) {
  const double v = x[kVa];
  double p_act = 0.0, p_net = 0.0;
  Powers(x, &p_act, &p_net);
  const double dt = t - t_prev_;
  const int phase = split_seen_ ? 1 : 0;
  if (dt > 0.0) {
    if (std::abs(v) > std::abs(v_prev_)) {
      accel_j_[phase] += 0.5 * (p_act + p_act_prev_) * dt;
    } else if (std::abs(v) < std::abs(v_prev_)) {
      decel_j_[phase] -= 0.5 * (p_net + p_net_prev_) * dt;
    }
  }
  // The first accepted step ending at or after the split closes the opening event.
  if (!split_seen_ && t >= t_split_) {
    split_seen_ = true;
    x_split_ = x;
    t_split_seen_ = t;
  }
  t_prev_ = t;
  v_prev_ = v;
  p_act_prev_ = p_act;
  p_net_prev_ = p_net;
}

void EventEnergyMeter::Finish(double t_end, const StateVector& x_end, CycleEventEnergy* out) const {
  const StateVector& split = split_seen_ ? x_split_ : x_end;
  const double t_split = split_seen_ ? t_split_seen_ : t_end;
  out->split_time_s = t_split;
  const double pump = x_end[kEPump] - x_start_[kEPump];
  out->opening = EventEnergyBetween(*plant_, t_start_, x_start_, t_split, split, true, pump);
  out->closing = EventEnergyBetween(*plant_, t_split, split, t_end, x_end, false, pump);
  out->opening.mechanical_accel_j = accel_j_[0];
  out->opening.recoverable_decel_j = decel_j_[0];
  out->closing.mechanical_accel_j = accel_j_[1];
  out->closing.recoverable_decel_j = decel_j_[1];
  out->efficiency = Share(out->opening.hydraulic_j + out->closing.hydraulic_j, pump);
}

double EventSplitAngleDeg(double open_end_deg, double close_start_deg) {
  double close = close_start_deg;
  while (close < open_end_deg) close += 720.0;
  return WrapCrankAngleDeg(0.5 * (open_end_deg + close));
}

}  // namespace digihyd
