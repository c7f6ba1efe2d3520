// wallgen: build the bumpy target, a tethered triangular layer of wall particles (docs/MODEL.md).
#include "cli/cli.hpp"
#include "io/atomic.hpp"
#include "scene/wall.hpp"

int main(int argc, char** argv) {
  gj::scene::WallSpec spec;
  std::string output;
  const gj::cli::ToolInfo info{
      "wallgen",
      "Build the target: one layer of wall particles (diameter 1 d, mass 1 m) on a triangular "
      "lattice, centres inside a disc of --diameter at z = -d/2, each tethered to its anchor and "
      "linked to its lattice neighbours (rest length: the initial distance). The built target's "
      "extent, outer_diameter (twice the largest distance of a particle's edge from the axis), is "
      "recorded beside --diameter: at small --diameter the lattice decides it. Units: d, m, u0.",
      "wallgen --diameter 22 -o wall.h5"};
  auto setup = [&](CLI::App& app) {
    app.add_option("--diameter", spec.diameter, "diameter D_tar of the target disc [d]")
        ->check(gj::cli::positive())->capture_default_str();
    app.add_option("--spacing", spec.spacing, "lattice spacing [d]")->check(gj::cli::in_range(0.5, 2))->capture_default_str();
    app.add_option("--jitter", spec.jitter,
                   "random displacement of each coordinate, uniform in [-J, J] [d] (rougher target)")
        ->check(gj::cli::non_negative())->capture_default_str();
    app.add_option("--centre", spec.centre,
                   "where the disc's centre sits: site (a particle on the axis) or hollow (between "
                   "three particles); small targets of different --diameter differ only with hollow "
                   "at some sizes, so /parameters/wallgen records the built disc, outer_diameter")
        ->check(CLI::IsMember({"site", "hollow"}))->capture_default_str();
    gj::cli::add_seed(app, spec.seed, "the jitter");
    gj::cli::add_output(app, output);
  };
  auto run = [&](const gj::io::Provenance& prov) {
    gj::io::check_paths({}, {{"-o", output}});
    gj::scene::run_wallgen(spec, output, prov);
  };
  return gj::cli::run_tool(argc, argv, info, setup, run);
}
