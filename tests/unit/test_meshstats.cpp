// The frame loop and meshstats' contract: the frames a window selects, the output layout
// (docs/FORMAT.md, Analysis outputs), the TSV, the default window, and every refusal (exit 1, one
// line, no output file).
#include <catch2/catch.hpp>

#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "../support/synthetic_trajectory.hpp"
#include "analysis/meshstats.hpp"
#include "analysis/trajectory.hpp"
#include "core/error.hpp"

namespace fs = std::filesystem;
using gj::InputError;
using gj::analysis::MeshStatsSpec;
using gj::test::Layout;
using gj::test::Scene;
using gj::test::SyntheticFrame;
using gj::test::SyntheticTrajectory;

namespace {

// A fresh path in the scratch folder (removed if a previous run left it) ...
std::string path_of(const std::string& name) {
  const auto p = gj::test::scratch_dir("meshstats-unit") / name;
  fs::remove(p);
  return p.string();
}
// ... and the path of a file a test has just written.
std::string written(const std::string& name) {
  return (gj::test::scratch_dir("meshstats-unit") / name).string();
}

gj::io::Provenance prov() { return {"meshstats", "meshstats --test"}; }

// A small trajectory: `n` grains on a ring pattern inside the region, frames at `times`.
void write_small(const std::string& path, const std::vector<double>& times, Scene scene = Scene(),
                 Layout layout = Layout{}, bool nan_in_last = false) {
  const int n = 60;
  SyntheticTrajectory traj(path, n, scene, layout);
  gj::test::Normal rnd(3);
  for (std::size_t f = 0; f < times.size(); ++f) {
    SyntheticFrame fr;
    fr.time = times[f];
    fr.position.resize(3, n);
    fr.velocity.resize(3, n);
    for (int i = 0; i < n; ++i) {
      const double r = 5.8 * rnd.uniform(), th = 6.283 * rnd.uniform();
      fr.position.col(i) = Eigen::Vector3d(r * std::cos(th), r * std::sin(th), 4.9 * rnd.uniform() + 0.05);
      fr.velocity.col(i) = Eigen::Vector3d(rnd(), rnd(), rnd() - 1);
    }
    if (layout.spin) fr.spin = Eigen::Matrix3Xd::Constant(3, n, 0.5);
    if (nan_in_last && f + 1 == times.size()) fr.velocity(1, 7) = std::nan("");
    traj.append(fr);
  }
  traj.commit();
}

std::vector<double> range(double t0, double t1, double dt) {
  std::vector<double> t;
  for (double x = t0; x <= t1 + 1e-9; x += dt) t.push_back(x);
  return t;
}

MeshStatsSpec spec_for(std::vector<std::string> files, std::optional<double> tmin = 0,
                       std::optional<double> tmax = 1e9) {
  MeshStatsSpec s;
  s.inputs = std::move(files);
  s.tmin = tmin;
  s.tmax = tmax;
  return s;
}

// run_meshstats must refuse with `what` in its message and leave no output (nor TSV) behind.
void refuses(const MeshStatsSpec& spec, const std::string& what) {
  const auto out = path_of("refused.h5");
  const auto dir = fs::path(out).parent_path();
  std::size_t before = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++before;
  CHECK_THROWS_WITH(gj::analysis::run_meshstats(spec, out, prov()), Catch::Contains(what));
  CHECK(!fs::exists(out));
  CHECK(!fs::exists(written("refused.tsv")));
  std::size_t after = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++after;
  CHECK(after == before);
}

}  // namespace

TEST_CASE("the frame loop visits the frames of the window, one at a time, in order", "[analysis]") {
  const auto file = path_of("loop.h5");
  Layout layout;
  layout.spin = true;
  layout.state = true;
  write_small(file, range(0, 9, 1), Scene(), layout);
  const auto inputs = gj::analysis::open_trajectories({file, file});
  REQUIRE(inputs[0].grains() == 60);
  CHECK(inputs[0].frames() == 10);
  CHECK(inputs[0].has_spin());
  CHECK(inputs[0].has_virial());
  CHECK(inputs[0].has_state());
  std::vector<std::pair<std::size_t, double>> seen;
  gj::analysis::FrameRequest req;  // neither spin nor virial asked for
  const auto counts = gj::analysis::for_each_frame(inputs, {2.5, 5}, req, [&](const gj::analysis::Frame& f) {
    seen.emplace_back(f.input, f.time);
    CHECK(f.size() == 60);
    CHECK(f.velocity.cols() == 60);
    CHECK(!f.angular_velocity);
    CHECK(!f.virial);
    CHECK(f.state.size() == 60);
    CHECK(f.in_flight(0));
  });
  CHECK(counts == std::vector<std::size_t>{3, 3});
  CHECK(seen == std::vector<std::pair<std::size_t, double>>{{0, 3}, {0, 4}, {0, 5}, {1, 3}, {1, 4}, {1, 5}});
  req.spin = req.virial = true;
  gj::analysis::for_each_frame(inputs, {0, 0}, req, [&](const gj::analysis::Frame& f) {
    CHECK(f.angular_velocity);
    REQUIRE(f.virial);
    CHECK(f.virial->rows() == 9);
  });
}

