#pragma once
// scatter: the angular distribution of the grains a jet throws off the target
// (docs/MODEL.md, "Scattering"), from the /scattered records of one or more demrun trajectories
// (independent seeds of one scene).
//
// Per grain (velocity v at the moment it scattered, position x there):
//   v_r  = v . (x_perp / |x_perp|), the radial component about the z axis from the position's
//          azimuth (a grain exactly on the axis, x_perp = 0, counts its whole horizontal speed);
//   psi  = arccos(-v_z / |v|), the single-grain scattering angle (0 straight on, pi/2 along the
//          target, > pi/2 thrown back);
//   phi  = atan2(v_x, v_y), the azimuth of the VELOCITY measured from the y axis (the
//          cross-section's short axis) towards x, in (-pi, pi] (a grain with no horizontal
//          velocity gets phi = 0).
// Per seed s and pooled over all grains of all seeds:
//   psi0 = atan2(<v_r>, <-v_z>), the direction of the mean ejected momentum;
//   psi_mean = <psi>;
//   v_n = <cos n phi>, n = 0..4 (so v_0 = 1). NORMALISATION: v_n is the plain mean <cos n phi>,
//         so that dN/dphi = (N / 2 pi) (1 + 2 sum_{n>0} v_n cos n phi); it is NOT the
//         coefficient 2 <cos n phi> of the series written without that factor 2.
// The reported values are the pooled ones (every grain weighs the same); their standard
// errors (`*_sem`) are over seeds: the sample standard deviation of the per-seed values over
// sqrt(S) (zero with one seed, as docs/FORMAT.md wants). Grain-level errors of the pooled values
// (`*_sem_grains`: std / sqrt(N) for v_n and psi_mean, the delta method for psi0) are written
// beside them, useful with a single seed.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/params.hpp"
#include "io/h5md.hpp"

namespace gj::analysis {

inline constexpr int kHarmonics = 5;  // v_0 .. v_4

// The radial velocity component about the z axis, from the azimuth of the position.
double radial_velocity(const Eigen::Vector3d& position, const Eigen::Vector3d& velocity);
// psi = arccos(-v_z / |v|) in [0, pi]; NaN for v = 0.
double scattering_angle(const Eigen::Vector3d& velocity);
// phi = atan2(v_x, v_y): the velocity's azimuth from the y axis, in (-pi, pi].
double velocity_azimuth(const Eigen::Vector3d& velocity);

// The scattered grains of one seed (columns: grains).
struct ScatterSample {
  Eigen::Matrix3Xd position;
  Eigen::Matrix3Xd velocity;
};

struct ScatterResult {
  std::vector<std::int64_t> counts;  // grains per seed
  std::vector<double> psi, phi;      // per grain, seeds concatenated in input order
  double psi0 = 0, psi0_sem = 0, psi0_sem_grains = 0;
  double psi_mean = 0, psi_mean_sem = 0, psi_mean_sem_grains = 0;
  std::array<double, kHarmonics> v_n{}, v_n_sem{}, v_n_sem_grains{};
  std::vector<double> psi0_seed, psi_mean_seed;
  std::vector<std::array<double, kHarmonics>> v_n_seed;
  // Histograms of the pooled grains: counts per bin and the normalised density
  // (integral 1 over the range): psi over [0, pi], phi over [-pi, pi].
  std::vector<double> psi_edges, phi_edges;
  std::vector<std::int64_t> psi_hist, phi_hist;
  std::vector<double> psi_pdf, dN_dphi;
};

// Pure: the statistics of the given seeds (each with at least one grain), `bins` >= 1.
ScatterResult analyse_scatter(const std::vector<ScatterSample>& seeds, int bins);

struct ScatterSpec {
  std::vector<std::string> inputs;  // demrun trajectories, one per seed
  std::optional<double> tmin, tmax; // window on the scattering time (inclusive)
  int bins = 36;
  void validate() const;
};

// The scene a trajectory belongs to, from its /parameters.
struct SceneGeometry {
  double D_jet = 0;  // jetgen diameter, or equivalent_diameter for an elliptical jet
  double D_tar = 0;  // wallgen diameter
  double X = 0;      // D_tar / D_jet
  double eps = 0;    // eccentricity (l^2 - 1)/(l^2 + 1) of the cross-section
};
SceneGeometry scene_geometry(const io::InputFile& in);

// Refuses (InputError naming both files and the parameter) trajectories of different scenes:
// /parameters/jetgen, /parameters/wallgen and /parameters/demrun must agree on every value
// except the per-run ones listed in kPerRunKeys (seeds, provenance, file names, threads).
void check_same_scene(const io::InputFile& a, const io::InputFile& b);
extern const std::vector<std::string> kPerRunKeys;

// scatter: read, check, analyse, write `output` (/scatter, HDF5) and a TSV beside it.
void run_scatter(const ScatterSpec& spec, const std::string& output, const io::Provenance& prov);

}  // namespace gj::analysis
