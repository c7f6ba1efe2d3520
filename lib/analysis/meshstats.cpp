#include "analysis/meshstats.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>

#include <Eigen/Dense>

#include "core/error.hpp"
#include "io/tsv.hpp"

namespace gj::analysis {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const char* const kAxis[3] = {"r", "theta", "z"};

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// Running mean and co-moment matrix of D-vectors (Welford), mergeable (Chan et al. 1979).
template <int D>
struct Moments {
  using V = Eigen::Matrix<double, D, 1>;
  using M = Eigen::Matrix<double, D, D>;
  double n = 0;
  V mean = V::Zero();
  M m2 = M::Zero();  // sum (x - mean)(x - mean)^T

  void add(const V& x) {
    n += 1;
    const V delta = x - mean;
    mean += delta / n;
    m2.noalias() += delta * (x - mean).transpose();
  }
  void merge(const Moments& o) {
    if (o.n == 0) return;
    if (n == 0) {
      *this = o;
      return;
    }
    const double total = n + o.n;
    const V delta = o.mean - mean;
    mean += delta * (o.n / total);
    m2 += o.m2 + delta * delta.transpose() * (n * o.n / total);
    n = total;
  }
  [[nodiscard]] M comoment() const { return (m2 + m2.transpose()) / 2; }
};

struct RingAccum {
  Moments<3> v;            // cylindrical velocity
  Moments<3> w;            // cylindrical spin
  Mat3 virial = Mat3::Zero();  // sum of the rotated W_i
  Moments<2> low, up;      // (z, v_r) in the half-cells
  // The fluctuations about the other mean flows (MeanFlow); only the one in use is filled.
  std::vector<Moments<3>> slab_v, slab_w;  // slab: per slab
  Moments<4> fit_v, fit_w;                 // fit: (z, v'), (z, w')
  Mat3 frame_v = Mat3::Zero(), frame_w = Mat3::Zero();  // frame: sum of the frames' co-moments
  void merge(const RingAccum& o) {
    v.merge(o.v);
    w.merge(o.w);
    virial += o.virial;
    low.merge(o.low);
    up.merge(o.up);
    for (std::size_t j = 0; j < slab_v.size(); ++j) {
      slab_v[j].merge(o.slab_v[j]);
      slab_w[j].merge(o.slab_w[j]);
    }
    fit_v.merge(o.fit_v);
    fit_w.merge(o.fit_w);
    frame_v += o.frame_v;
    frame_w += o.frame_w;
  }
};

// The co-moment sum u u^T about the fitted line a + b z: the Schur complement of C_zz in the
// co-moment of (z, x), i.e. C_xx - C_xz C_zx / C_zz (no slope where all z coincide).
Mat3 about_line(const Moments<4>& zx) {
  const Eigen::Matrix4d c = zx.comoment();
  const Mat3 cxx = c.bottomRightCorner<3, 3>();
  const double czz = c(0, 0);
  if (!(czz > 0)) return cxx;
  const Vec3 cxz = c.bottomLeftCorner<3, 1>();
  return cxx - cxz * cxz.transpose() / czz;
}

// sum u u^T (velocity) and sum (w - w_bar)(w - w_bar)^T (spin) of a ring, with the mean flow
// `mf` subtracted.
Mat3 fluctuation(const RingAccum& ra, MeanFlow mf, bool spin) {
  switch (mf) {
    case MeanFlow::mesh: return spin ? ra.w.comoment() : ra.v.comoment();
    case MeanFlow::frame: {
      const Mat3& m2 = spin ? ra.frame_w : ra.frame_v;
      return (m2 + m2.transpose()) / 2;
    }
    case MeanFlow::slab: {
      Mat3 sum = Mat3::Zero();
      for (const auto& mo : spin ? ra.slab_w : ra.slab_v) sum += mo.comoment();
      return sum;
    }
    case MeanFlow::fit: return about_line(spin ? ra.fit_w : ra.fit_v);
  }
  return Mat3::Constant(kNaN);
}

struct SeedAccum {
  double frames = 0;
  std::vector<RingAccum> ring;
  std::vector<Moments<2>> shifted;  // (r, v_z)
  SeedAccum(int rings, int slabs) : ring(static_cast<std::size_t>(rings)), shifted(static_cast<std::size_t>(rings + 1)) {
    for (auto& ra : ring) {
      ra.slab_v.resize(static_cast<std::size_t>(slabs));
      ra.slab_w.resize(static_cast<std::size_t>(slabs));
    }
  }
  void merge(const SeedAccum& o) {
    frames += o.frames;
    for (std::size_t k = 0; k < ring.size(); ++k) ring[k].merge(o.ring[k]);
    for (std::size_t j = 0; j < shifted.size(); ++j) shifted[j].merge(o.shifted[j]);
  }
};

// The rotation into (r, theta, z) at a grain's azimuth; the axis itself gets theta = 0.
Mat3 rotation(double x, double y) {
  const double r = std::hypot(x, y);
  const double c = r > 0 ? x / r : 1.0, s = r > 0 ? y / r : 0.0;
  Mat3 q;
  q << c, s, 0, -s, c, 0, 0, 0, 1;
  return q;
}

// The fields of one accumulator (one seed, or the pool), in output order.
std::vector<NamedField> ring_fields(const SeedAccum& a, const CylMesh& mesh, double m, double d,
                                    bool spin, MeanFlow mf) {
  const auto K = static_cast<std::size_t>(mesh.rings);
  auto nan = [K](std::size_t width = 1) { return std::vector<double>(K * width, kNaN); };
  std::vector<double> n = nan(), phi = nan(), Tg = nan(), P = nan(), Drz = nan(), dvr = nan(),
                      dvz = nan(), R = nan(), sigma = nan(9), sigma_c = nan(9);
  std::vector<double> v[3] = {nan(), nan(), nan()}, T[3] = {nan(), nan(), nan()},
                      Pa[3] = {nan(), nan(), nan()};
  const double F = a.frames;
  for (std::size_t k = 0; k < K && F > 0; ++k) {
    const RingAccum& ra = a.ring[k];
    const double V = mesh.volume(static_cast<int>(k));
    const double N = ra.v.n;
    n[k] = N / (F * V);
    phi[k] = n[k] * kPi * d * d * d / 6;
    const Mat3 C = fluctuation(ra, mf, false);
    const Mat3 s_con = ra.virial / (F * V);
    const Mat3 s = m * C / (F * V) + s_con;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        sigma[9 * k + static_cast<std::size_t>(3 * i + j)] = s(i, j);
        sigma_c[9 * k + static_cast<std::size_t>(3 * i + j)] = s_con(i, j);
      }
    P[k] = s.trace() / 3;
    for (int i = 0; i < 3; ++i) Pa[i][k] = s(i, i);
    if (N > 0) {
      for (int i = 0; i < 3; ++i) {
        v[i][k] = ra.v.mean(i);
        T[i][k] = m * C(i, i) / N;
      }
      Tg[k] = (T[0][k] + T[1][k] + T[2][k]) / 3;
      if (spin) R[k] = (m * d * d / 10) * fluctuation(ra, mf, true).trace() / (3 * N);
    }
    // d v_r / dz at z = dz/2 from the two half-cells of ring k.
    if (ra.low.n > 0 && ra.up.n > 0 && ra.up.mean(0) > ra.low.mean(0))
      dvr[k] = (ra.up.mean(1) - ra.low.mean(1)) / (ra.up.mean(0) - ra.low.mean(0));
    // d v_z / dr at the ring centre from the shifted rings k and k+1 on either side of it.
    const Moments<2>& inner = a.shifted[k];
    const Moments<2>& outer = a.shifted[k + 1];
    if (inner.n > 0 && outer.n > 0 && outer.mean(0) > inner.mean(0))
      dvz[k] = (outer.mean(1) - inner.mean(1)) / (outer.mean(0) - inner.mean(0));
    Drz[k] = (dvr[k] + dvz[k]) / 2;
  }
  std::vector<NamedField> out;
  auto put = [&](const char* name, std::vector<double> value, int width = 1) {
    out.push_back(NamedField{name, width, std::move(value), {}});
  };
  put("n", n);
  put("phi", phi);
  put("v_r", v[0]);
  put("v_theta", v[1]);
  put("v_z", v[2]);
  put("T_r", T[0]);
  put("T_theta", T[1]);
  put("T_z", T[2]);
  put("T_g", Tg);
  put("P", P);
  put("P_r", Pa[0]);
  put("P_theta", Pa[1]);
  put("P_z", Pa[2]);
  put("D_rz", Drz);
  put("dvr_dz", dvr);
  put("dvz_dr", dvz);
  put("sigma", sigma, 9);
  put("sigma_contact", sigma_c, 9);
  if (spin) put("R", R);
  return out;
}

