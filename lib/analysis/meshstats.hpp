#pragma once
// meshstats: the flow fields near the target (docs/MODEL.md, "Where the flow is measured"), pooled
// over a time window and over independent runs (seeds), with standard errors over seeds.
//
// The mesh (a cylindrical RZ coarse-graining with box kernels, like MercuryDPM's CG in RZ):
//   rings    k dr < r < (k+1) dr, k = 0 .. K-1, dr = R_tar / 5, on 0 < z < dz (default dz = 5 d,
//            K = 6: five rings on the target and one outside it);
//   halves   the rings cut at z = dz/2 (0 < z < dz/2, dz/2 < z < dz), for d v_r / dz;
//   shifted  rings 0 < r < dr/2, (j - 1/2) dr < r < (j + 1/2) dr for j = 1 .. K, on 0 < z < dz,
//            for d v_z / dr.
// A grain belongs to a cell if its centre lies in it (k dr <= r < (k+1) dr, 0 < z < dz strictly),
// it is in flight (state 0) and the frame's time lies in the window [tmin, tmax].
//
// Per ring, pooled over the F frames of the window and the S seeds, with N_k the number of
// grain-frame samples in ring k, V_k = pi dr^2 (2k+1) dz its volume, m, d the grain's mass and
// diameter (/parameters/units), and every vector and tensor rotated into (r, theta, z) with the
// grain's own azimuth (Q = [e_r; e_theta; e_z], v' = Q v, W' = Q W Q^T):
//   n       = N_k / (F V_k)                           phi = n pi d^3 / 6
//   v_bar   = sum v' / N_k                            u = v' - v_bar
//   T_a     = m sum u_a^2 / N_k                       T_g = (T_r + T_theta + T_z) / 3
//   sigma   = (m sum u u^T + sum W') / (F V_k)        compression positive; row = force
//             component, so sigma_rz (r-force on a z-face) and sigma_zr are kept apart
//   P       = tr(sigma) / 3, P_a = sigma_aa
//   R       = I sum |w' - w_bar|^2 / (3 N_k), I = m d^2 / 10 (only where spin exists)
//   D_rz    = (d v_r/dz + d v_z/dr) / 2 on the staggered cells:
//             d v_r/dz (ring k, z = dz/2) = (<v_r>_up - <v_r>_low) / (<z>_up - <z>_low)
//             d v_z/dr (r = (k+1/2) dr)  = (<v_z>_{k+1} - <v_z>_k) / (<r>_{k+1} - <r>_k)
//             over the half-cells of ring k and the shifted rings j = k, k+1 either side of the
//             ring centre; <.> are pooled sample means, and the spacing is the distance between
//             the mean positions of the grains sampled, so a field linear in z (or r) is
//             differentiated exactly whatever the density profile (the nominal centres would
//             be off by 25% at k = 0, where the inner cell is a disc).
// Means and second moments are accumulated per seed and cell in one pass with Welford's update,
// and seeds are pooled with Chan's merge (exactly the pooled definition above, and no
// cancellation: raw moments sum v v^T - N v_bar v_bar^T lose log10(v_bar^2 / T) digits, four
// for the jet's core where |v| ~ u0 and T ~ 1e-4, twice that for fourth moments). A second pass
// over the same frames, with v_bar and T known, fills the velocity distributions:
//   c_a = u_a / sqrt(T_a / m) with each grain's own ring's v_bar and T_a; f_a(c) a probability
//   density on `bins` (centres; integrates to the fraction of samples inside [-c_max, c_max]),
//   pooled over the rings on the target (r < R_tar); flatness <c_a^4> over the same samples.
// The mean flow subtracted (MeshStatsSpec::mean_flow, meshstats --mean-flow): u = v' - v_bar
// above is the default, `mesh`; the other definitions replace v_bar, in u only, by
//   frame    the mean of the ring's grains in the same frame (of the same seed): removes the
//            mean's time fluctuation;
//   slab     the mean of the ring's grains in the same slab j slab_dz < z < (j+1) slab_dz,
//            pooled over the window and seeds (slab_dz divides dz): removes the mean flow's
//            gradient across the ring down to slab_dz;
//   fit      a + b z, the least-squares line of v' on z over the ring's samples of the window:
//            removes a gradient linear in z at any resolution.
// Every field built on u follows: T_a, T_g, the kinetic part of sigma, P, P_a, c_a (the
// distributions and flatness) and, the same way with w in place of v, R. v_bar (v_r, v_theta,
// v_z), n, phi, D_rz and sigma_contact stay the mesh's. Each subtracted mean costs one degree of
// freedom per group (frame or slab; two per ring for fit): with n grains per group the
// expected T is T (1 - 1/n), as for any sample variance, so `frame` is biased where a ring holds
// few grains per frame. Computed from the same single pass: the co-moment about the group means
// is the sum of the groups' Welford co-moments (Chan's merge within a group across seeds), and
// about the fitted line the Schur complement C_vv - C_vz C_zv / C_zz of the (z, v') co-moments.
// Standard errors: each field is also computed from each seed alone (its own v_bar and T);
//   NAME_sem = s / sqrt(S') with s the sample standard deviation (divisor S' - 1) over the S'
//   seeds where the field is defined; 0 when S' < 2.
// Undefined values (a ring no grain visited, T = 0 in c_a, an empty half-cell) are NaN; n, phi
// and sigma of an empty ring are 0.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "analysis/trajectory.hpp"
#include "io/h5md.hpp"

