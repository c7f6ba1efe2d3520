// jetgen: build the incoming fcc jet with vacancies (docs/MODEL.md, Scene) and write it as H5MD.
#include "cli/cli.hpp"
#include "io/atomic.hpp"
#include "scene/jet.hpp"

int main(int argc, char** argv) {
  gj::scene::JetSpec spec;
  double diameter = 0, area = 0, length = 0;
  std::int64_t count = 0;
  std::string output, orientation = "aligned";
  CLI::Option *o_diameter = nullptr, *o_area = nullptr, *o_length = nullptr, *o_count = nullptr;
  const gj::cli::ToolInfo info{
      "jetgen",
      "Build a dense granular jet: an fcc crystal (nearest-neighbour distance 1 d, cube axes "
      "along x, y, z) cut to a circular or elliptical cross-section, with a seeded random "
      "fraction (1 - fill) of its sites left empty. Grains move along -z at --speed; the lowest "
      "grain surface sits --gap above the target surface z = 0. Units: d, m, u0.",
      "jetgen --diameter 10 --length 40 --fill 0.9 --seed 3 --speed 1 -o jet.h5"};
  auto setup = [&](CLI::App& app) {
    o_diameter = app.add_option("--diameter", diameter, "diameter D_jet of a circular cross-section [d]")
                     ->check(gj::cli::positive());
    o_area = app.add_option("--area", area, "area of an elliptical cross-section [d^2] (with --aspect)")
                 ->check(gj::cli::positive());
    app.add_option("--aspect", spec.aspect, "aspect ratio l >= 1 of the ellipse (long axis along x)")
        ->check(gj::cli::in_range(1, 1000))->capture_default_str()
        ->needs(o_area);
    o_length = app.add_option("--length", length, "extent of the jet along z [d]; gap + length <= 999999 "
                                                  "(demrun's bound on positions is 1e6 d)")
                   ->check(gj::cli::above(0, gj::scene::kMaxTop));
    o_count = app.add_option("--count", count, "number of grains, instead of --length")
                  ->check(CLI::PositiveNumber);
    o_diameter->excludes(o_area);
    o_length->excludes(o_count);
    app.add_option("--fill", spec.fill, "f = phi0/phi_fcc, the fraction of sites kept (0, 1]")
        ->check(gj::cli::above(0, 1))->capture_default_str();
    app.add_option("--orientation", orientation,
                   "aligned: the fcc cube axes along x, y, z, a site on the axis; random: the lattice "
                   "turned about z by a random angle and shifted by a random offset within a unit cell "
                   "(from --seed), so the lattice's axes and phase do not follow the cross-section")
        ->check(CLI::IsMember({"aligned", "random"}))->capture_default_str();
    gj::cli::add_seed(app, spec.seed, "the vacancies (and a random orientation)");
    app.add_option("--speed", spec.speed, "incident speed along -z [u0]")
        ->check(gj::cli::in_range(0, 1000))->capture_default_str();
    app.add_option("--gap", spec.gap, "gap between the lowest grain surface and z = 0 [d]; gap + length "
                                      "<= 999999 (also the length --count takes)")
        ->check(gj::cli::in_range(0, gj::scene::kMaxTop))->capture_default_str();
    gj::cli::add_output(app, output);
  };
  auto run = [&](const gj::io::Provenance& prov) {
    spec.random_orientation = orientation == "random";
    if (o_diameter->count()) spec.diameter = diameter;
    if (o_area->count()) spec.area = area;
    if (o_length->count()) spec.length = length;
    if (o_count->count()) spec.count = count;
    gj::io::check_paths({}, {{"-o", output}});
    gj::scene::run_jetgen(spec, output, prov);
  };
  return gj::cli::run_tool(argc, argv, info, setup, run);
}
