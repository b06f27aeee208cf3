#pragma once
// Learned ILC references kept per operating point (controllers.md §4): one correction over the
// crank-angle grid for each (max lift, rpm). A run at a point that is not stored starts from
// its nearest neighbour, scaled by the lift ratio (the correction is a lift, and the profile
// shape is the same at every lift):
//
//   d(lift, rpm) = ((lift - lift_i) / 1 mm)^2 + ((rpm - rpm_i) / 100 rpm)^2,
//   delta(k) = delta_i(k) * lift / lift_i
//
// Stored as CSV: "# grid_deg = G" and the header lift_mm,rpm,d0_mm,...,d{N-1}_mm, one row per
// point (the correction at crank angle k * G, mm).

#include <string>
#include <vector>

namespace digihyd {

struct IlcPointCorrection {
  double max_lift_m = 0.0;
  double rpm = 0.0;
  std::vector<double> correction_m;  // grid points over 0..720 deg
};

class IlcStore {
 public:
  explicit IlcStore(double grid_deg = 2.0);  // 720 / grid_deg must be a whole number

  double grid_deg() const { return grid_deg_; }
  int points_per_cycle() const { return points_; }
  const std::vector<IlcPointCorrection>& entries() const { return entries_; }

  // Replaces the entry at the same point (lift within 1 um, rpm within 0.01) or appends one.
  // Throws InputError for a correction of the wrong length.
  void Put(double max_lift_m, double rpm, const std::vector<double>& correction_m);
  // The correction to start from at (lift, rpm): the stored one, else the nearest neighbour's
  // scaled by lift ratio, else zeros. `*from` (optional) receives the entry used (or null).
  std::vector<double> Start(double max_lift_m, double rpm,
                            const IlcPointCorrection** from = nullptr) const;

  // Throws InputError naming the file (and line) for an unreadable or malformed file, or a
  // grid that differs from this store's.
  void Load(const std::string& path);
  // Throws InputError if the file cannot be written.
  void Save(const std::string& path) const;

 private:
  double grid_deg_;
  int points_;
  std::vector<IlcPointCorrection> entries_;
};

}  // namespace digihyd