// Standard error over seeds of one entry: sample std (divisor S'-1) / sqrt(S') over the S'
// seeds where it is finite; 0 below two seeds.
double sem_of(const std::vector<double>& per_seed) {
  double s = 0, mean = 0;
  std::size_t count = 0;
  for (double x : per_seed)
    if (std::isfinite(x)) {
      ++count;
      const double delta = x - mean;
      mean += delta / static_cast<double>(count);
      s += delta * (x - mean);
    }
  if (count < 2) return 0;
  return std::sqrt(s / static_cast<double>(count - 1)) / std::sqrt(static_cast<double>(count));
}

// Fourth moments and histograms of c_a (second pass), for one normalisation (a seed or the pool).
struct VdfAccum {
  std::vector<double> c4, count;  // rings x 3
  std::vector<double> hist[3];
  double region_c4[3] = {0, 0, 0}, region_count[3] = {0, 0, 0};
  VdfAccum(int rings, int bins) : c4(static_cast<std::size_t>(3 * rings), 0.0), count(c4) {
    for (auto& h : hist) h.assign(static_cast<std::size_t>(bins), 0.0);
  }
};

Plateau plateau_of(const std::string& what, const std::vector<std::vector<double>>& per_seed) {
  Plateau p;
  p.what = what;
  Moments<1> a, b;
  for (const auto& xs : per_seed) {
    const std::size_t half = xs.size() / 2;
    for (std::size_t i = 0; i < half; ++i) {
      a.add(Eigen::Matrix<double, 1, 1>(xs[i]));
      b.add(Eigen::Matrix<double, 1, 1>(xs[xs.size() - half + i]));
    }
  }
  if (a.n < 2 || b.n < 2) return p;
  p.checked = true;
  p.first = a.mean(0);
  p.second = b.mean(0);
  p.se = std::sqrt(a.m2(0, 0) / (a.n - 1) / a.n + b.m2(0, 0) / (b.n - 1) / b.n);
  const double delta = std::abs(p.second - p.first);
  p.steady = !(delta > 0.1 * std::abs(p.first + p.second) / 2 && delta > 3 * p.se);
  return p;
}

void check_finite_spec(std::optional<double> x, const char* option) {
  if (x && !std::isfinite(*x)) fail("{} {:g} is not a finite number", option, *x);
}

}  // namespace

