#pragma once
// H5MD 1.1 files as docs/FORMAT.md fixes them: atomic output files with /h5md metadata and
// /parameters provenance, time-dependent elements (step, time, value) and particle groups,
// and input files that are checked (HDF5, H5MD, complete = 1) before anything is read.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/params.hpp"
#include "core/particles.hpp"
#include "io/h5.hpp"

namespace gj::io {

// Who makes a file: the tool's name and its command line, for /parameters/<tool>.
struct Provenance {
  std::string tool;
  std::string command_line;
};

class InputFile;

// An output file written under a temporary name in the final folder and renamed into place by
// commit() once the attribute complete = 1 is set and the close succeeded. Destroying an
// uncommitted OutputFile removes the temporary: no half-written file ever has the final name.
class OutputFile {
 public:
  OutputFile(std::string final_path, Provenance prov);
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;
  ~OutputFile();

  [[nodiscard]] hid_t root() const { return file_; }
  [[nodiscard]] const std::string& path() const { return final_; }
  [[nodiscard]] const std::string& temp_path() const { return temp_; }
  [[nodiscard]] const Provenance& provenance() const { return prov_; }

  // Copies every /parameters/<tool> group of `in` that this file does not have yet.
  void copy_parameters_from(const InputFile& in);
  // Writes /parameters/<this tool>: the values plus command_line and version.
  void write_parameters(const Parameters& params);
  // Creates /particles/<name> with its H5MD box (dimension 3, open boundaries).
  h5::Handle create_particles(const std::string& name);

  void commit();

 private:
  std::string final_;
  std::string temp_;
  Provenance prov_;
  h5::Handle file_;
  bool committed_ = false;
};

// An H5MD time-dependent element: a group with step [frames], time [frames] and
// value [frames][...]. Frames are appended one by one (streamed, chunked one frame each).
class TimeElement {
 public:
  TimeElement() = default;
  TimeElement(hid_t parent, const std::string& name, h5::Dims per_frame,
              h5::Storage storage = h5::Storage::f64, bool compress = true);
  // Reopens an element written earlier (same file layout), to append further frames.
  static TimeElement open(hid_t parent, const std::string& name);
  void append(std::int64_t step, double time, const double* value);
  void append(std::int64_t step, double time, const std::int8_t* value);
  void append(std::int64_t step, double time, const std::int64_t* value);
  [[nodiscard]] hsize_t frames() const { return step_.rows(); }

 private:
  void stamp(std::int64_t step, double time);
  h5::Handle group_;
  h5::Appendable step_, time_, value_double_, value_int8_, value_int64_;
  h5::Storage storage_ = h5::Storage::f64;
};

// Writes a particle set as one frame (step 0, time 0 by default) under /particles/<name>.
void write_particles(OutputFile& out, const std::string& name, const ParticleSet& p,
                     std::int64_t step = 0, double time = 0.0);

// An H5MD observable (/observables/<name>: step, time, value [frames] or [frames][k]).
struct Series {
  std::vector<double> time;
  std::vector<double> value;  // frames x k, row-major
  std::size_t width = 1;      // k
};

class InputFile {
 public:
  explicit InputFile(std::string path);
  [[nodiscard]] hid_t root() const { return file_; }
  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] bool has(const std::string& object) const;

  // /parameters/<tool>; fails naming the file if absent.
  [[nodiscard]] Parameters parameters(const std::string& tool) const;
  [[nodiscard]] std::optional<Parameters> maybe_parameters(const std::string& tool) const;

  // Frames in /particles/<group>/<element>; fails if the element is missing or malformed.
  [[nodiscard]] hsize_t frames(const std::string& group, const std::string& element) const;
  [[nodiscard]] std::vector<double> times(const std::string& group, const std::string& element) const;
  [[nodiscard]] std::vector<std::int64_t> steps(const std::string& group, const std::string& element) const;
  // The shape of /particles/<group>/<element>/value, [frames][...]; fails if the element is
  // missing or its step/time do not match its value.
  [[nodiscard]] h5::Dims shape(const std::string& group, const std::string& element) const;
  // Number of particles of a group (from its position element).
  [[nodiscard]] Eigen::Index count(const std::string& group) const;
  // One frame of a vector element, [N][3]; checked for shape and finite values.
  [[nodiscard]] Eigen::Matrix3Xd vectors(const std::string& group, const std::string& element,
                                         hsize_t frame) const;
  // One frame of a tensor element, [N][3][3] returned as 9 x N (row-major 3x3 per particle).
  [[nodiscard]] Eigen::Matrix<double, 9, Eigen::Dynamic> tensors(const std::string& group,
                                                                 const std::string& element,
                                                                 hsize_t frame) const;
  [[nodiscard]] std::vector<std::int8_t> flags(const std::string& group, const std::string& element,
                                               hsize_t frame) const;

  // /observables/<name> if the file has it; fails if it is malformed.
  [[nodiscard]] std::optional<Series> observable(const std::string& name) const;

  // A particle set from one frame (the last by default); spins only if the file has them.
  [[nodiscard]] ParticleSet particles(const std::string& group,
                                      std::optional<hsize_t> frame = std::nullopt) const;

  // A plain (non-H5MD) dataset read whole, e.g. /scattered/velocity or /fields/phi. `shape`
  // gives the expected dimensions (0 = any size; an empty shape = a scalar or a [1] dataset);
  // values must be finite. Fails naming the file and the dataset.
  [[nodiscard]] std::vector<double> reals(const std::string& dataset, const h5::Dims& shape) const;
  [[nodiscard]] std::vector<std::int64_t> integers(const std::string& dataset,
                                                   const h5::Dims& shape) const;
  [[nodiscard]] double real(const std::string& dataset) const;  // a scalar (or [1]) dataset
  // The dimensions of a dataset (fails naming it if it is missing).
  [[nodiscard]] h5::Dims dims(const std::string& dataset) const;

 private:
  // The value dataset of a time-dependent element; per_frame gives the shape of one frame
  // (0 = any size), or is nullopt to accept any shape.
  h5::Handle element_value(const std::string& group, const std::string& element,
                           const std::optional<h5::Dims>& per_frame, hsize_t* frames) const;
  std::string path_;
  h5::Handle file_;
};

// The command line as one shell-quoted string, for provenance.
std::string join_command_line(int argc, const char* const* argv);

}  // namespace gj::io