TEST_CASE("the frame loop reads a float32 virial as double", "[analysis]") {
  const auto file = path_of("f32.h5");
  Layout layout;
  layout.virial_f32 = true;
  {
    SyntheticTrajectory traj(file, 2, Scene(), layout);
    SyntheticFrame fr;
    fr.time = 1;
    fr.position.setOnes(3, 2);
    fr.velocity.setZero(3, 2);
    fr.virial = Eigen::Matrix<double, 9, Eigen::Dynamic>::Constant(9, 2, 0.1);
    (*fr.virial)(5, 1) = -3.25;  // row 1, column 2 of the second grain
    traj.append(fr);
    traj.commit();
  }
  const auto inputs = gj::analysis::open_trajectories({file});
  gj::analysis::FrameRequest req;
  req.virial = true;
  gj::analysis::Frame f;
  inputs[0].read(0, req, f);
  REQUIRE(f.virial);
  CHECK((*f.virial)(0, 0) == Approx(0.1).epsilon(1e-7));
  CHECK((*f.virial)(5, 1) == -3.25);
}

TEST_CASE("meshstats writes the contract's layout and a TSV beside it", "[meshstats]") {
  const auto in1 = path_of("layout-1.h5"), in2 = path_of("layout-2.h5");
  write_small(in1, range(60, 70, 1));
  Scene s2;
  s2.jetgen.set("seed", std::int64_t{12});
  write_small(in2, range(60, 66, 1), s2);
  const auto out = path_of("mesh.h5");
  gj::analysis::run_meshstats(spec_for({in1, in2}, 61, 80), out, prov());
  const gj::io::InputFile f(out);
  for (const char* d : {"mesh/r_edges", "mesh/z_edges", "vdf/bins", "vdf/f_r", "vdf/f_theta",
                        "vdf/f_z", "vdf/flatness"})
    CHECK(f.has(d));
  CHECK(gj::h5::read_dataset<double>(f.root(), "mesh/r_edges") == std::vector<double>{0, 1, 2, 3, 4, 5, 6});
  CHECK(gj::h5::read_dataset<double>(f.root(), "mesh/z_edges") == std::vector<double>{0, 5});
  for (const char* name : {"n", "phi", "v_r", "v_theta", "v_z", "T_r", "T_theta", "T_z", "T_g",
                           "P", "D_rz", "sigma", "P_r", "P_theta", "P_z"}) {
    INFO(name);
    for (const std::string suffix : {"", "_sem"}) {
      const std::string path = std::string("fields/") + name + suffix;
      REQUIRE(f.has(path));
      gj::h5::Dims dims;
      (void)gj::h5::read_dataset<double>(f.root(), path, &dims);
      CHECK(dims == (std::string(name) == "sigma" ? gj::h5::Dims{6, 3, 3} : gj::h5::Dims{6}));
      const gj::h5::Handle d = gj::h5::open_dataset(f.root(), path);
      const auto count = gj::h5::read_attr(d, "count");
      REQUIRE(count);
      CHECK(std::get<std::vector<double>>(*count) == std::vector<double>{16, 2});  // 10 + 6 frames
    }
  }
  CHECK(!f.has("fields/R"));  // no spin in these runs
  gj::h5::Dims dims;
  (void)gj::h5::read_dataset<double>(f.root(), "vdf/flatness", &dims);
  CHECK(dims == gj::h5::Dims{3});
  const auto p = f.parameters("meshstats");
  CHECK(p.real("tmin") == 61);
  CHECK(p.real("tmax") == 80);
  CHECK(p.real("dz") == 5);
  CHECK(p.integer("rings") == 6);
  CHECK(p.real("r_tar") == 5);
  CHECK(p.integer("seeds") == 2);
  CHECK(p.text("command_line") == "meshstats --test");
  CHECK(f.parameters("jetgen").integer("seed") == 11);  // copied from the first input
  CHECK(f.has("parameters/demrun"));
  CHECK(f.has("parameters/wallgen"));

  std::ifstream tsv(written("mesh.tsv"));
  REQUIRE(tsv);
  std::string line;
  std::vector<std::string> lines;
  while (std::getline(tsv, line)) lines.push_back(line);
  REQUIRE(lines.size() == 7);  // header + 6 rings
  const auto columns = [](const std::string& l) { return std::count(l.begin(), l.end(), '\t') + 1; };
  CHECK(lines[0].rfind("ring\tr_in\tr_out", 0) == 0);
  CHECK(lines[0].find("\tn\tn_sem\t") != std::string::npos);
  CHECK(lines[0].find("\tsigma_rz\tsigma_rz_sem\t") != std::string::npos);
  for (const auto& l : lines) {
    CHECK(columns(l) == columns(lines[0]));
    CHECK(l.find('#') == std::string::npos);
  }
  CHECK(lines[1].rfind("0\t0\t1\t", 0) == 0);

  // --tsv puts the table elsewhere.
  auto s = spec_for({in1}, 61, 80);
  s.tsv = path_of("table.tsv");
  gj::analysis::run_meshstats(s, path_of("mesh2.h5"), prov());
  CHECK(fs::exists(written("table.tsv")));
}