const char* name_of(MeanFlow m) {
  switch (m) {
    case MeanFlow::mesh: return "mesh";
    case MeanFlow::frame: return "frame";
    case MeanFlow::slab: return "slab";
    case MeanFlow::fit: return "fit";
  }
  return "?";
}

MeanFlow mean_flow_of(const std::string& name) {
  for (MeanFlow m : {MeanFlow::mesh, MeanFlow::frame, MeanFlow::slab, MeanFlow::fit})
    if (name == name_of(m)) return m;
  throw UsageError(fmt::format("--mean-flow '{}' is not one of mesh, frame, slab, fit", name));
}

// --- CylMesh -----------------------------------------------------------------------------------

std::vector<double> CylMesh::r_edges() const {
  std::vector<double> e(static_cast<std::size_t>(rings + 1));
  for (int k = 0; k <= rings; ++k) e[static_cast<std::size_t>(k)] = k * dr;
  return e;
}

double CylMesh::volume(int k) const { return kPi * dr * dr * (2 * k + 1) * dz; }

int CylMesh::ring(double r, double z) const {
  if (!(z > 0 && z < dz) || !(r >= 0)) return -1;
  const double k = std::floor(r / dr);
  return k < rings ? static_cast<int>(k) : -1;
}

int CylMesh::shifted(double r, double z) const {
  if (!(z > 0 && z < dz) || !(r >= 0)) return -1;
  const double j = std::floor(r / dr + 0.5);
  return j <= rings ? static_cast<int>(j) : -1;
}

// --- spec, window, inputs ----------------------------------------------------------------------

void MeshStatsSpec::validate() const {
  if (inputs.empty()) throw UsageError("give at least one trajectory");
  check_finite_spec(tmin, "--tmin");
  check_finite_spec(tmax, "--tmax");
  if (tmin && tmax && *tmin > *tmax) fail("--tmin {:g} is after --tmax {:g}", *tmin, *tmax);
  if (dz && !(*dz > 0 && *dz <= 1e6)) fail("--dz {:g} is out of range: must be in (0, 1e6]", *dz);
  if (r_tar && !(*r_tar > 0 && *r_tar <= 1e6))
    fail("--r-tar {:g} is out of range: must be in (0, 1e6]", *r_tar);
  if (rings < 1 || rings > 10000) fail("--rings {} is out of range: must be in [1, 10000]", rings);
  if (bins < 1 || bins > 100000) fail("--bins {} is out of range: must be in [1, 100000]", bins);
  if (!(c_max > 0 && c_max <= 1e3)) fail("--c-max {:g} is out of range: must be in (0, 1000]", c_max);
  if (slab_dz && mean_flow != MeanFlow::slab)
    throw UsageError(fmt::format("--slab-dz applies to --mean-flow slab only (not {})", name_of(mean_flow)));
  check_finite_spec(slab_dz, "--slab-dz");
  if (slab_dz && !(*slab_dz > 0 && *slab_dz <= 1e6))
    fail("--slab-dz {:g} is out of range: must be in (0, 1e6]", *slab_dz);
}

TimeWindow default_window(const io::InputFile& in) {
  const auto jet = in.maybe_parameters("jetgen");
  const char* ask = "give --tmin and --tmax";
  if (!jet) fail("{}: no /parameters/jetgen to derive the steady window from: {}", in.path(), ask);
  for (const char* key : {"gap", "speed", "length"})
    if (!jet->has(key))
      fail("{}: /parameters/jetgen has no '{}' to derive the steady window from: {}", in.path(),
           key, ask);
  const std::string where = in.path() + ": /parameters/jetgen";
  const double gap = jet->real("gap", where), u0 = jet->real("speed", where),
               length = jet->real("length", where);
  if (!(u0 > 0) || !std::isfinite(gap) || !std::isfinite(length))
    fail("{}: the jet's speed {:g} gives no steady window: {}", in.path(), u0, ask);
  const double t_imp = gap / u0;
  TimeWindow w{t_imp + 50, t_imp + length / u0 - 30};
  if (!(w.tmax > w.tmin))
    fail("{}: the default steady window [t_imp + 50, t_imp + L/u0 - 30] = [{:g}, {:g}] is empty "
         "(jet length L = {:g} d is too short): {}",
         in.path(), w.tmin, w.tmax, length, ask);
  return w;
}

void check_inputs(const std::vector<Trajectory>& inputs) {
  for (const auto& t : inputs) t.require_virial();
  require_same_scene(inputs);
}

const NamedField& MeshStats::field(const std::string& name) const {
  for (const auto& fld : fields)
    if (fld.name == name) return fld;
  throw std::out_of_range("no field " + name);
}

std::size_t MeshStats::total_frames() const {
  std::size_t n = 0;
  for (auto count : frames) n += count;
  return n;
}

// --- the two passes ----------------------------------------------------------------------------

