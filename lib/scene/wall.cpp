#include "scene/wall.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/error.hpp"
#include "core/random.hpp"

namespace gj::scene {

namespace {
constexpr double kEdgeTol = 1e-9;
constexpr double kSqrt3Half = 0.86602540378443865;
}  // namespace

void WallSpec::validate() const {
  auto check = [](bool ok, const char* what, double v, const char* want) {
    if (!ok || !std::isfinite(v)) fail("{} {:g} is out of range: {}", what, v, want);
  };
  check(diameter > 0 && diameter <= 1e4, "--diameter", diameter, "must be in (0, 1e4]");
  check(spacing >= 0.5 && spacing <= 2, "--spacing", spacing, "must be in [0.5, 2] d");
  check(jitter >= 0 && jitter <= 0.25 * spacing, "--jitter", jitter,
        "must be in [0, spacing/4]");
  if (centre != "site" && centre != "hollow")
    fail("--centre '{}' is not site or hollow", centre);
}

Wall build_wall(const WallSpec& spec) {
  spec.validate();
  const double r = spec.diameter / 2;
  const double s = spec.spacing;
  // hollow: the lattice shifted so the centroid of the triangle (0, 0), (s, 0), (s/2, s sqrt3/2)
  // lies on the axis.
  const bool hollow = spec.centre == "hollow";
  const double ox = hollow ? -0.5 * s : 0.0, oy = hollow ? -s * kSqrt3Half / 3 : 0.0;
  const int jmax = static_cast<int>(std::ceil(r / (s * kSqrt3Half))) + 2;
  const int imax = static_cast<int>(std::ceil(r / s)) + jmax + 2;
  std::map<std::pair<int, int>, std::int32_t> index;
  std::vector<Eigen::Vector3d> pos;
  for (int j = -jmax; j <= jmax; ++j)
    for (int i = -imax; i <= imax; ++i) {
      const double x = s * (i + 0.5 * j) + ox, y = s * kSqrt3Half * j + oy;
      if (x * x + y * y <= r * r * (1 + kEdgeTol)) {
        index[{i, j}] = static_cast<std::int32_t>(pos.size());
        pos.emplace_back(x, y, -0.5);
      }
    }
  if (pos.empty()) fail("--diameter {:g} holds no wall particle", spec.diameter);

  Wall wall;
  if (spec.jitter > 0) {
    Rng rng(derive_seed(spec.seed, "wallgen/jitter"));
    for (auto& p : pos)
      for (int c = 0; c < 3; ++c) p[c] += spec.jitter * (2 * rng.uniform() - 1);
  }
  const auto n = static_cast<Eigen::Index>(pos.size());
  wall.anchor.setZero(3, n);
  wall.velocity.setZero(3, n);
  for (Eigen::Index k = 0; k < n; ++k) wall.anchor.col(k) = pos[static_cast<std::size_t>(k)];

  // Lattice neighbours: (i+1, j), (i, j+1), (i-1, j+1), each link once.
  for (const auto& [ij, a] : index) {
    const auto [i, j] = ij;
    for (const auto& nb : {std::pair{i + 1, j}, std::pair{i, j + 1}, std::pair{i - 1, j + 1}}) {
      auto it = index.find(nb);
      if (it == index.end()) continue;
      const std::int32_t b = it->second;
      wall.links.push_back({std::min(a, b), std::max(a, b)});
    }
  }
  std::sort(wall.links.begin(), wall.links.end());
  for (const auto& [a, b] : wall.links) wall.rest.push_back((wall.anchor.col(a) - wall.anchor.col(b)).norm());
  return wall;
}

Parameters wall_parameters(const WallSpec& spec, const Wall& wall) {
  const Eigen::Index n = wall.size();
  double outer = 0;
  for (Eigen::Index k = 0; k < n; ++k) outer = std::max(outer, wall.anchor.col(k).head<2>().norm());
  outer += 0.5;  // particle radius

  const double r = spec.diameter / 2;
  Parameters p;
  p.set("diameter", spec.diameter);
  p.set("radius", r);
  p.set("spacing", spec.spacing);
  p.set("jitter", spec.jitter);
  p.set("centre", spec.centre);
  p.set("seed", static_cast<std::int64_t>(spec.seed));
  p.set("outer_radius", outer);
  p.set("outer_diameter", 2 * outer);
  p.set("count", static_cast<std::int64_t>(n));
  p.set("links", static_cast<std::int64_t>(wall.links.size()));
  p.set("z_centres", -0.5);
  p.set("particle_diameter", 1.0);
  p.set("particle_mass", 1.0);
  p.set("lattice", "triangular");
  return p;
}

void write_wall(io::OutputFile& out, const Wall& wall) {
  io::write_particles(out, "wall", ParticleSet{wall.anchor, wall.velocity, std::nullopt});
  const auto n = static_cast<h5::Size>(wall.size());
  h5::write_dataset(out.root(), "particles/wall/anchor", wall.anchor.data(), {n, 3});
  write_wall_links(out, wall);
}

void write_wall_links(io::OutputFile& out, const Wall& wall) {
  const auto m = static_cast<h5::Size>(wall.links.size());
  h5::Handle conn = h5::require_group(out.root(), "connectivity");
  // (stored as int64, the file format's type, whatever the width in memory)
  h5::write_dataset(conn.id(), "wall_links", wall.links.empty() ? nullptr : wall.links[0].data(), {m, 2},
                    {h5::Storage::i64, true});
  h5::write_dataset(conn.id(), "wall_rest_length", wall.rest.data(), {m});
  for (const char* name : {"wall_links", "wall_rest_length"}) {
    h5::Handle d = h5::open_dataset(conn, name);
    h5::write_attr_reference(d, "particles_group", out.root(), "/particles/wall");
  }
}

Wall read_wall_topology(const io::InputFile& in) {
  Wall wall;
  ParticleSet particles = in.particles("wall", 0);
  const auto n = particles.size();
  wall.velocity = std::move(particles.velocity);
  h5::Dims dims;
  const auto anchor = h5::read_dataset<double>(in.root(), "particles/wall/anchor", &dims);
  if (dims.size() != 2 || dims[1] != 3 || static_cast<Eigen::Index>(dims[0]) != n)
    fail("{}: /particles/wall/anchor must be [{}][3]", in.path(), n);
  wall.anchor = Eigen::Map<const Eigen::Matrix3Xd>(anchor.data(), 3, n);
  const auto links = h5::read_dataset<std::int64_t>(in.root(), "connectivity/wall_links", &dims);
  if (dims.size() != 2 || dims[1] != 2) fail("{}: /connectivity/wall_links must be [M][2]", in.path());
  const auto rest = h5::read_dataset<double>(in.root(), "connectivity/wall_rest_length");
  if (rest.size() != dims[0])
    fail("{}: /connectivity/wall_rest_length must have one entry per link", in.path());
  // H5MD's particles_group names the particles the links index; a NULL one (checkpoints of
  // earlier versions, whose copies lost it) names nothing and is let through.
  for (const char* name : {"wall_links", "wall_rest_length"}) {
    const h5::Handle d = h5::open_dataset(in.root(), std::string("connectivity/") + name);
    if (const auto target = h5::read_attr_reference(d, "particles_group"); target && !target->empty() && *target != "/particles/wall")
      fail("{}: /connectivity/{} has particles_group {}, not /particles/wall", in.path(), name, *target);
  }
  for (std::size_t k = 0; k < rest.size(); ++k) {
    const std::int64_t a = links[2 * k], b = links[2 * k + 1];
    if (a < 0 || b < 0 || a >= n || b >= n || a == b)
      fail("{}: /connectivity/wall_links row {} names particles ({}, {}) out of [0, {})", in.path(), k, a, b, n);
    if (!std::isfinite(rest[k]) || rest[k] <= 0)
      fail("{}: /connectivity/wall_rest_length row {} is not a positive length", in.path(), k);
    wall.links.push_back({static_cast<std::int32_t>(a), static_cast<std::int32_t>(b)});
    wall.rest.push_back(rest[k]);
  }
  return wall;
}

void run_wallgen(const WallSpec& spec, const std::string& output, const io::Provenance& prov) {
  const Wall wall = build_wall(spec);
  io::OutputFile out(output, prov);
  out.write_parameters(wall_parameters(spec, wall));
  write_wall(out, wall);
  out.commit();
}

}  // namespace gj::scene
