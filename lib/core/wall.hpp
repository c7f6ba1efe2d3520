#pragma once
// The target wall (docs/MODEL.md, Scene), the one type every layer passes: wallgen builds it and
// the reader checks it (scene/wall.hpp), the run driver hands it to the simulation, whose System
// keeps it with the per-particle index of its links (dem/system.hpp, WallTopology). The particles
// start at their anchors, so the anchors are also the starting positions.
#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace gj {

struct Wall {
  Eigen::Matrix3Xd anchor;    // [3][n]: the tether points, where the particles start
  Eigen::Matrix3Xd velocity;  // [3][n]: the velocities at the start (a run's are System::v)
  std::vector<std::array<std::int32_t, 2>> links;  // pairs of wall indices, each link once
  std::vector<double> rest;   // per link, its rest length [d]

  [[nodiscard]] Eigen::Index size() const { return anchor.cols(); }
};

}  // namespace gj