MeshStats compute_meshstats(const MeshStatsSpec& spec, const std::vector<Trajectory>& inputs) {
  spec.validate();
  if (inputs.empty()) throw UsageError("give at least one trajectory");
  const io::InputFile& first = inputs.front().file();
  MeshStats out;
  out.spin = std::all_of(inputs.begin(), inputs.end(), [](const auto& t) { return t.has_spin(); });
  if (const auto units = first.maybe_parameters("units")) {
    if (units->has("m")) out.mass = units->real("m", first.path() + ": /parameters/units");
    if (units->has("d")) out.diameter = units->real("d", first.path() + ": /parameters/units");
  }
  const double m = out.mass, d = out.diameter;

  // The mesh.
  if (spec.r_tar) {
    out.r_tar = *spec.r_tar;
  } else {
    const auto wall = first.maybe_parameters("wallgen");
    if (!wall || !wall->has("diameter"))
      fail("{}: no /parameters/wallgen diameter to size the rings: give --r-tar", first.path());
    out.r_tar = wall->real("diameter", first.path() + ": /parameters/wallgen") / 2;
    if (!(out.r_tar > 0 && std::isfinite(out.r_tar)))
      fail("{}: /parameters/wallgen diameter {:g} cannot size the rings: give --r-tar",
           first.path(), 2 * out.r_tar);
  }
  out.mesh = CylMesh{out.r_tar / 5, spec.dz.value_or(5 * d), spec.rings};
  const CylMesh& mesh = out.mesh;
  const auto K = static_cast<std::size_t>(mesh.rings);

  // The mean flow subtracted; slabs that tile 0 < z < dz exactly, so that every slab's share of
  // the gradient is the same (g^2 slab_dz^2 / 12).
  const MeanFlow mf = spec.mean_flow;
  out.mean_flow = mf;
  if (mf == MeanFlow::slab) {
    out.slab_dz = spec.slab_dz.value_or(d);
    const double n_slab = std::round(mesh.dz / out.slab_dz);
    if (!(n_slab >= 1) || std::abs(n_slab * out.slab_dz - mesh.dz) > 1e-9 * mesh.dz)
      fail("--slab-dz {:g} does not divide the region's height dz = {:g}: give dz / n for a whole n",
           out.slab_dz, mesh.dz);
    if (n_slab * static_cast<double>(K) > 1e5)
      fail("--slab-dz {:g} makes {:g} slabs in each of {} rings: at most 100000 cells in all",
           out.slab_dz, n_slab, K);
    out.slabs = static_cast<int>(n_slab);
  }
  const int slabs = out.slabs;
  // The slab of a grain in 0 < z < dz.
  auto slab_of = [&](double z) {
    const double j = std::floor(z * slabs / mesh.dz);
    return static_cast<std::size_t>(std::clamp(j, 0.0, static_cast<double>(slabs - 1)));
  };

  // The window: the user's, or the default steady one, which must lie inside every run.
  if (spec.tmin && spec.tmax) {
    out.window = {*spec.tmin, *spec.tmax};
    out.window_source = "--tmin/--tmax";
  } else {
    const TimeWindow w = default_window(first);
    out.default_window = true;
    out.window = {spec.tmin.value_or(w.tmin), spec.tmax.value_or(w.tmax)};
    out.window_source = spec.tmin   ? "--tmin, then the default steady window's end t_imp + L/u0 - 30"
                        : spec.tmax ? "the default steady window's start t_imp + 50, then --tmax"
                                    : "default steady window t_imp + 50 .. t_imp + L/u0 - 30";
    if (out.window.tmin > out.window.tmax)
      fail("the window [{:g}, {:g}] is empty: give --tmin and --tmax", out.window.tmin,
           out.window.tmax);
    // (an interrupted run ends early by nature: it is used as far as it goes, with a warning)
    for (const auto& t : inputs) {
      const double t0 = t.times().front(), t1 = t.times().back();
      if ((!spec.tmin && out.window.tmin < t0) || (!spec.tmax && out.window.tmax > t1 && !interrupted(t.file())))
        fail("{}: the default steady window [{:g}, {:g}] is outside the run's frames [{:g}, {:g}]:"
             " give --tmin and --tmax",
             t.path(), out.window.tmin, out.window.tmax, t0, t1);
    }
  }
  for (const auto& t : inputs)
    if (t.frames_in(out.window).empty())
      fail("{}: no frames in the window [{:g}, {:g}] (the run's frames span [{:g}, {:g}])",
           t.path(), out.window.tmin, out.window.tmax, t.times().front(), t.times().back());

  // Pass 1: means, co-moments, virials, staggered cells; per seed.
  const std::size_t S = inputs.size();
  std::vector<SeedAccum> seed(S, SeedAccum(mesh.rings, slabs));
  // frame: this frame's ring means and co-moments, added to the seed's once the frame is read.
  std::vector<Moments<3>> frame_v, frame_w;
  FrameRequest req1;
  req1.spin = out.spin;
  req1.virial = true;
  std::vector<std::vector<double>> region_count(S);
  out.frames = for_each_frame(inputs, out.window, req1, [&](const Frame& f) {
    SeedAccum& A = seed[f.input];
    A.frames += 1;
    double in_region = 0;
    if (mf == MeanFlow::frame) {
      frame_v.assign(K, Moments<3>());
      frame_w.assign(K, Moments<3>());
    }
    for (Eigen::Index i = 0; i < f.size(); ++i) {
      if (!f.in_flight(i)) continue;
      const double x = f.position(0, i), y = f.position(1, i), z = f.position(2, i);
      const double r = std::hypot(x, y);
      const int j = mesh.shifted(r, z);
      if (j < 0) continue;
      const Mat3 q = rotation(x, y);
      const Vec3 v = q * f.velocity.col(i);
      A.shifted[static_cast<std::size_t>(j)].add(Vec2(r, v(2)));
      const int k = mesh.ring(r, z);
      if (k < 0) continue;
      RingAccum& ra = A.ring[static_cast<std::size_t>(k)];
      in_region += 1;
      ra.v.add(v);
      const Vec3 w = out.spin ? Vec3(q * f.angular_velocity->col(i)) : Vec3::Zero();
      if (out.spin) ra.w.add(w);
      switch (mf) {
        case MeanFlow::mesh: break;
        case MeanFlow::frame:
          frame_v[static_cast<std::size_t>(k)].add(v);
          if (out.spin) frame_w[static_cast<std::size_t>(k)].add(w);
          break;
        case MeanFlow::slab:
          ra.slab_v[slab_of(z)].add(v);
          if (out.spin) ra.slab_w[slab_of(z)].add(w);
          break;
        case MeanFlow::fit:
          ra.fit_v.add(Eigen::Vector4d(z, v(0), v(1), v(2)));
          if (out.spin) ra.fit_w.add(Eigen::Vector4d(z, w(0), w(1), w(2)));
          break;
      }
      const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> W(f.virial->col(i).data());
      ra.virial.noalias() += q * W * q.transpose();
      (z < mesh.dz / 2 ? ra.low : ra.up).add(Vec2(z, v(0)));
    }
    region_count[f.input].push_back(in_region);
    if (mf == MeanFlow::frame)
      for (std::size_t k = 0; k < K; ++k) {
        A.ring[k].frame_v += frame_v[k].m2;
        A.ring[k].frame_w += frame_w[k].m2;
      }
  });
  // Is the window steady? The grains in the rings and, where demrun recorded it, the force on
  // the target (its axial component if it is a vector).
  out.plateaus.push_back(plateau_of("region_count", region_count));
  std::vector<std::vector<double>> force(S);
  bool have_force = true;
  for (std::size_t s = 0; s < S && have_force; ++s) {
    const auto series = inputs[s].file().observable("target_force");
    if (!series) {
      have_force = false;
      break;
    }
    for (std::size_t i = 0; i < series->time.size(); ++i)
      if (out.window.contains(series->time[i]))
        force[s].push_back(series->value[(i + 1) * series->width - 1]);
  }
  if (have_force) out.plateaus.push_back(plateau_of("target_force", force));
  SeedAccum pool(mesh.rings, slabs);
  for (const auto& a : seed) pool.merge(a);
  out.samples.resize(K);
  for (std::size_t k = 0; k < K; ++k) out.samples[k] = static_cast<std::int64_t>(pool.ring[k].v.n);

  out.fields = ring_fields(pool, mesh, m, d, out.spin, mf);
  std::vector<std::vector<NamedField>> per_seed;
  for (const auto& a : seed) per_seed.push_back(ring_fields(a, mesh, m, d, out.spin, mf));
  for (std::size_t q = 0; q < out.fields.size(); ++q) {
    NamedField& fld = out.fields[q];
    fld.sem.assign(fld.value.size(), 0.0);
    std::vector<double> xs(S);
    for (std::size_t e = 0; e < fld.value.size(); ++e) {
      for (std::size_t s = 0; s < S; ++s) xs[s] = per_seed[s][q].value[e];
      fld.sem[e] = sem_of(xs);
    }
  }
  for (const auto& fld : out.fields)
    for (std::size_t e = 0; e < fld.value.size(); ++e)
      if (std::isinf(fld.value[e]))
        fail("field {} is infinite in ring {}: the input holds values too large to average",
             fld.name, e / static_cast<std::size_t>(fld.width));

  // Pass 2: the velocity distributions about each ring's v_bar (the mean flow mf), in units of
  // sqrt(T_a/m).
  const int B = spec.bins;
  const double width = 2 * spec.c_max / B;
  out.bin_edges.resize(static_cast<std::size_t>(B + 1));
  out.bins.resize(static_cast<std::size_t>(B));
  for (int b = 0; b <= B; ++b) out.bin_edges[static_cast<std::size_t>(b)] = -spec.c_max + b * width;
  for (int b = 0; b < B; ++b) out.bins[static_cast<std::size_t>(b)] = -spec.c_max + (b + 0.5) * width;
  // Rings on the target: outer edge within R_tar.
  out.vdf_rings = 0;
  for (int k = 0; k < mesh.rings; ++k)
    if ((k + 1) * mesh.dr <= out.r_tar * (1 + 1e-9)) out.vdf_rings = k + 1;
  struct Norm {
    std::vector<Vec3> mean, scale;  // per ring: v_bar, sqrt(T_a/m) (NaN where undefined)
    std::vector<Vec3> slab_mean;    // slab: per ring and slab
    std::vector<Vec3> slope;        // fit: v_bar(z) = mean + slope (z - z0), per ring
    std::vector<double> z0;
  };
  auto norm_of = [&](const SeedAccum& a) {
    Norm nm;
    for (std::size_t k = 0; k < K; ++k) {
      const RingAccum& ra = a.ring[k];
      const auto& mo = ra.v;
      Vec3 sc = Vec3::Constant(kNaN);
      if (mo.n > 0) {
        const Mat3 C = fluctuation(ra, mf, false);
        for (int i = 0; i < 3; ++i) {
          const double var = C(i, i) / mo.n;  // T_a / m
          if (var > 0) sc(i) = std::sqrt(var);
        }
      }
      nm.mean.push_back(mo.n > 0 ? mo.mean : Vec3::Constant(kNaN));
      nm.scale.push_back(sc);
      for (const auto& sl : ra.slab_v) nm.slab_mean.push_back(sl.n > 0 ? sl.mean : Vec3::Constant(kNaN));
      if (mf == MeanFlow::fit) {
        const Eigen::Matrix4d c = ra.fit_v.comoment();
        const Vec3 b = c(0, 0) > 0 ? Vec3(c.bottomLeftCorner<3, 1>() / c(0, 0)) : Vec3::Zero();
        nm.slope.push_back(b);
        nm.z0.push_back(ra.fit_v.mean(0));
        nm.mean.back() = ra.fit_v.n > 0 ? Vec3(ra.fit_v.mean.tail<3>()) : Vec3::Constant(kNaN);
      }
    }
    return nm;
  };
  // The mean a grain's u is taken about; `frame` means are the frame's own (frame_v).
  auto mean_at = [&](const Norm& nm, std::size_t k, double z) -> Vec3 {
    switch (mf) {
      case MeanFlow::mesh: return nm.mean[k];
      case MeanFlow::frame: return frame_v[k].mean;
      case MeanFlow::slab: return nm.slab_mean[k * static_cast<std::size_t>(slabs) + slab_of(z)];
      case MeanFlow::fit: return nm.mean[k] + nm.slope[k] * (z - nm.z0[k]);
    }
    return Vec3::Constant(kNaN);
  };
  const Norm pool_norm = norm_of(pool);
  std::vector<Norm> seed_norm;
  for (const auto& a : seed) seed_norm.push_back(norm_of(a));
  VdfAccum pool_vdf(mesh.rings, B);
  std::vector<VdfAccum> seed_vdf(S, VdfAccum(mesh.rings, B));
  auto tally = [&](VdfAccum& acc, const Norm& nm, std::size_t k, const Vec3& v, double z, bool histogram) {
    const Vec3 mean = mean_at(nm, k, z);
    for (int i = 0; i < 3; ++i) {
      const double sc = nm.scale[k](i);
      if (!std::isfinite(sc)) continue;
      const double c = (v(i) - mean(i)) / sc;
      const double c4 = c * c * c * c;
      acc.c4[3 * k + static_cast<std::size_t>(i)] += c4;
      acc.count[3 * k + static_cast<std::size_t>(i)] += 1;
      if (static_cast<int>(k) < out.vdf_rings) {
        acc.region_c4[i] += c4;
        acc.region_count[i] += 1;
        if (histogram) {
          const double b = std::floor((c + spec.c_max) / width);
          if (b >= 0 && b < B) acc.hist[i][static_cast<std::size_t>(b)] += 1;
        }
      }
    }
  };
  FrameRequest req2;
  for_each_frame(inputs, out.window, req2, [&](const Frame& f) {
    if (mf == MeanFlow::frame) {  // the frame's ring means, as pass 1 found them
      frame_v.assign(K, Moments<3>());
      for (Eigen::Index i = 0; i < f.size(); ++i) {
        if (!f.in_flight(i)) continue;
        const double x = f.position(0, i), y = f.position(1, i), z = f.position(2, i);
        const int k = mesh.ring(std::hypot(x, y), z);
        if (k >= 0) frame_v[static_cast<std::size_t>(k)].add(rotation(x, y) * f.velocity.col(i));
      }
    }
    for (Eigen::Index i = 0; i < f.size(); ++i) {
      if (!f.in_flight(i)) continue;
      const double x = f.position(0, i), y = f.position(1, i), z = f.position(2, i);
      const int k = mesh.ring(std::hypot(x, y), z);
      if (k < 0) continue;
      const Vec3 v = rotation(x, y) * f.velocity.col(i);
      tally(pool_vdf, pool_norm, static_cast<std::size_t>(k), v, z, true);
      tally(seed_vdf[f.input], seed_norm[f.input], static_cast<std::size_t>(k), v, z, false);
    }
  });
  for (int i = 0; i < 3; ++i) {
    auto& fi = out.f[i];
    fi.resize(static_cast<std::size_t>(B));
    const double total = pool_vdf.region_count[i];
    for (int b = 0; b < B; ++b)
      fi[static_cast<std::size_t>(b)] = total > 0 ? pool_vdf.hist[i][static_cast<std::size_t>(b)] / (total * width) : 0.0;
    out.flatness[i] = total > 0 ? pool_vdf.region_c4[i] / total : kNaN;
    std::vector<double> xs(S);
    for (std::size_t s = 0; s < S; ++s)
      xs[s] = seed_vdf[s].region_count[i] > 0 ? seed_vdf[s].region_c4[i] / seed_vdf[s].region_count[i] : kNaN;
    out.flatness_sem[i] = sem_of(xs);
  }
  out.flatness_rings.resize(3 * K);
  for (std::size_t e = 0; e < 3 * K; ++e)
    out.flatness_rings[e] = pool_vdf.count[e] > 0 ? pool_vdf.c4[e] / pool_vdf.count[e] : kNaN;
  return out;
}

