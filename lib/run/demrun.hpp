#pragma once
// demrun: read a jet (and a wall) or a checkpoint, run the DEM, write the trajectory
// (docs/FORMAT.md). The driver above lib/dem and lib/scene: it reads the scene files, checks
// them, and hands plain particle sets to the simulation.
#include <optional>
#include <string>

#include "dem/params.hpp"
#include "io/h5md.hpp"

namespace gj::dem {

struct RunOptions {
  std::string jet, wall, output;
  std::string checkpoint;             // written at the end, on SIGINT/SIGTERM and every checkpoint_dt
  std::optional<double> checkpoint_dt;
  std::string resume;                 // continue from this checkpoint (scene and parameters from it)
  DemParams params;
  std::optional<double> t_end;        // [d/u0]; default 250 (a resume keeps the checkpoint's)
  double frame_dt = 1.0;              // [d/u0]
  double margin_r = 5, margin_z = 5;  // the interaction zone beyond the target rim / below z = 0
  std::optional<double> zone_radius;  // override R_tar + margin_r (needed for a zone without wall)
  bool virial = false;
  bool virial_wall = true;            // grain-wall contacts in the virial (false: grain pairs only)
  bool float32 = false;
  double overlap_limit = 0.2;         // [d]
  std::string progress = "auto";
  int threads = 1;
  // adaptive: each long step runs on the team or on one thread, whichever the run measures faster
  // (dem/team_choice.hpp); fixed: always on the team. The results are bitwise the same.
  std::string thread_policy = "adaptive";
};

void run_demrun(const RunOptions& opt, const io::Provenance& prov);

}  // namespace gj::dem
