#include "scene/jet.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.hpp"
#include "core/random.hpp"

namespace gj::scene {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kLattice = 1.41421356237309505;  // a = sqrt(2) d
constexpr double kHalf = kLattice / 2;            // spacing of the (001) planes
constexpr double kEdgeTol = 1e-9;                 // sites on the boundary count as inside
constexpr std::int64_t kMaxSites = 500'000'000;
}  // namespace

void JetSpec::validate() const {
  if (diameter && area) throw UsageError("give either --diameter or --area (with --aspect), not both");
  if (!diameter && !area) throw UsageError("give the cross-section: --diameter D, or --area A --aspect L");
  if (length && count) throw UsageError("give either --length or --count, not both");
  if (!length && !count) throw UsageError("give the jet's extent: --length L or --count N");
  auto check = [](bool ok, const char* what, double v, const char* want) {
    if (!ok || !std::isfinite(v)) fail("{} {:g} is out of range: {}", what, v, want);
  };
  if (diameter) check(*diameter > 0 && *diameter <= 1e4, "--diameter", *diameter, "must be in (0, 1e4]");
  if (area) check(*area > 0 && *area <= 1e8, "--area", *area, "must be in (0, 1e8]");
  check(aspect >= 1 && aspect <= 1e3, "--aspect", aspect, "must be in [1, 1000]");
  if (diameter && aspect != 1) throw UsageError("--aspect needs --area (a circular jet has aspect 1)");
  if (length) check(*length > 0 && *length <= kMaxTop, "--length", *length, "must be in (0, 999999]");
  if (count && (*count < 1 || *count > kMaxSites))
    fail("--count {} is out of range: must be in [1, {}]", *count, kMaxSites);
  check(fill > 0 && fill <= 1, "--fill", fill, "must be in (0, 1]");
  check(speed >= 0 && speed <= 1e3, "--speed", speed, "must be in [0, 1000]");
  check(gap >= 0 && gap <= kMaxTop, "--gap", gap, "must be in [0, 999999]");
  if (length && gap + *length > kMaxTop)
    fail("--gap {:g} with --length {:g} is out of range: gap + length must be at most 999999 d (demrun "
         "refuses positions beyond 1e6 d)",
         gap, *length);
}

std::pair<double, double> semi_axes(const JetSpec& spec) {
  if (spec.diameter) return {*spec.diameter / 2, *spec.diameter / 2};
  const double a = std::sqrt(*spec.area * spec.aspect / kPi);
  const double b = std::sqrt(*spec.area / (kPi * spec.aspect));
  return {a, b};
}

namespace {

// How the lattice sits in the plane: site (p, q) of the lattice's own frame is at
// R(angle) (p a/2 + ox, q a/2 + oy).
struct Placement {
  double angle = 0, ox = 0, oy = 0;
};

// The fcc sites of one (001) plane k (z = z0 + k a/2) inside the ellipse, in a fixed order.
// In units of a/2 the fcc sites are the integer points (p, q, k) with p + q + k even.
void plane_sites(int k, double ax, double by, double z, const Placement& at, std::vector<Eigen::Vector3d>& out) {
  const bool turned = at.angle != 0 || at.ox != 0 || at.oy != 0;
  const double reach = turned ? std::max(ax, by) + kLattice : 0;  // the ellipse seen from any angle
  const int pmax = static_cast<int>(std::ceil((turned ? reach : ax) / kHalf)) + 1;
  const int qmax = static_cast<int>(std::ceil((turned ? reach : by) / kHalf)) + 1;
  const double c = std::cos(at.angle), s = std::sin(at.angle);
  for (int q = -qmax; q <= qmax; ++q)
    for (int p = -pmax; p <= pmax; ++p) {
      if (((p + q + k) % 2 + 2) % 2 != 0) continue;
      double x = p * kHalf, y = q * kHalf;
      if (turned) {
        const double u = x + at.ox, v = y + at.oy;
        x = c * u - s * v;
        y = s * u + c * v;
      }
      if ((x * x) / (ax * ax) + (y * y) / (by * by) <= 1 + kEdgeTol) out.emplace_back(x, y, z);
    }
}

std::int64_t vacancies_for(std::int64_t sites, double fill) {
  return std::llround((1 - fill) * static_cast<double>(sites));
}

}  // namespace