TEST_CASE("the default window is docs/MODEL.md's steady window, refused when it does not fit", "[meshstats]") {
  // t_imp = gap / speed = 1: the window is [51, 171] for L = 200, u0 = 1.
  const auto file = path_of("long.h5");
  write_small(file, range(0, 200, 10));
  const auto ms = gj::analysis::compute_meshstats(spec_for({file}, std::nullopt, std::nullopt),
                                                  gj::analysis::open_trajectories({file}));
  CHECK(ms.default_window);
  CHECK(ms.window.tmin == 51);
  CHECK(ms.window.tmax == 171);
  CHECK(ms.total_frames() == 12);  // 60 .. 170
  // Only --tmax given: the start is still the default.
  const auto half = gj::analysis::compute_meshstats(spec_for({file}, std::nullopt, 100),
                                                    gj::analysis::open_trajectories({file}));
  CHECK(half.window.tmin == 51);
  CHECK(half.window.tmax == 100);

  const auto short_run = path_of("short.h5");
  write_small(short_run, range(0, 100, 10));
  refuses(spec_for({short_run}, std::nullopt, std::nullopt), "outside the run's frames [0, 100]: give --tmin and --tmax");
  Scene stubby;
  stubby.jetgen.set("length", 50.0);  // 1 + 50 - 30 < 51
  const auto stub = path_of("stub.h5");
  write_small(stub, range(0, 200, 10), stubby);
  refuses(spec_for({stub}, std::nullopt, std::nullopt), "is empty");
}

TEST_CASE("the window's plateau: grains in the region and the force on the target", "[meshstats]") {
  // A steady run, then one whose region fills up during the window, with a rising target force.
  const auto steady = path_of("steady.h5"), filling = path_of("filling.h5");
  const auto times = range(60, 79, 1);
  write_small(steady, times);
  {
    const int n = 200;
    SyntheticTrajectory traj(filling, n, Scene(), Layout{});
    gj::test::Normal rnd(8);
    std::vector<double> force;
    for (std::size_t f = 0; f < times.size(); ++f) {
      SyntheticFrame fr;
      fr.time = times[f];
      fr.position.resize(3, n);
      fr.velocity.setZero(3, n);
      const auto inside = static_cast<int>(n * (f + 1) / times.size());
      for (int i = 0; i < n; ++i)
        fr.position.col(i) = Eigen::Vector3d(4 * rnd.uniform(), 0.1, i < inside ? 2.0 : 20.0);
      traj.append(fr);
      force.push_back(10.0 + f);
    }
    traj.observable("target_force", times, force);
    traj.commit();
  }
  const auto a = gj::analysis::compute_meshstats(spec_for({steady}), gj::analysis::open_trajectories({steady}));
  REQUIRE(a.plateaus.size() == 1);  // no /observables/target_force in this file
  CHECK(a.plateaus[0].what == "region_count");
  CHECK(a.plateaus[0].checked);
  CHECK(a.plateaus[0].steady);
  const auto b = gj::analysis::compute_meshstats(spec_for({filling}), gj::analysis::open_trajectories({filling}));
  REQUIRE(b.plateaus.size() == 2);
  CHECK(!b.plateaus[0].steady);
  CHECK(b.plateaus[1].what == "target_force");
  CHECK(b.plateaus[1].first == Approx(14.5));
  CHECK(b.plateaus[1].second == Approx(24.5));
  CHECK(!b.plateaus[1].steady);
  // The tool still writes its output, with the warning on stderr and the numbers in /parameters.
  const auto out = path_of("filling-mesh.h5");
  gj::analysis::run_meshstats(spec_for({filling}), out, prov());
  const auto p = gj::io::InputFile(out).parameters("meshstats");
  CHECK(p.integer("steady_target_force") == 0);
  CHECK(std::get<std::vector<double>>(*p.find("plateau_target_force"))[1] == Approx(24.5));
}

