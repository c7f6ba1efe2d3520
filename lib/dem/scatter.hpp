#pragma once
// Scattering (docs/MODEL.md, "Scattering"): the interaction zone and the grains that leave it. A
// grain that leaves stops there, inactive, and its state at that moment becomes a record (the
// trajectory writer stores them); the end-of-step scan that finds them is in dem/step_scan.hpp.
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "dem/system.hpp"

namespace gj::dem {

// The interaction zone: a grain scatters when its distance from the axis exceeds `radius` or its
// centre falls below `z_min`.
struct Zone {
  double radius = std::numeric_limits<double>::infinity();
  double z_min = -std::numeric_limits<double>::infinity();
};

struct ScatterRecord {
  std::int64_t id;
  double time;
  Eigen::Vector3d position, velocity;
};

// The zone, the grains still in flight, and the records of those that left since the last take().
class Scattering {
 public:
  explicit Scattering(Zone zone) : zone_(zone) {}
  [[nodiscard]] const Zone& zone() const { return zone_; }
  [[nodiscard]] Eigen::Index in_flight() const { return in_flight_; }
  // The grains in flight counted anew from the active flags (a new run, a resume).
  void count(const System& s);
  // Grains `leaving` (ascending, in flight) scatter at s.time: inactive, scattered, no longer
  // dormant, recorded and frozen (dem/integrate.hpp). Returns whether any of them was dormant.
  bool scatter(System& s, const std::vector<std::int32_t>& leaving);
  // The records since the last call, in order of time then grain index.
  std::vector<ScatterRecord> take();

 private:
  Zone zone_;
  Eigen::Index in_flight_ = 0;
  std::vector<ScatterRecord> records_;
};

}  // namespace gj::dem
