#pragma once
// The incoming jet (docs/MODEL.md, Scene): an fcc crystal with cube axes along x, y, z and
// nearest-neighbour distance d (lattice constant a = sqrt(2) d), cut to a circular or elliptical
// cross-section and a length, with exactly round((1 - f) N_sites) sites removed at random
// (seeded), so that phi0 = f * phi_fcc. Grains move at (0, 0, -speed); the lowest grain surface
// sits `gap` above the target surface z = 0.
#include <cstdint>
#include <optional>
#include <string>

#include "core/params.hpp"
#include "core/particles.hpp"
#include "io/h5md.hpp"

namespace gj::scene {

inline constexpr double kPhiFcc = 0.74048048969306104;  // pi / (3 sqrt 2)

// demrun refuses a jet with a position coordinate beyond 1e6 d (gj::kPositionBound, check_state
// in lib/dem/checkpoint.cpp: the cell list's integer coordinates). jetgen keeps every grain inside it: the lowest surface
// at --gap and the jet's extent along z (--length, or the length --count takes) must end by
// kMaxTop, so that the highest centre, below gap + length + 1/2, stays within the bound.
using gj::kPositionBound;
inline constexpr double kMaxTop = kPositionBound - 1;  // gap + length <= 999999 d

struct JetSpec {
  std::optional<double> diameter;       // circular cross-section, in d
  std::optional<double> area;           // elliptical cross-section: area in d^2 ...
  double aspect = 1.0;                  // ... and aspect ratio l >= 1 (long axis along x)
  std::optional<double> length;         // extent along z, in d ...
  std::optional<std::int64_t> count;    // ... or the number of grains wanted
  double fill = 0.9;                    // f = phi0 / phi_fcc, fraction of lattice sites kept
  std::uint64_t seed = 1;
  double speed = 1.0;                   // in u0
  // false: the cube axes along x, y, z and a site on the axis (the default); true: the lattice
  // turned about z by a random angle and shifted in the plane by a random offset within a unit
  // cell (seeded), so that neither the fcc axes nor the lattice's phase against the cut follow
  // the cross-section from one seed to the next.
  bool random_orientation = false;
  double gap = 1.0;                     // lowest grain surface above z = 0, in d
                                        // (gap + length <= kMaxTop)

  // Throws UsageError for missing/conflicting choices, InputError for values out of range.
  void validate() const;
};

struct Jet {
  ParticleSet grains;
  Parameters params;  // the effective values, for /parameters/jetgen
};

// The cross-section's semi-axes (x, y) for a spec.
std::pair<double, double> semi_axes(const JetSpec& spec);

// Pure: the same spec gives the same grains, in the same order.
Jet build_jet(const JetSpec& spec);

// jetgen: build the jet and write it to `output` (one-frame H5MD file).
void run_jetgen(const JetSpec& spec, const std::string& output, const io::Provenance& prov);

}  // namespace gj::scene