TEST_CASE("meshstats refuses bad inputs with one line and no output", "[meshstats]") {
  const auto good = path_of("good.h5");
  write_small(good, range(60, 65, 1));

  SECTION("no virial") {
    Layout layout;
    layout.virial = false;
    const auto file = path_of("novirial.h5");
    write_small(file, range(60, 65, 1), Scene(), layout);
    refuses(spec_for({good, file}), "demrun with --virial");
  }
  SECTION("different scenes") {
    Scene other;
    other.jetgen.set("fill", 0.8);
    const auto file = path_of("other-fill.h5");
    write_small(file, range(60, 65, 1), other);
    refuses(spec_for({good, file}), "/parameters/jetgen/fill is 0.9 there, 0.8 here");
    Scene mu;
    mu.demrun.set("mu", 0.0);
    const auto file2 = path_of("other-mu.h5");
    write_small(file2, range(60, 65, 1), mu);
    refuses(spec_for({good, file2}), "/parameters/demrun/mu");
    Scene extra;
    extra.wallgen.set("jitter", 0.05);
    const auto file3 = path_of("other-wall.h5");
    write_small(file3, range(60, 65, 1), extra);
    refuses(spec_for({good, file3}), "/parameters/wallgen has no attribute 'jitter'");
  }
  SECTION("seeds may differ, as may command lines and versions") {
    Scene s;
    s.jetgen.set("seed", std::int64_t{99});
    s.wallgen.set("seed", std::int64_t{4});
    const auto file = path_of("seed99.h5");
    write_small(file, range(60, 65, 1), s);
    const auto inputs = gj::analysis::open_trajectories({good, file});
    CHECK_NOTHROW(gj::analysis::check_inputs(inputs));
  }
  SECTION("no frames in the window") {
    refuses(spec_for({good}, 100, 200), "no frames in the window [100, 200]");
  }
  SECTION("NaN in a frame") {
    const auto file = path_of("nan.h5");
    write_small(file, range(60, 65, 1), Scene(), Layout{}, true);
    refuses(spec_for({good, file}), "NaN");
  }
  SECTION("not a trajectory, and bad options") {
    refuses(spec_for({path_of("missing.h5")}), "no such file");
    refuses(spec_for({good}, 70, 60), "--tmin 70 is after --tmax 60");
    auto s = spec_for({good});
    s.r_tar = -1;
    refuses(s, "--r-tar");
  }
}

TEST_CASE("the meshstats binary: exit 1, one stderr line, no output", "[meshstats][cli]") {
  Layout layout;
  layout.virial = false;
  const auto file = path_of("cli-novirial.h5");
  write_small(file, range(60, 65, 1), Scene(), layout);
  const auto out = path_of("cli-out.h5"), err = path_of("cli-err.txt");
  const std::string cmd = std::string(GRANJET_BIN_DIR) + "/meshstats " + file + " --tmin 60 --tmax 65 -o " + out + " 2>" + err;
  const int status = std::system(cmd.c_str());
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 1);
  CHECK(!fs::exists(out));
  std::ifstream in(err);
  std::string line, rest;
  std::getline(in, line);
  CHECK(line.rfind("meshstats: ", 0) == 0);
  CHECK(line.find("--virial") != std::string::npos);
  CHECK(!std::getline(in, rest));

  const auto good = path_of("cli-good.h5");
  write_small(good, range(60, 65, 1));
  const std::string ok = std::string(GRANJET_BIN_DIR) + "/meshstats " + good + " --tmin 60 --tmax 65 -o " + out + " 2>" + err;
  CHECK(std::system(ok.c_str()) == 0);
  CHECK(fs::exists(out));
  std::ifstream in2(err);
  std::getline(in2, line);
  CHECK(line.find("window [60, 65]") != std::string::npos);
}