Jet build_jet(const JetSpec& spec) {
  spec.validate();
  const auto [ax, by] = semi_axes(spec);
  const double z0 = spec.gap + 0.5;  // lowest centre: its surface is `gap` above z = 0
  Rng rng(derive_seed(spec.seed, "jetgen/vacancies"));
  Placement at;
  if (spec.random_orientation) {  // a stream of its own: the vacancies' draws stay the same
    Rng turn(derive_seed(spec.seed, "jetgen/orientation"));
    at.angle = 2 * kPi * turn.uniform();
    at.ox = kLattice * turn.uniform();
    at.oy = kLattice * turn.uniform();
  }

  std::vector<Eigen::Vector3d> sites;
  int planes = 0;
  if (spec.length) {
    // Planes with z0 <= z < z0 + L.
    planes = static_cast<int>(std::ceil(*spec.length / kHalf - kEdgeTol));
    for (int k = 0; k < planes; ++k) {
      plane_sites(k, ax, by, z0 + k * kHalf, at, sites);
      if (static_cast<std::int64_t>(sites.size()) > kMaxSites) fail("jet too large (over {} sites)", kMaxSites);
    }
  } else {
    // Add planes until M sites leave at least N grains, then keep the lowest M sites, the top
    // plane's share chosen at random so that the top layer stays uniform.
    std::vector<Eigen::Vector3d> plane;
    for (;;) {
      if (spec.gap + (planes + 1) * kHalf > kMaxTop)
        fail("--count {} with --gap {:g} is out of range: the jet would reach beyond gap + length = 999999 d "
             "(demrun refuses positions beyond 1e6 d; a wider cross-section holds the grains in less length)",
             *spec.count, spec.gap);
      plane.clear();
      plane_sites(planes, ax, by, z0 + planes * kHalf, at, plane);
      if (plane.empty()) fail("the cross-section is too small to hold a lattice site");
      ++planes;
      const auto before = static_cast<std::int64_t>(sites.size());
      const auto total = before + static_cast<std::int64_t>(plane.size());
      if (total - vacancies_for(total, spec.fill) < *spec.count) {
        sites.insert(sites.end(), plane.begin(), plane.end());
        continue;
      }
      std::int64_t m = before;
      while (m - vacancies_for(m, spec.fill) < *spec.count) ++m;
      const auto take = static_cast<std::size_t>(m - before);
      for (std::size_t i = 0; i < take; ++i)
        std::swap(plane[i], plane[i + rng.below(plane.size() - i)]);
      std::sort(plane.begin(), plane.begin() + static_cast<std::ptrdiff_t>(take),
                [](const auto& a, const auto& b) { return a.y() < b.y() || (a.y() == b.y() && a.x() < b.x()); });
      sites.insert(sites.end(), plane.begin(), plane.begin() + static_cast<std::ptrdiff_t>(take));
      break;
    }
  }
  const auto n_sites = static_cast<std::int64_t>(sites.size());
  if (n_sites == 0) fail("the jet holds no lattice site (cross-section or length too small)");
  std::int64_t n_vac = vacancies_for(n_sites, spec.fill);
  if (spec.count) n_vac = n_sites - *spec.count;  // the rounding may leave one grain too many
  const std::int64_t n = n_sites - n_vac;
  if (n < 1) fail("--fill {:g} leaves no grain in a jet of {} sites", spec.fill, n_sites);

  // Exactly n_vac distinct sites, by a partial Fisher-Yates shuffle.
  std::vector<std::int64_t> order(static_cast<std::size_t>(n_sites));
  std::iota(order.begin(), order.end(), 0);
  std::vector<char> removed(order.size(), 0);
  for (std::int64_t i = 0; i < n_vac; ++i) {
    const auto j = i + static_cast<std::int64_t>(rng.below(static_cast<std::uint64_t>(n_sites - i)));
    std::swap(order[static_cast<std::size_t>(i)], order[static_cast<std::size_t>(j)]);
    removed[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])] = 1;
  }

  Jet jet;
  jet.grains.resize(n);
  Eigen::Index g = 0;
  for (std::size_t s = 0; s < sites.size(); ++s) {
    if (removed[s]) continue;
    jet.grains.position.col(g) = sites[s];
    jet.grains.velocity.col(g) = Eigen::Vector3d(0, 0, -spec.speed);
    ++g;
  }

  const double length = planes * kHalf;
  const double area = kPi * ax * by;
  const double l = ax / by;
  Parameters& p = jet.params;
  if (spec.diameter) p.set("diameter", *spec.diameter);
  p.set("area", area);
  p.set("aspect", l);
  p.set("semi_axis_x", ax);
  p.set("semi_axis_y", by);
  p.set("equivalent_diameter", 2 * std::sqrt(ax * by));
  p.set("eccentricity", (l * l - 1) / (l * l + 1));
  p.set("length", length);
  if (spec.count) p.set("count_requested", *spec.count);
  p.set("fill", spec.fill);
  p.set("fill_realised", static_cast<double>(n) / static_cast<double>(n_sites));
  p.set("phi0", kPhiFcc * static_cast<double>(n) / static_cast<double>(n_sites));
  p.set("sites", n_sites);
  p.set("vacancies", n_vac);
  p.set("count", n);
  p.set("planes", std::int64_t{planes});
  p.set("seed", static_cast<std::int64_t>(spec.seed));
  p.set("speed", spec.speed);
  p.set("gap", spec.gap);
  p.set("z_lowest", z0);
  if (spec.random_orientation) {
    p.set("orientation", "random");
    p.set("lattice", "fcc, cube axes turned about z by lattice_angle, origin at lattice_offset, "
                     "nearest-neighbour distance 1 d");
    p.set("lattice_angle", at.angle);
    p.set("lattice_offset", std::vector<double>{at.ox, at.oy});
  } else {
    p.set("lattice", "fcc, cube axes along x y z, nearest-neighbour distance 1 d");
  }
  p.set("lattice_constant", kLattice);
  return jet;
}

void run_jetgen(const JetSpec& spec, const std::string& output, const io::Provenance& prov) {
  const Jet jet = build_jet(spec);
  io::OutputFile out(output, prov);
  out.write_parameters(jet.params);
  io::write_particles(out, "grains", jet.grains);
  out.commit();
}

}  // namespace gj::scene
