// The H5MD file layer: round trips, provenance chaining, atomic output, refusing bad files.
#include <catch2/catch.hpp>

#include <atomic>
#include <filesystem>
#include <thread>
#include <fstream>

#include <sys/wait.h>
#include <unistd.h>

#include "core/error.hpp"
#include "io/background.hpp"
#include "io/h5md.hpp"
#include "scene/jet.hpp"
#include "scene/wall.hpp"

namespace fs = std::filesystem;
using gj::InputError;
using gj::io::InputFile;
using gj::io::OutputFile;

namespace {
fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("granjet-test-io-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path p = dir / name;
  fs::remove(p);
  return p;
}
std::size_t files_in(const fs::path& dir) {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}
gj::io::Provenance prov(const std::string& tool) { return {tool, tool + " --test"}; }
}  // namespace

TEST_CASE("particles and parameters survive a write/read round trip", "[io]") {
  const auto path = scratch("roundtrip.h5").string();
  gj::ParticleSet p;
  p.position = Eigen::Matrix3Xd::Random(3, 17);
  p.velocity = Eigen::Matrix3Xd::Random(3, 17);
  p.angular_velocity = Eigen::Matrix3Xd::Random(3, 17);
  gj::Parameters params;
  params.set("an_int", 42);
  params.set("a_real", 0.125);
  params.set("a_text", "fcc");
  params.set("a_vector", std::vector<double>{1, 2, 3});
  {
    OutputFile out(path, prov("jetgen"));
    out.write_parameters(params);
    gj::io::write_particles(out, "grains", p, 7, 0.5);
    out.commit();
  }
  const InputFile in(path);
  const auto q = in.particles("grains");
  CHECK(q.position == p.position);
  CHECK(q.velocity == p.velocity);
  REQUIRE(q.angular_velocity);
  CHECK(*q.angular_velocity == *p.angular_velocity);
  CHECK(in.steps("grains", "position") == std::vector<std::int64_t>{7});
  CHECK(in.times("grains", "velocity") == std::vector<double>{0.5});
  const auto r = in.parameters("jetgen");
  CHECK(r.integer("an_int") == 42);
  CHECK(r.real("a_real") == 0.125);
  CHECK(r.text("a_text") == "fcc");
  CHECK(std::get<std::vector<double>>(*r.find("a_vector")) == std::vector<double>{1, 2, 3});
  CHECK(r.text("command_line") == "jetgen --test");
  CHECK(!r.text("version").empty());
  CHECK(in.parameters("units").real("d") == 1.0);
  CHECK(in.has("h5md/creator"));
  CHECK(in.has("particles/grains/box"));
}

TEST_CASE("provenance chains: an output carries the parameters of its inputs", "[io]") {
  const auto a = scratch("chain-a.h5").string(), b = scratch("chain-b.h5").string();
  gj::scene::JetSpec spec;
  spec.diameter = 3;
  spec.length = 3;
  gj::scene::run_jetgen(spec, a, prov("jetgen"));
  {
    const InputFile in(a);
    OutputFile out(b, prov("demrun"));
    out.copy_parameters_from(in);
    gj::Parameters p;
    p.set("dt", 0.002);
    out.write_parameters(p);
    out.commit();
  }
  const InputFile in(b);
  CHECK(in.parameters("jetgen").real("diameter") == 3);
  CHECK(in.parameters("jetgen").text("command_line") == "jetgen --test");
  CHECK(in.parameters("demrun").real("dt") == 0.002);
}

TEST_CASE("atomic output: an uncommitted or failed file leaves nothing behind", "[io]") {
  const auto path = scratch("atomic.h5");
  const auto dir = path.parent_path();
  const auto before = files_in(dir);
  {
    OutputFile out(path.string(), prov("jetgen"));
    CHECK(fs::exists(out.temp_path()));
    CHECK(!fs::exists(path));
  }  // destroyed without commit, as when an exception unwinds
  CHECK(!fs::exists(path));
  CHECK(files_in(dir) == before);

  try {
    OutputFile out(path.string(), prov("jetgen"));
    gj::scene::WallSpec s;
    s.diameter = -3;  // fails half way
    gj::scene::write_wall(out, gj::scene::build_wall(s));
    out.commit();
  } catch (const InputError&) {
  }
  CHECK(!fs::exists(path));
  CHECK(files_in(dir) == before);

  CHECK_THROWS_AS(OutputFile((dir / "no-such-folder" / "x.h5").string(), prov("jetgen")), InputError);
}

TEST_CASE("a temporary left by a killed writer is removed by the next writer of that name", "[io]") {
  const auto path = scratch("stale.h5");
  const auto dir = path.parent_path();
  const pid_t child = ::fork();  // a process that has ended: its pid is free
  if (child == 0) ::_exit(0);
  REQUIRE(child > 0);
  ::waitpid(child, nullptr, 0);
  const auto dead = dir / (".stale.h5.tmp." + std::to_string(child));
  const auto live = dir / (".stale.h5.tmp." + std::to_string(::getppid()));  // our parent runs
  const auto other = dir / (".other.h5.tmp." + std::to_string(child));      // another name
  for (const auto& p : {dead, live, other}) std::ofstream(p) << "half a file";
  {
    OutputFile out(path.string(), prov("jetgen"));
    out.commit();
  }
  CHECK(fs::exists(path));
  CHECK(!fs::exists(dead));
  CHECK(fs::exists(live));
  CHECK(fs::exists(other));
  for (const auto& p : {live, other}) fs::remove(p);
}

