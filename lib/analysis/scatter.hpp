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
//
// CANDIDATE DEFINITIONS OF psi0 (docs/ANALYSIS.md, "scatter: which psi0"). The default psi0 is the
// mean momentum direction over ALL grains, the definition docs/MODEL.md fixes; the paper itself
// does not say which grains count or how psi0 is
// measured, and a mean over all grains goes to 0 for a vanishing target (every grain passes
// undeflected). Every run therefore also writes, per seed and pooled, each candidate
//   psi0_<estimator>_<selection>,
//   selection  all: every grain; deflected: only grains with psi > min_psi (deflected by the
//              target rather than passing it);
//   estimator  mean: atan2(<v_r>, <-v_z>) over the selection;
//              peak: the psi at the maximum of dN/dpsi; peak_omega: the psi at the maximum of
//              the solid-angle density dN/dOmega = dN/(2 pi sin psi dpsi); both from a kernel
//              estimate (below), so they move smoothly with the data rather than by a bin;
//              median: the median of psi.
// and the kept fraction (deflected / all). ScatterChoice picks the one reported as psi0
// (psi0, psi0_sem, psi0_sem_grains, psi0_seed), which is what fitkin psi0 fits.
// PEAK: psi is linearly binned on a grid of kPeakSubdivisions * bins nodes over [0, pi] (at most
// kPeakMaxNodes, at least bins), smoothed with a Gaussian of standard deviation pi / bins (the
// width of one histogram bin), reflected at 0 and pi so that no mass leaves [0, pi]; the largest
// node and its two neighbours are refined by a parabola. dN/dOmega divides the smoothed dN/dpsi by
// sin psi at the nodes (never exactly 0 or pi). The angles are not folded: psi > pi/2 (thrown
// back) stays > pi/2, and a mean with <-v_z> < 0 gives psi0 > pi/2.
// GRAIN-LEVEL ERRORS of the peak and median candidates are bootstrap ones: kGrainBootstrap
// resamples of the pooled grains with a fixed stream (so outputs are reproducible); the mean
// candidates use the delta method as psi0 does.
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

inline constexpr int kPeakSubdivisions = 16;
inline constexpr int kPeakMaxNodes = 16384;
inline constexpr int kGrainBootstrap = 200;
inline constexpr double kDefaultMinPsi = 0.1;  // rad, about 6 degrees

// Which grains count and how psi0 is measured (the candidate written as /scatter/psi0).
struct ScatterChoice {
  std::string select = "all";      // all | deflected
  double min_psi = kDefaultMinPsi; // deflected: psi > min_psi
  std::string estimator = "mean";  // mean | peak | peak_omega | median
  std::string candidate() const { return "psi0_" + estimator + "_" + select; }
};
extern const std::vector<std::string> kScatterSelections, kScatterEstimators;

struct Psi0Candidate {
  std::string name;  // psi0_<estimator>_<selection>
  double value = 0, sem = 0, sem_grains = 0;  // pooled; over seeds; grain level
  std::vector<double> seed;                   // per seed (NaN where a seed keeps no grain)
};

// The psi at the maximum of dN/dpsi (omega = false) or dN/dOmega (omega = true) by the kernel
// estimate above, searched on psi >= lo; NaN for no grains. The deflected candidates search
// above min_psi: the kernel spreads their lowest grains below it, where 1/sin psi would make a
// spurious maximum of dN/dOmega.
double psi_peak(const std::vector<double>& psi, int bins, bool omega, double lo = 0);
// The median of psi (mean of the middle two for an even count); NaN for no grains.
double psi_median(std::vector<double> psi);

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
  // Every candidate definition of psi0 (order: estimators outer, selections inner), the chosen
  // one's name, and the grains with psi > min_psi: per seed, and as a fraction of all.
  std::vector<Psi0Candidate> candidates;
  std::string chosen = "psi0_mean_all";
  std::vector<std::int64_t> kept_counts;
  double kept_fraction = 0, kept_fraction_sem = 0, kept_fraction_sem_grains = 0;
  std::vector<double> kept_fraction_seed;
  const Psi0Candidate& candidate(const std::string& name) const;
};

// Pure: the statistics of the given seeds (each with at least one grain), `bins` >= 1; psi0
// and its errors are the candidate `choice` names (default: the mean over all grains).
ScatterResult analyse_scatter(const std::vector<ScatterSample>& seeds, int bins,
                              const ScatterChoice& choice = {});

struct ScatterSpec {
  std::vector<std::string> inputs;  // demrun trajectories, one per seed
  std::optional<double> tmin, tmax; // window on the scattering time (inclusive)
  int bins = 36;
  ScatterChoice choice;
  // What each grain's direction is taken from: "velocity" (its velocity as it left the zone,
  // docs/MODEL.md) or "position" (the unit vector from the target's centre, the origin, to where
  // it left the zone: the far-field direction, which it approaches as the zone grows).
  std::string direction = "velocity";
  void validate() const;
};

// The scene a trajectory belongs to, from its /parameters.
struct SceneGeometry {
  double D_jet = 0;  // jetgen diameter, or equivalent_diameter for an elliptical jet
  double D_tar = 0;  // wallgen diameter
  double X = 0;      // D_tar / D_jet
  double eps = 0;    // eccentricity (l^2 - 1)/(l^2 + 1) of the cross-section
  // The target that was built: twice the largest distance of a wall particle's edge from the
  // axis (its anchors, + d/2), and that over D_jet; NaN without wall particles. At small D_tar
  // the lattice decides it, and it differs from D_tar.
  double D_tar_built = 0, X_built = 0;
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