// --- output ------------------------------------------------------------------------------------

namespace {

std::string num(double x) {
  if (std::isnan(x)) return "nan";
  return fmt::format("{:.10g}", x);
}

// What c_a is about: the mean flow subtracted.
const char* variable_of(const MeshStats& ms) {
  switch (ms.mean_flow) {
    case MeanFlow::mesh: return "c_a = (v_a - v_bar_a) / sqrt(T_a / m), per ring";
    case MeanFlow::frame: return "c_a = (v_a - v_bar_a) / sqrt(T_a / m), v_bar per ring and frame";
    case MeanFlow::slab: return "c_a = (v_a - v_bar_a) / sqrt(T_a / m), v_bar per ring and slab of height slab_dz";
    case MeanFlow::fit: return "c_a = (v_a - v_bar_a(z)) / sqrt(T_a / m), v_bar_a(z) linear in z per ring";
  }
  return "";
}

// The TSV table (one row per ring), under a temporary name until commit().
io::TsvFile write_tsv(const MeshStats& ms, const std::string& path) {
  const auto r = ms.mesh.r_edges();
  std::vector<std::string> head{"ring", "r_in", "r_out", "r_mid", "samples"};
  const char* comp[3] = {"r", "t", "z"};  // t = theta
  for (const auto& f : ms.fields) {
    if (f.width == 1) {
      head.push_back(f.name);
      head.push_back(f.name + "_sem");
    } else {
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
          const std::string nm = fmt::format("{}_{}{}", f.name, comp[i], comp[j]);
          head.push_back(nm);
          head.push_back(nm + "_sem");
        }
    }
  }
  for (int i = 0; i < 3; ++i) head.push_back(fmt::format("flatness_{}", kAxis[i]));
  std::vector<std::vector<std::string>> rows;
  for (int k = 0; k < ms.mesh.rings; ++k) {
    const auto ks = static_cast<std::size_t>(k);
    std::vector<std::string> row{std::to_string(k), num(r[ks]), num(r[ks + 1]), num((r[ks] + r[ks + 1]) / 2),
                                 std::to_string(ms.samples[ks])};
    for (const auto& f : ms.fields)
      for (int e = 0; e < f.width; ++e) {
        const std::size_t idx = ks * static_cast<std::size_t>(f.width) + static_cast<std::size_t>(e);
        row.push_back(num(f.value[idx]));
        row.push_back(num(f.sem[idx]));
      }
    for (int i = 0; i < 3; ++i) row.push_back(num(ms.flatness_rings[3 * ks + static_cast<std::size_t>(i)]));
    rows.push_back(std::move(row));
  }
  return io::TsvFile(path, head, rows);
}