TEST_CASE("an attribute without a value (null dataspace) reads as absent", "[io]") {
  const auto path = scratch("null-attr.h5").string();
  gj::h5::quiet();
  {
    gj::h5::Handle f(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
    gj::h5::create_group(f, "h5md");
    gj::h5::Handle g = gj::h5::create_group(f, "parameters/jetgen");
    for (hid_t obj : {g.id(), f.id()}) {
      gj::h5::Handle space(H5Screate(H5S_NULL));
      gj::h5::Handle attr(H5Acreate2(obj, obj == f.id() ? "complete" : "diameter", H5T_IEEE_F64LE, space,
                                     H5P_DEFAULT, H5P_DEFAULT));
      REQUIRE(attr.valid());
    }
    CHECK(!gj::h5::read_attr(g, "diameter"));  // once read as element 0 of an empty vector
    CHECK(gj::h5::read_attrs(g).find("diameter") == nullptr);
  }
  CHECK_THROWS_WITH(InputFile(path), Catch::Contains("incomplete"));
}

TEST_CASE("input files are checked: missing, not HDF5, not H5MD, incomplete, NaN", "[io]") {
  CHECK_THROWS_WITH(InputFile(scratch("missing.h5").string()), Catch::Contains("no such file"));
  const auto text = scratch("text.h5");
  std::ofstream(text) << "not hdf5\n";
  CHECK_THROWS_WITH(InputFile(text.string()), Catch::Contains("not an HDF5 file"));

  const auto plain = scratch("plain.h5").string();
  {
    gj::h5::quiet();
    gj::h5::Handle f(H5Fcreate(plain.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
  }
  CHECK_THROWS_WITH(InputFile(plain), Catch::Contains("not an H5MD file"));

  // An H5MD file whose writer never set complete = 1 (a killed run).
  const auto partial = scratch("partial.h5");
  {
    gj::h5::Handle f(H5Fcreate(partial.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
    gj::h5::create_group(f, "h5md");
  }
  CHECK_THROWS_WITH(InputFile(partial.string()), Catch::Contains("incomplete"));

  const auto nan = scratch("nan.h5").string();
  {
    OutputFile out(nan, prov("jetgen"));
    gj::ParticleSet p;
    p.resize(4);
    p.position(1, 2) = std::nan("");
    gj::io::write_particles(out, "grains", p);
    out.commit();
  }
  const InputFile in(nan);
  CHECK_THROWS_WITH(in.particles("grains"), Catch::Contains("NaN"));
  CHECK_THROWS_WITH(in.particles("wall"), Catch::Contains("/particles/wall"));
  CHECK_THROWS_WITH(in.parameters("jetgen"), Catch::Contains("missing /parameters/jetgen"));
}

TEST_CASE("wrong shapes and types are refused with the dataset named", "[io]") {
  const auto path = scratch("shape.h5").string();
  {
    OutputFile out(path, prov("jetgen"));
    gj::h5::Handle g = out.create_particles("grains");
    gj::io::TimeElement pos(g, "position", {5, 2});  // [frames][N][2]: not 3-vectors
    std::vector<double> v(10, 0.0);
    pos.append(0, 0.0, v.data());
    out.commit();
  }
  const InputFile in(path);
  CHECK_THROWS_WITH(in.particles("grains"), Catch::Contains("/particles/grains/position/value has the wrong shape"));
}

TEST_CASE("wall topology round trip", "[io]") {
  const auto path = scratch("wall.h5").string();
  gj::scene::WallSpec s;
  s.diameter = 6;
  gj::scene::run_wallgen(s, path, prov("wallgen"));
  const InputFile in(path);
  const auto w = gj::scene::read_wall_topology(in);
  const auto ref = gj::scene::build_wall(s);
  CHECK(w.anchor == ref.anchor);
  CHECK(w.velocity == ref.velocity);
  CHECK(w.links == ref.links);
  CHECK(w.rest == ref.rest);
  CHECK(in.parameters("wallgen").real("diameter") == 6);
}

// demrun's frame writer thread: tasks run in order and all of them before drain() returns; a
// failing task stops the queue (what follows is dropped) and its error surfaces on the caller's
// thread, once, from drain() or the next submit().
TEST_CASE("io::Background runs tasks in order and hands failures back", "[unit][io]") {
  std::vector<int> done;
  {
    gj::io::Background bg(2);
    for (int k = 0; k < 50; ++k) bg.submit([&done, k] { done.push_back(k); });
    bg.drain();
    REQUIRE(done.size() == 50);
    for (int k = 0; k < 50; ++k) CHECK(done[k] == k);

    std::atomic<bool> go{false};
    bg.submit([&go] {
      while (!go.load()) std::this_thread::yield();  // fails only once the next task is queued
      throw InputError("disk full");
    });
    bg.submit([&done] { done.push_back(-1); });
    go.store(true);
    CHECK_THROWS_WITH(bg.drain(), "disk full");
    CHECK(done.size() == 50);  // the task after the failure did not run
    bg.drain();                // the error was handed over once
    bg.submit([&done] { done.push_back(50); });
    bg.drain();
    CHECK(done.back() == 50);  // the queue runs again after the caller has seen the error
    bg.submit([] { throw InputError("second"); });
    // The destructor drains without throwing (the error is dropped).
  }
  CHECK(done.size() == 51);
}
