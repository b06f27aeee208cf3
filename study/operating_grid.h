#pragma once
// Operating points and grids of them (valve-banks.md §3). A point sets four configuration keys,
// applied as overrides (core/config_overrides.h):
//
//   lift_mm              -> profile.max_lift_mm          (needs profile.kind: polynomial)
//   rpm                  -> engine.rpm
//   dp_evo_mpa           -> load.dp_evo_mpa              (needs load.kind: generated)
//   supply_pressure_mpa  -> supply.supply_pressure_mpa
//
// Grids: `default` = lift 8.5/12.5/17 mm x rpm 400/820/900 x dp_evo 0/1.4/2.8 MPa x supply
// 22/25/28 MPa (81 points, supply varying fastest); `small` = 4 points spanning it, each factor
// at both ends twice (a 2^(4-2) fraction):
//
//   8.5 mm  900 rpm  0.0 MPa  22 MPa      low lift, low load
//   8.5 mm  400 rpm  2.8 MPa  28 MPa      low lift, high load
//   17 mm   400 rpm  0.0 MPa  28 MPa      high lift, low load
//   17 mm   900 rpm  2.8 MPa  22 MPa      high lift, high load (the hardest corner)
//
// `between` = 159 points between the default grid's values, where no table node is (a schedule
// tuned on the default grid is judged there on what it interpolates): rpm 450/550/650/750/860 x
// the default lifts, dp_evo and supplies (135), and lift 10.5/14.75 mm x rpm 400/820/900 x
// dp_evo 0.7/2.1 MPa x supply 22/28 MPa (24).
//
// A grid FILE is a CSV with the header lift_mm,rpm,dp_evo_mpa,supply_pressure_mpa (any column
// order, no other columns) and one point per line; errors name file, line and column.

#include <string>
#include <vector>

#include "core/config_overrides.h"

namespace digihyd {

struct OperatingPoint {
  double lift_mm = 17.0;
  double rpm = 900.0;
  double dp_evo_mpa = 2.0;
  double supply_pressure_mpa = 25.0;
  bool operator==(const OperatingPoint&) const = default;
};

// "lift_mm=8.5,rpm=400,dp_evo_mpa=0,supply_pressure_mpa=22": stable (shortest round-trip
// formatting), usable as a study job id.
std::string PointId(const OperatingPoint& p);
// "8.5 mm, 400 rpm, dp_evo 0 MPa, 22 MPa" for tables and messages.
std::string PointLabel(const OperatingPoint& p);
// The four overrides of the table above.
std::vector<ConfigOverride> PointOverrides(const OperatingPoint& p);

struct OperatingGrid {
  std::string name;  // "default", "small", "between" or the file
  std::vector<OperatingPoint> points;
  std::vector<std::string> origins;  // per point: "grid default #3" or "points.csv:4"
};

OperatingGrid DefaultGrid();
OperatingGrid SmallGrid();
OperatingGrid BetweenGrid();
// Throws InputError (FILE:LINE: column J (name): ...) for a missing or unknown column, a value
// that is not a number or out of range, a repeated point, or a file without points.
OperatingGrid ReadGridFile(const std::string& path);
// "default", "small", "between" or a file name.
OperatingGrid LoadGrid(const std::string& spec);

// Throws InputError unless the configuration's profile and load are of the kinds whose keys a
// point sets (profile.kind polynomial, load.kind generated), so that a point never silently
// leaves the lift or the load as they were. `name` names the configuration in the message.
void CheckConfigTakesOperatingPoints(const std::string& yaml_text, const std::string& name);

}  // namespace digihyd
