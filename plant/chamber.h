#pragma once
// Chamber A continuity (ehva-model.md §3), shared by the simulator and the Ceres fitter:
//
//   dp_A/dt = B_eff / (V_A0 + A_A*y_a) * (Q_in - Q_out - A_A*v_a)
//
// Templated on the scalar so that Jets run through the same equation the plant integrates.

namespace digihyd {

template <typename T>
T ChamberVolume(const T& dead_volume_m3, const T& area_m2, const T& y_m) {
  return dead_volume_m3 + area_m2 * y_m;
}

template <typename T>
T ChamberPressureRate(const T& bulk_modulus_pa, const T& dead_volume_m3, const T& area_m2,
                      const T& y_m, const T& v_m_s, const T& q_net_in_m3s) {
  return bulk_modulus_pa / ChamberVolume(dead_volume_m3, area_m2, y_m) *
         (q_net_in_m3s - area_m2 * v_m_s);
}

}  // namespace digihyd
