#pragma once
// The frame loop every analysis tool shares (STYLE.md point 7): open each demrun trajectory,
// validate its layout (docs/FORMAT.md, Files: H5MD) before any work, then stream the frames of a
// time window one at a time. Memory is O(N): one frame's positions, velocities, spins, virials
// and states are held at once, whatever the number of frames or inputs.
//
// Layout read, all under /particles/grains (time-dependent elements: step, time, value):
//   position, velocity           [frames][N][3]     required
//   angular_velocity             [frames][N][3]     frictional scenes only
//   virial                       [frames][N][3][3]  demrun --virial only; W_i, row = force
//   state                        [frames][N] int8   0 in flight, 1 scattered; absent = all 0
// Every present element must have the same frames (same count, same times) and the same N.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/params.hpp"
#include "io/h5md.hpp"

namespace gj::analysis {

// A closed time interval [tmin, tmax] in d/u0.
struct TimeWindow {
  double tmin = 0;
  double tmax = 0;
  [[nodiscard]] bool contains(double t) const { return t >= tmin && t <= tmax; }
};

// Which optional elements a pass needs; the frame loop reads nothing else.
struct FrameRequest {
  bool spin = false;    // angular_velocity, where the file has it
  bool virial = false;  // virial (the trajectory must have it: see Trajectory::require_virial)
};

// One frame of one input. Buffers are reused from frame to frame.
struct Frame {
  std::size_t input = 0;  // index of the trajectory in the list given to for_each_frame
  h5::Size index = 0;      // frame index in its file
  std::int64_t step = 0;
  double time = 0;
  Eigen::Matrix3Xd position;                                   // 3 x N
  Eigen::Matrix3Xd velocity;                                   // 3 x N
  std::optional<Eigen::Matrix3Xd> angular_velocity;            // 3 x N, if requested and present
  std::optional<Eigen::Matrix<double, 9, Eigen::Dynamic>> virial;  // 9 x N, row-major 3x3 W_i
  std::vector<std::int8_t> state;                              // N entries, or empty (all 0)

  [[nodiscard]] Eigen::Index size() const { return position.cols(); }
  // In flight (state 0 or no state element); scattered grains are skipped by every analysis.
  [[nodiscard]] bool in_flight(Eigen::Index i) const {
    return state.empty() || state[static_cast<std::size_t>(i)] == 0;
  }
};

class Trajectory {
 public:
  // Opens and validates the layout above (shapes, frames, times); throws InputError naming the
  // file and the dataset at fault.
  explicit Trajectory(const std::string& path);

  [[nodiscard]] const io::InputFile& file() const { return file_; }
  [[nodiscard]] const std::string& path() const { return file_.path(); }
  [[nodiscard]] Eigen::Index grains() const { return grains_; }
  [[nodiscard]] h5::Size frames() const { return times_.size(); }
  [[nodiscard]] const std::vector<double>& times() const { return times_; }
  [[nodiscard]] const std::vector<std::int64_t>& steps() const { return steps_; }
  [[nodiscard]] bool has_spin() const { return has_spin_; }
  [[nodiscard]] bool has_virial() const { return has_virial_; }
  [[nodiscard]] bool has_state() const { return has_state_; }

  // Throws InputError ("... rerun demrun with --virial") if the file has no virial.
  void require_virial() const;
  // The frame indices whose time lies in the window, in file order.
  [[nodiscard]] std::vector<h5::Size> frames_in(const TimeWindow& w) const;
  // Reads one frame into `out` (positions, velocities, state, and what `req` asks for).
  // Values are checked finite (NaN or Inf: InputError naming the dataset).
  void read(h5::Size frame, const FrameRequest& req, Frame& out) const;

 private:
  io::InputFile file_;
  Eigen::Index grains_ = 0;
  std::vector<double> times_;
  std::vector<std::int64_t> steps_;
  bool has_spin_ = false, has_virial_ = false, has_state_ = false;
};

// Opens every path (each validated); refuses an empty list.
std::vector<Trajectory> open_trajectories(const std::vector<std::string>& paths);

// Refuses inputs that are not runs of one scene: /parameters/jetgen, /parameters/wallgen and
// /parameters/demrun must be present in all inputs or none, with equal attributes except
// `seed`, `command_line` and `version`. The message names both files and the first difference.
void require_same_scene(const std::vector<Trajectory>& inputs);

// demrun marks a run that stopped early (a signal, or a guard such as the overlap limit) with
// the root attributes finished = 0 and stop_reason; its frames end where it stopped. Returns
// the stop reason of such a run ("unknown" if it has none), nullopt for a finished run or a
// file without the attribute (not demrun's).
std::optional<std::string> interrupted(const io::InputFile& in);

// The inputs of an analysis that are interrupted runs: one warning line each,
// "TOOL: warning: PATH is an interrupted run (finished = 0, stop_reason: ...): CONSEQUENCE",
// printed by the tool once its outputs are in place, and recorded in its /parameters/<tool>.
struct Unfinished {
  std::vector<std::string> paths;
  std::string notes;  // the warning lines, each ending in a newline
  // /parameters: inputs_unfinished = how many inputs stopped early, and unfinished_inputs =
  // their paths, space-separated ("" when none).
  void record(Parameters& p) const;
};
// `consequence(k)` says what the interruption of input k means for this tool's results.
Unfinished find_unfinished(const std::vector<const io::InputFile*>& inputs, const std::string& tool,
                           const std::function<std::string(std::size_t)>& consequence);

// The frame loop: for each input in order, for each of its frames in the window in file order,
// reads the frame and calls visit(frame). One frame is in memory at a time.
// Returns the number of frames visited per input.
std::vector<std::size_t> for_each_frame(const std::vector<Trajectory>& inputs,
                                        const TimeWindow& window, const FrameRequest& req,
                                        const std::function<void(const Frame&)>& visit);

}  // namespace gj::analysis
