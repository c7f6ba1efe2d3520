#pragma once
// Synthetic demrun trajectories for the analysis tests, in the layout demrun writes
// (docs/FORMAT.md): /particles/grains/{position, velocity, angular_velocity?, virial?, state?} as
// H5MD time-dependent elements and /parameters/{jetgen, wallgen, demrun}.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <unistd.h>

#include <Eigen/Core>

#include "core/params.hpp"
#include "core/random.hpp"
#include "io/h5.hpp"
#include "io/h5md.hpp"

namespace gj::test {

inline std::filesystem::path scratch_dir(const std::string& tag) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("granjet-test-" + tag + "-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

// The scene parameters demrun's output would carry; tests change single entries.
struct Scene {
  Parameters jetgen, wallgen, demrun;
  Scene() {
    jetgen.set("diameter", 10.0);
    jetgen.set("length", 200.0);
    jetgen.set("fill", 0.9);
    jetgen.set("seed", std::int64_t{11});
    jetgen.set("speed", 1.0);
    jetgen.set("gap", 1.0);
    wallgen.set("diameter", 10.0);  // R_tar = 5, dr = 1
    wallgen.set("spacing", 1.0);
    demrun.set("mu", 0.2);
    demrun.set("e", 0.75);
    demrun.set("dt", 0.002);
    demrun.set("kn", 498.0);
  }
};

struct SyntheticFrame {
  double time = 0;
  Eigen::Matrix3Xd position, velocity;
  std::optional<Eigen::Matrix3Xd> spin;
  std::optional<Eigen::Matrix<double, 9, Eigen::Dynamic>> virial;  // row-major 3x3 per column
  std::vector<std::int8_t> state;
};

struct Layout {
  bool spin = false;
  bool virial = true;
  bool state = false;
  bool virial_f32 = false;  // store the virial as float32 (docs/FORMAT.md allows both)
};

// Writes frames one at a time; commit() finishes the file.
class SyntheticTrajectory {
 public:
  SyntheticTrajectory(const std::string& path, Eigen::Index n, const Scene& scene, Layout layout)
      : out_(path, io::Provenance{"demrun", "demrun --synthetic"}), n_(n), layout_(layout) {
    for (const auto& [tool, params] : {std::pair{"jetgen", &scene.jetgen},
                                       std::pair{"wallgen", &scene.wallgen}}) {
      h5::Handle g = h5::require_group(out_.root(), std::string("parameters/") + tool);
      h5::write_attrs(g, *params);
      h5::write_attr(g, "command_line", std::string(tool) + " --synthetic");
      h5::write_attr(g, "version", std::string("test"));
    }
    out_.write_parameters(scene.demrun);
    h5::Handle g = out_.create_particles("grains");
    const auto N = static_cast<hsize_t>(n);
    position_ = io::TimeElement(g, "position", {N, 3});
    velocity_ = io::TimeElement(g, "velocity", {N, 3});
    if (layout.spin) spin_ = io::TimeElement(g, "angular_velocity", {N, 3});
    if (layout.virial)
      virial_ = io::TimeElement(g, "virial", {N, 3, 3},
                                layout.virial_f32 ? h5::Storage::f32 : h5::Storage::f64);
    if (layout.state) state_ = io::TimeElement(g, "state", {N}, h5::Storage::i8);
  }

  void append(const SyntheticFrame& f) {
    const auto step = static_cast<std::int64_t>(std::llround(f.time / 0.002));
    position_.append(step, f.time, f.position.data());
    velocity_.append(step, f.time, f.velocity.data());
    if (layout_.spin) spin_.append(step, f.time, f.spin.value().data());
    if (layout_.virial) {
      if (f.virial) {
        virial_.append(step, f.time, f.virial->data());
      } else {
        const Eigen::Matrix<double, 9, Eigen::Dynamic> zero =
            Eigen::Matrix<double, 9, Eigen::Dynamic>::Zero(9, n_);
        virial_.append(step, f.time, zero.data());
      }
    }
    if (layout_.state) {
      std::vector<std::int8_t> s = f.state;
      s.resize(static_cast<std::size_t>(n_), 0);
      state_.append(step, f.time, s.data());
    }
  }
  // An H5MD observable /observables/<name> (scalar per frame), as demrun's target_force.
  void observable(const std::string& name, const std::vector<double>& time,
                  const std::vector<double>& value) {
    h5::Handle g = h5::require_group(out_.root(), "observables");
    io::TimeElement e(g, name, {});
    for (std::size_t i = 0; i < time.size(); ++i)
      e.append(static_cast<std::int64_t>(i), time[i], &value[i]);
  }
  void commit() { out_.commit(); }

 private:
  io::OutputFile out_;
  Eigen::Index n_;
  Layout layout_;
  io::TimeElement position_, velocity_, spin_, virial_, state_;
};

// Standard normal deviates by Box-Muller from the project's seeded generator.
class Normal {
 public:
  explicit Normal(std::uint64_t seed) : rng_(seed) {}
  double operator()() {
    const double u1 = 1.0 - rng_.uniform(), u2 = rng_.uniform();  // u1 in (0, 1]
    return std::sqrt(-2 * std::log(u1)) * std::cos(2 * 3.14159265358979323846 * u2);
  }
  // Laplace deviate of unit variance (scale 1/sqrt 2): flatness 6.
  double laplace() {
    const double u = rng_.uniform() - 0.5;
    const double a = 1.0 - 2 * std::abs(u);  // in (0, 1]
    return -(u < 0 ? -1.0 : 1.0) * std::log(a > 0 ? a : 1e-300) / std::sqrt(2.0);
  }
  double uniform() { return rng_.uniform(); }

 private:
  Rng rng_;
};

// Cartesian vector from cylindrical components at azimuth theta.
inline Eigen::Vector3d from_cylindrical(double theta, const Eigen::Vector3d& c) {
  const double co = std::cos(theta), si = std::sin(theta);
  return {co * c(0) - si * c(1), si * c(0) + co * c(1), c(2)};
}

}  // namespace gj::test
