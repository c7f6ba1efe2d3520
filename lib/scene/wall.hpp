#pragma once
// The target (docs/MODEL.md, Scene): one layer of wall particles (diameter d, mass m) on a triangular
// lattice of spacing s, centres inside a disc of diameter D_tar at z = -d/2, the disc centred on a
// lattice site or on a hollow. Each particle is
// tethered to its anchor (its initial position) and linked to its lattice neighbours; the rest
// length of a link is the initial distance. Optional seeded jitter roughens the target.
//
// File layout (wall.h5), beside the H5MD particle group /particles/wall:
//   /particles/wall/anchor          [N][3] float64, the tether points (time-independent)
//   /connectivity/wall_links        [M][2] int64, pairs of indices into /particles/wall
//   /connectivity/wall_rest_length  [M] float64, in d
// both connectivity datasets carry the H5MD attribute particles_group -> /particles/wall.
#include <cstdint>
#include <string>

#include "core/params.hpp"
#include "core/wall.hpp"
#include "io/h5md.hpp"

namespace gj::scene {

struct WallSpec {
  double diameter = 22.0;  // D_tar, in d
  double spacing = 1.0;    // lattice spacing, in d
  double jitter = 0.0;     // each coordinate displaced uniformly in [-jitter, jitter], in d
  std::uint64_t seed = 1;
  // Where the disc's centre sits on the lattice: "site" (a particle on the axis) or "hollow"
  // (the centroid of a lattice triangle, three particles around the axis). Small targets differ:
  // at spacing d a site-centred disc holds 7 particles for every D_tar in [2, 2 sqrt 3) d.
  std::string centre = "site";
  void validate() const;
};

// The wall of `spec` (gj::Wall, core/wall.hpp): zero velocities, the links sorted.
Wall build_wall(const WallSpec& spec);
// wallgen's record of a wall it built (/parameters/wallgen): the spec, the count, the outer radius.
Parameters wall_parameters(const WallSpec& spec, const Wall& wall);
void write_wall(io::OutputFile& out, const Wall& wall);  // group, anchors and links
// /connectivity/wall_links and wall_rest_length, each with its particles_group reference to
// /particles/wall, which must exist by then (a reference names an object of its own file).
void write_wall_links(io::OutputFile& out, const Wall& wall);
// Reads and checks what write_wall wrote: the anchors (also the starting positions), the
// velocities of /particles/wall's first frame, the links and their rest lengths.
Wall read_wall_topology(const io::InputFile& in);

void run_wallgen(const WallSpec& spec, const std::string& output, const io::Provenance& prov);

}  // namespace gj::scene
