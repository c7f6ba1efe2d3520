#pragma once
// demrun's checkpoints: a copy of the trajectory so far plus /checkpoint, the complete state
// (positions, velocities, spins, the integrator's previous-step arrays, flags, the contact
// springs, the dormant crystal), written apart from the run and read back bitwise.
#include <string>

#include <Eigen/Core>

#include "core/params.hpp"
#include "core/particles.hpp"
#include "dem/params.hpp"
#include "dem/simulation.hpp"
#include "io/h5md.hpp"

namespace gj::dem {

// Finite values, and positions and velocities within `limit` (d, u0): a NaN or 1e308 in the
// cell list's integer cell coordinates is undefined behaviour, not an error message.
void check_state(const Eigen::Matrix3Xd& m, const std::string& what, double limit = kPositionBound);

// /checkpoint/<name>, [n][3], checked (x, v and v_prev within kPositionBound).
Eigen::Matrix3Xd read_checkpoint_matrix(const io::InputFile& in, const std::string& name, Eigen::Index n);

// Writes the checkpoint at `path` from a child process, so that a crash inside HDF5 costs that
// checkpoint, never the run. Throws InputError when no checkpoint was written.
void write_checkpoint_apart(const std::string& path, const io::OutputFile& traj, const Simulation& sim,
                            const io::Provenance& prov);

// The resolved contact and run parameters recorded in /parameters/demrun (`where` names it),
// with the defaults of records older than an option.
DemParams::Resolved resolved_from(const Parameters& p, const std::string& where);

// Restores the state of `ck` (its /checkpoint attributes `c`; `path` names it in messages) into
// `sim`, exactly as checkpointed; returns the system restored.
System& restore_checkpoint(Simulation& sim, const io::InputFile& ck, const Parameters& c, const std::string& path);

}  // namespace gj::dem