void write_h5(const MeshStats& ms, io::OutputFile& out) {
  const h5::Id root = out.root();
  const auto K = static_cast<h5::Size>(ms.mesh.rings);
  const h5::DatasetOptions plain{h5::Storage::f64, false};
  const auto r = ms.mesh.r_edges();
  h5::write_dataset(root, "mesh/r_edges", r.data(), {K + 1}, plain);
  const std::vector<double> z{0.0, ms.mesh.dz};
  h5::write_dataset(root, "mesh/z_edges", z.data(), {2}, plain);
  std::vector<double> mid(K), vol(K), shifted(K + 2);
  for (h5::Size k = 0; k < K; ++k) {
    mid[k] = (r[k] + r[k + 1]) / 2;
    vol[k] = ms.mesh.volume(static_cast<int>(k));
  }
  shifted[0] = 0;
  for (h5::Size j = 1; j < K + 2; ++j) shifted[j] = (static_cast<double>(j) - 0.5) * ms.mesh.dr;
  const std::vector<double> zh{0.0, ms.mesh.dz / 2, ms.mesh.dz};
  h5::write_dataset(root, "mesh/r_centres", mid.data(), {K}, plain);
  h5::write_dataset(root, "mesh/volume", vol.data(), {K}, plain);
  h5::write_dataset(root, "mesh/z_half_edges", zh.data(), {3}, plain);
  h5::write_dataset(root, "mesh/r_shifted_edges", shifted.data(), {K + 2}, plain);
  {
    h5::Handle g = h5::open_group(root, "mesh");
    h5::write_attr(g, "dr", ms.mesh.dr);
    h5::write_attr(g, "dz", ms.mesh.dz);
    h5::write_attr(g, "r_tar", ms.r_tar);
    h5::write_attr(g, "coordinates", std::string("cylindrical (r, theta, z) about the jet axis"));
  }
  const int frames = static_cast<int>(ms.total_frames());
  const int seeds = static_cast<int>(ms.frames.size());
  auto stamp = [&](const std::string& name) {
    h5::Handle d = h5::open_dataset(root, name);
    h5::write_attr_ints(d, "count", {frames, seeds});
  };
  for (const auto& f : ms.fields) {
    const h5::Dims dims = f.width == 1 ? h5::Dims{K} : h5::Dims{K, 3, 3};
    h5::write_dataset(root, "fields/" + f.name, f.value.data(), dims, plain);
    h5::write_dataset(root, "fields/" + f.name + "_sem", f.sem.data(), dims, plain);
    stamp("fields/" + f.name);
    stamp("fields/" + f.name + "_sem");
  }
  h5::write_dataset(root, "fields/samples", ms.samples.data(), {K}, {h5::Storage::i64, false});
  {
    h5::Handle g = h5::open_group(root, "fields");
    h5::write_attr_ints(g, "count", {frames, seeds});
    h5::write_attr(g, "frames", static_cast<std::int64_t>(frames));
    h5::write_attr(g, "seeds", static_cast<std::int64_t>(seeds));
    h5::write_attr(g, "tmin", ms.window.tmin);
    h5::write_attr(g, "tmax", ms.window.tmax);
    h5::write_attr(g, "tensor_order", std::string("sigma[ring][a][b], a, b in (r, theta, z); a = force component"));
    // Recorded where it is not the default, whose files stay as they were.
    if (ms.mean_flow != MeanFlow::mesh) {
      h5::write_attr(g, "mean_flow", std::string(name_of(ms.mean_flow)));
      if (ms.mean_flow == MeanFlow::slab) h5::write_attr(g, "slab_dz", ms.slab_dz);
    }
  }
  const auto B = static_cast<h5::Size>(ms.bins.size());
  h5::write_dataset(root, "vdf/bins", ms.bins.data(), {B}, plain);
  h5::write_dataset(root, "vdf/bin_edges", ms.bin_edges.data(), {B + 1}, plain);
  for (int i = 0; i < 3; ++i) {
    const std::string name = fmt::format("vdf/f_{}", kAxis[i]);
    h5::write_dataset(root, name, ms.f[i].data(), {B}, plain);
    stamp(name);
  }
  h5::write_dataset(root, "vdf/flatness", ms.flatness, {3}, plain);
  h5::write_dataset(root, "vdf/flatness_sem", ms.flatness_sem, {3}, plain);
  h5::write_dataset(root, "vdf/flatness_rings", ms.flatness_rings.data(), {K, 3}, plain);
  stamp("vdf/flatness");
  {
    h5::Handle g = h5::open_group(root, "vdf");
    h5::write_attr(g, "rings", static_cast<std::int64_t>(ms.vdf_rings));
    h5::write_attr(g, "variable", std::string(variable_of(ms)));
  }
}

}  // namespace