TEST_CASE("meshstats --mean-flow: recorded where not the default, refused where it cannot apply", "[meshstats]") {
  const auto in = path_of("meanflow-in.h5");
  write_small(in, range(60, 66, 1), Scene(), Layout{.spin = true});
  // The default writes what it wrote before the option existed: no mean_flow anywhere.
  const auto plain = path_of("meanflow-mesh.h5");
  gj::analysis::run_meshstats(spec_for({in}), plain, prov());
  {
    const gj::io::InputFile f(plain);
    CHECK(!f.parameters("meshstats").has("mean_flow"));
    CHECK(!f.parameters("meshstats").has("slab_dz"));
    CHECK(!gj::h5::read_attr(gj::h5::open_group(f.root(), "fields"), "mean_flow"));
  }
  for (const auto mf : {gj::analysis::MeanFlow::frame, gj::analysis::MeanFlow::slab, gj::analysis::MeanFlow::fit}) {
    const std::string name = gj::analysis::name_of(mf);
    INFO(name);
    CHECK(gj::analysis::mean_flow_of(name) == mf);
    auto s = spec_for({in});
    s.mean_flow = mf;
    if (mf == gj::analysis::MeanFlow::slab) s.slab_dz = 2.5;
    const auto out = path_of("meanflow-" + name + ".h5");
    gj::analysis::run_meshstats(s, out, prov());
    const gj::io::InputFile f(out);
    const auto p = f.parameters("meshstats");
    CHECK(p.text("mean_flow") == name);
    CHECK(p.has("slab_dz") == (mf == gj::analysis::MeanFlow::slab));
    if (mf == gj::analysis::MeanFlow::slab) CHECK(p.real("slab_dz") == 2.5);
    const auto attr = gj::h5::read_attr(gj::h5::open_group(f.root(), "fields"), "mean_flow");
    REQUIRE(attr);
    CHECK(std::get<std::string>(*attr) == name);
    // The mean velocity written is the mesh's whatever the mean subtracted.
    CHECK(gj::h5::read_dataset<double>(f.root(), "fields/v_z") ==
          gj::h5::read_dataset<double>(gj::io::InputFile(plain).root(), "fields/v_z"));
  }
  CHECK_THROWS_AS(gj::analysis::mean_flow_of("slabs"), gj::UsageError);
  auto s = spec_for({in});
  s.slab_dz = 1;
  CHECK_THROWS_AS(s.validate(), gj::UsageError);  // --slab-dz without --mean-flow slab
  refuses(s, "--slab-dz applies to --mean-flow slab only");
  s.mean_flow = gj::analysis::MeanFlow::slab;
  s.slab_dz = 1.5;
  refuses(s, "--slab-dz 1.5 does not divide the region's height dz = 5");
  s.slab_dz = 1e-4;
  refuses(s, "at most 100000 cells");
  s.slab_dz = std::nan("");
  refuses(s, "--slab-dz nan is not a finite number");
}

TEST_CASE("the meshstats binary: --mean-flow and --slab-dz", "[meshstats][cli]") {
  const auto in = path_of("cli-meanflow.h5");
  write_small(in, range(60, 65, 1));
  const auto out = path_of("cli-meanflow-out.h5"), err = path_of("cli-meanflow-err.txt");
  const auto run = [&](const std::string& options) {
    const std::string cmd = std::string(GRANJET_BIN_DIR) + "/meshstats " + in + " --tmin 60 --tmax 65 " +
                            options + " -o " + out + " 2>" + err;
    const int status = std::system(cmd.c_str());
    REQUIRE(WIFEXITED(status));
    return WEXITSTATUS(status);
  };
  const auto first_line = [&] {
    std::ifstream e(err);
    std::string line;
    std::getline(e, line);
    return line;
  };
  CHECK(run("--mean-flow slabs") == 1);  // a value outside the set, as every tool's
  CHECK(first_line().find("--mean-flow") != std::string::npos);
  CHECK(!fs::exists(out));
  CHECK(run("--slab-dz 1") == 2);  // slabs of a mean flow that has none
  CHECK(first_line().find("--slab-dz applies to --mean-flow slab only") != std::string::npos);
  CHECK(!fs::exists(out));
  CHECK(run("--mean-flow slab --slab-dz 2") == 1);
  CHECK(first_line() == "meshstats: --slab-dz 2 does not divide the region's height dz = 5: give dz / n for a whole n");
  CHECK(!fs::exists(out));
  CHECK(run("--mean-flow slab --slab-dz 2.5") == 0);
  CHECK(gj::io::InputFile(out).parameters("meshstats").text("mean_flow") == "slab");
  fs::remove(out);
  CHECK(run("--mean-flow fit") == 0);
  CHECK(gj::io::InputFile(out).parameters("meshstats").text("mean_flow") == "fit");
}