namespace gj::analysis {

struct CylMesh {
  double dr = 1;  // ring width, R_tar / 5
  double dz = 5;  // height of the region above the target surface z = 0
  int rings = 6;

  [[nodiscard]] std::vector<double> r_edges() const;
  [[nodiscard]] double volume(int k) const;  // pi dr^2 (2k+1) dz
  // Ring index of a grain centre, or -1 outside 0 < z < dz, 0 <= r < rings dr.
  [[nodiscard]] int ring(double r, double z) const;
  // Shifted ring index 0 .. rings (r < (rings + 1/2) dr) or -1; same z range.
  [[nodiscard]] int shifted(double r, double z) const;
};

// The mean flow subtracted in u = v' - v_bar (see above).
enum class MeanFlow { mesh, frame, slab, fit };
[[nodiscard]] const char* name_of(MeanFlow m);
// "mesh", "frame", "slab", "fit"; UsageError otherwise.
[[nodiscard]] MeanFlow mean_flow_of(const std::string& name);

struct MeshStatsSpec {
  std::vector<std::string> inputs;  // demrun trajectories, one per seed, one scene
  std::optional<double> tmin, tmax;  // default: the steady window (see default_window)
  std::optional<double> dz;          // default 5 d
  int rings = 6;
  std::optional<double> r_tar;       // default /parameters/wallgen diameter / 2
  std::optional<std::string> tsv;    // default: the output's name with .tsv
  int bins = 48;                     // histogram bins of c_a on [-c_max, c_max]
  double c_max = 6;
  MeanFlow mean_flow = MeanFlow::mesh;  // the mean subtracted in u (see above)
  std::optional<double> slab_dz;     // --mean-flow slab only; default 1 d

  void validate() const;  // ranges; InputError / UsageError
};

// docs/MODEL.md's steady window: [t_imp + 50, t_imp + L/u0 - 30], t_imp = gap / speed (first
// contact), L = length, u0 = speed, all from /parameters/jetgen. Throws InputError (asking for
// --tmin/--tmax) when the parameters are missing or the window is empty.
TimeWindow default_window(const io::InputFile& in);

struct NamedField {
  std::string name;
  int width = 1;               // values per ring: 1, or 9 for a 3x3 tensor (row-major)
  std::vector<double> value;   // rings * width
  std::vector<double> sem;     // rings * width
};

// Is the window steady? The mean of a per-frame series over the first and the second half of
// each seed's frames in the window, pooled over seeds. Not steady when the halves differ by more
// than 10% of their mean and by more than three standard errors (frame-to-frame scatter).
struct Plateau {
  std::string what;  // "region_count" (grains in the rings) or "target_force" (/observables)
  double first = 0, second = 0, se = 0;
  bool checked = false;  // at least two frames per half
  bool steady = true;
};

struct MeshStats {
  CylMesh mesh;
  double r_tar = 0;
  TimeWindow window;
  bool default_window = false;  // at least one end is the default steady window's
  std::string window_source;    // how the window was chosen, for messages and /parameters
  bool spin = false;
  double mass = 1, diameter = 1;
  MeanFlow mean_flow = MeanFlow::mesh;
  double slab_dz = 0;  // the slabs' height (mean_flow slab), else 0
  int slabs = 0;       // dz / slab_dz (mean_flow slab), else 0
  std::vector<std::size_t> frames;     // per seed
  std::vector<std::int64_t> samples;   // grain-frame samples per ring, pooled
  std::vector<NamedField> fields;      // n, phi, v_r, ..., sigma, R (spin only)
  // Velocity distributions, pooled over the rings on the target.
  std::vector<double> bin_edges, bins;  // bins: centres
  std::vector<double> f[3];             // r, theta, z
  double flatness[3] = {0, 0, 0};
  double flatness_sem[3] = {0, 0, 0};
  std::vector<double> flatness_rings;   // rings x 3
  int vdf_rings = 0;                    // how many rings the distributions pool
  std::vector<Plateau> plateaus;        // region_count, and target_force where recorded

  [[nodiscard]] const NamedField& field(const std::string& name) const;
  [[nodiscard]] std::size_t total_frames() const;
};

// Both passes over the inputs (already opened and checked by check_inputs).
MeshStats compute_meshstats(const MeshStatsSpec& spec, const std::vector<Trajectory>& inputs);

// Everything meshstats refuses before doing any work: virial, same scene.
void check_inputs(const std::vector<Trajectory>& inputs);

// The tool: validate, compute, write `output` (HDF5) and the TSV beside it, both atomically.
void run_meshstats(const MeshStatsSpec& spec, const std::string& output,
                   const io::Provenance& prov);

}  // namespace gj::analysis
