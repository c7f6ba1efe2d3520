#pragma once
// Gravity, the last stage of a force pass (engine_impl.hpp).
#include <Eigen/Core>

#include "dem/system.hpp"

namespace gj::dem {

// Adds g to the acceleration of every awake active grain; the wall feels none (the target is
// held by its tethers). g = 0 adds nothing.
void add_gravity(System& s, const Eigen::Vector3d& g);

}  // namespace gj::dem