void run_meshstats(const MeshStatsSpec& spec, const std::string& output, const io::Provenance& prov) {
  spec.validate();
  const std::vector<Trajectory> inputs = open_trajectories(spec.inputs);
  check_inputs(inputs);
  const MeshStats ms = compute_meshstats(spec, inputs);
  // What the run used and its warnings go to stderr once the outputs are in place, so that a
  // failure, up to the last write, is one line alone.
  std::string notes = fmt::format("{}: window [{:g}, {:g}] d/u0 ({}), {} frames from {} seed{}\n",
                                  prov.tool, ms.window.tmin, ms.window.tmax, ms.window_source,
                                  ms.total_frames(), ms.frames.size(), ms.frames.size() == 1 ? "" : "s");
  if (ms.mean_flow == MeanFlow::slab)
    notes += fmt::format("{}: mean flow subtracted per ring and slab of {:g} d ({} slabs)\n", prov.tool,
                         ms.slab_dz / ms.diameter, ms.slabs);
  else if (ms.mean_flow != MeanFlow::mesh)
    notes += fmt::format("{}: mean flow subtracted per ring and {}\n", prov.tool,
                         ms.mean_flow == MeanFlow::frame ? "frame" : "linear fit in z");

  std::vector<const io::InputFile*> files;
  for (const auto& t : inputs) files.push_back(&t.file());
  const Unfinished unfinished = find_unfinished(files, prov.tool, [&](std::size_t k) {
    return fmt::format("its frames end at t = {:g}; the fields use its {} frame{} in the window [{:g}, {:g}]{}",
                       inputs[k].times().back(), ms.frames[k], ms.frames[k] == 1 ? "" : "s", ms.window.tmin,
                       ms.window.tmax, inputs.size() > 1 ? ", pooled with the other seeds'" : "");
  });
  notes += unfinished.notes;

  // Seeds are independent runs: warn when two inputs share every seed (the same run twice).
  std::vector<std::string> seeds_of;
  for (const auto& t : inputs) {
    std::string key;
    for (const char* tool : {"jetgen", "wallgen", "demrun"})
      if (const auto q = t.file().maybe_parameters(tool); q && q->has("seed"))
        key += fmt::format("{}={} ", tool, q->real("seed"));
    for (std::size_t j = 0; j < seeds_of.size(); ++j)
      if (!key.empty() && seeds_of[j] == key)
        notes += fmt::format("{}: warning: {} and {} have the same seeds ({}): they are not "
                                 "independent runs, and the standard errors are too small\n",
                                 prov.tool, inputs[j].path(), t.path(), key.substr(0, key.size() - 1));
    seeds_of.push_back(key);
  }
  for (const auto& pl : ms.plateaus)
    if (pl.checked && !pl.steady)
      notes += fmt::format(
          "{}: warning: the window may not be steady: {} changes from {:.4g} (first half) to "
          "{:.4g} (second half), +- {:.2g}\n",
          prov.tool, pl.what, pl.first, pl.second, pl.se);

  const std::string tsv = spec.tsv.value_or(io::tsv_beside(output));
  io::OutputFile out(output, prov);
  out.copy_parameters_from(inputs.front().file());
  Parameters p;
  p.set("tmin", ms.window.tmin);
  p.set("tmax", ms.window.tmax);
  p.set("window", ms.window_source);
  p.set("dz", ms.mesh.dz);
  p.set("dr", ms.mesh.dr);
  p.set("rings", static_cast<std::int64_t>(ms.mesh.rings));
  p.set("r_tar", ms.r_tar);
  p.set("seeds", static_cast<std::int64_t>(ms.frames.size()));
  p.set("frames", static_cast<std::int64_t>(ms.total_frames()));
  std::vector<double> jet_seeds;
  std::string paths;
  for (const auto& t : inputs) {
    const auto jet = t.file().maybe_parameters("jetgen");
    jet_seeds.push_back(jet && jet->has("seed") ? jet->real("seed") : kNaN);
    if (!paths.empty()) paths += ' ';
    paths += t.path();
  }
  p.set("jet_seeds", jet_seeds);
  p.set("inputs", paths);
  unfinished.record(p);
  p.set("bins", static_cast<std::int64_t>(spec.bins));
  p.set("c_max", spec.c_max);
  p.set("tsv", tsv);
  if (ms.mean_flow != MeanFlow::mesh) {  // absent: mesh, as in files written before the option
    p.set("mean_flow", std::string(name_of(ms.mean_flow)));
    if (ms.mean_flow == MeanFlow::slab) p.set("slab_dz", ms.slab_dz);
  }
  for (const auto& pl : ms.plateaus)
    if (pl.checked) {
      p.set("plateau_" + pl.what, std::vector<double>{pl.first, pl.second, pl.se});
      p.set("steady_" + pl.what, static_cast<std::int64_t>(pl.steady ? 1 : 0));
    }
  out.write_parameters(p);
  write_h5(ms, out);

  // The TSV beside it, renamed once the HDF5 file is in place.
  io::TsvFile table = write_tsv(ms, tsv);
  out.commit();
  table.commit();
  std::cerr << notes;
}

}  // namespace gj::analysis
