#include "cli/config.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <fmt/format.h>

namespace gj::cli {

namespace {

// How a key of a tool's /parameters/<tool> record that is not simply an option is read back.
// The table must follow what the tools record (lib/scene/*.cpp, lib/dem/params.cpp
// as_parameters, lib/run/demrun.cpp setup_parameters, lib/analysis/*.cpp, lib/theory/fitkin.cpp):
// tests/cli/config.sh gives each tool its own record and fails on a key missing here.
enum class Rule {
  derived,   // not an option: ignored (a trailing '*' matches any suffix)
  beside,    // an option, but derived from `other` when the same section holds it: ignored then
  infinite,  // an option, ignored when infinite (what a run without that limit records)
  alias,     // sets the option `other`
  negated,   // sets the option `other` to minus its value
};
struct KeyRule {
  Rule rule;
  std::string key;    // as recorded, words joined by '_'
  std::string other;  // beside: a recorded key; alias, negated: an option's long name
};

const std::vector<KeyRule>& rules_of(const std::string& tool) {
  using R = Rule;
  static const std::map<std::string, std::vector<KeyRule>> table{
      {"jetgen",
       {{R::beside, "area", "diameter"},  // a circular jet records its area and aspect 1
        {R::beside, "aspect", "diameter"},
        {R::beside, "length", "count_requested"},  // a jet of --count N records its length
        {R::beside, "count", "length"},            // the grains made, whatever the extent given
        {R::alias, "count_requested", "count"},
        {R::derived, "semi_axis_x", ""}, {R::derived, "semi_axis_y", ""},
        {R::derived, "equivalent_diameter", ""}, {R::derived, "eccentricity", ""},
        {R::derived, "fill_realised", ""}, {R::derived, "phi0", ""}, {R::derived, "sites", ""},
        {R::derived, "vacancies", ""}, {R::derived, "planes", ""}, {R::derived, "z_lowest", ""},
        {R::derived, "lattice", ""}, {R::derived, "lattice_constant", ""},
        {R::derived, "lattice_angle", ""}, {R::derived, "lattice_offset", ""}}},
      {"wallgen",
       {{R::derived, "radius", ""}, {R::derived, "count", ""}, {R::derived, "links", ""},
        {R::derived, "z_centres", ""}, {R::derived, "particle_diameter", ""},
        {R::derived, "particle_mass", ""}, {R::derived, "lattice", ""},
        {R::derived, "outer_radius", ""}, {R::derived, "outer_diameter", ""}}},
      {"demrun",
       {{R::beside, "e", "eta_n"},  // the record's e is the restitution of its eta_n
        {R::infinite, "zone_radius", ""}, {R::infinite, "z_min", ""},  // no wall, no zone
        {R::negated, "z_min", "margin-z"},
        {R::derived, "t_c", ""}, {R::derived, "dt_max", ""}, {R::derived, "dt_rule", ""},
        {R::derived, "frame_every", ""}, {R::derived, "mass", ""},
        {R::derived, "particle_diameter", ""}, {R::derived, "moment_of_inertia", ""},
        {R::derived, "resumed_from", ""}, {R::derived, "resumed_at_step", ""},
        {R::derived, "contact_speed", ""}, {R::derived, "dt_overlap", ""}}},  // (a law that is not linear)
      {"meshstats",
       {{R::derived, "window", ""}, {R::derived, "dr", ""}, {R::derived, "seeds", ""},
        {R::derived, "frames", ""}, {R::derived, "jet_seeds", ""}, {R::derived, "inputs", ""},
        {R::derived, "plateau_*", ""}, {R::derived, "steady_*", ""},
        {R::derived, "inputs_unfinished", ""}, {R::derived, "unfinished_inputs", ""}}},
      {"scatter",
       {{R::derived, "inputs", ""}, {R::derived, "seeds", ""}, {R::derived, "v_n_normalisation", ""},
        {R::derived, "phi_convention", ""}, {R::derived, "sem_convention", ""},
        {R::derived, "inputs_unfinished", ""}, {R::derived, "unfinished_inputs", ""}}},
      {"fitkin",
       {{R::derived, "inputs", ""}, {R::derived, "model", ""}, {R::derived, "weights", ""},
        {R::derived, "ring_band", ""}, {R::derived, "branch", ""}, {R::derived, "bootstrap_method", ""}}},
  };
  static const std::vector<KeyRule> none;
  const auto it = table.find(tool);
  return it == table.end() ? none : it->second;
}

// Every record holds these (lib/io/h5md.cpp, OutputFile::write_parameters).
const std::vector<std::string> kEveryRecord{"command_line", "version"};

std::string with(std::string s, char from, char to) {
  std::replace(s.begin(), s.end(), from, to);
  return s;
}
std::string underscored(const std::string& s) { return with(s, '-', '_'); }

bool matches(const std::string& pattern, const std::string& key) {
  if (!pattern.empty() && pattern.back() == '*')
    return key.compare(0, pattern.size() - 1, pattern, 0, pattern.size() - 1) == 0;
  return pattern == key;
}

bool infinite(const CLI::ConfigItem& item) {
  if (item.inputs.empty()) return false;
  for (const auto& v : item.inputs) {
    try {
      std::size_t used = 0;
      const double x = std::stod(v, &used);
      if (used != v.size() || !std::isinf(x)) return false;
    } catch (...) {
      return false;
    }
  }
  return true;
}

bool marker(const CLI::ConfigItem& item) { return item.name == "++" || item.name == "--"; }

// The option a config key names in `app`, as CLI11 looks it up ("--name", "-n", a positional's
// name), with '_' read as '-'; the name to give CLI11, or "".
std::string option_name(const CLI::App& app, const std::string& key) {
  for (const std::string& k : {key, with(key, '_', '-')}) {
    if (app.get_option_no_throw("--" + k)) return k;
    if (k.size() == 1 && app.get_option_no_throw("-" + k)) return k;
    if (k == key && app.get_option_no_throw(k)) return k;
  }
  return "";
}

// The names a config key can take in `app`, written as the key is (with '_' if it has one).
std::vector<std::string> key_names(const CLI::App& app, bool underscores) {
  std::vector<std::string> names;
  for (const CLI::Option* o : app.get_options()) {
    for (const auto& l : o->get_lnames())
      if (l != "help" && l != "version") names.push_back(underscores ? underscored(l) : l);
    if (o->get_lnames().empty() && !o->get_name().empty()) names.push_back(o->get_name());
  }
  return names;
}

std::vector<std::string> subcommand_names(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::App* s : app.get_subcommands([](const CLI::App*) { return true; }))
    names.push_back(s->get_name());
  return names;
}

// "did you mean 'X'?" when X is close to `what`, else only the nearest name.
std::string hint(const std::string& what, const std::string& near, const std::string& quoted) {
  if (near.empty()) return "";
  const std::size_t d = edit_distance(what, near);
  const std::size_t close = std::max<std::size_t>(2, std::min(what.size(), near.size()) / 3);
  return d <= close ? fmt::format(" (did you mean {}?)", quoted)
                    : fmt::format(" (no option is close to it; the nearest is {}; see --help)", quoted);
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

}  // namespace

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::string nearest(const std::string& name, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = 0;
  for (const auto& c : candidates) {
    const std::size_t d = edit_distance(name, c);
    if (best.empty() || d < best_d) best = c, best_d = d;
  }
  return best;
}

std::vector<CLI::ConfigItem> CheckedConfig::from_config(std::istream& input) const {
  const auto given = app_->get_config_ptr()->results();
  const std::string file = files_read_ < given.size() ? given[given.size() - 1 - files_read_] : "FILE";
  ++files_read_;
  const std::string where = "--config " + file + ": ";
  auto fail = [&](const std::string& msg) { throw CLI::ConfigError(where + msg); };

  const std::vector<CLI::ConfigItem> read = CLI::ConfigTOML::from_config(input);
  std::map<std::vector<std::string>, std::set<std::string>> present;  // keys per section
  for (const auto& it : read)
    if (!marker(it)) present[it.parents].insert(underscored(it.name));

  const auto subs = subcommand_names(*app_);
  const auto chosen = app_->get_subcommands();  // those on the command line, parsed already
  const auto& rules = rules_of(tool_);
  std::vector<std::string> dropped;
  std::vector<CLI::ConfigItem> out;
  for (CLI::ConfigItem it : read) {
    // The section: a subcommand's name, for tools that have them.
    const CLI::App* target = app_;
    for (const auto& p : it.parents) {
      const CLI::App* next = nullptr;
      for (const CLI::App* s : target->get_subcommands([](const CLI::App*) { return true; }))
        if (s->get_name() == p) next = s;
      if (!next) {
        const auto names = subcommand_names(*target);
        if (names.empty())
          fail(fmt::format("unknown section [{}] ({} has no sections: write KEY = VALUE lines)",
                           joined(it.parents), tool_));
        const std::string near = nearest(p, names);
        fail(fmt::format("unknown section [{}] ({}the sections are the subcommands: {})", p,
                         edit_distance(p, near) <= 2 ? fmt::format("did you mean [{}]? ", near) : "",
                         joined(names)));
      }
      target = next;
    }
    if (marker(it)) {
      out.push_back(std::move(it));
      continue;
    }
    const std::string key = underscored(it.name);
    const auto& here = present[it.parents];
    auto rule_for = [&](Rule r) -> const KeyRule* {
      for (const auto& k : rules)
        if (k.rule == r && matches(k.key, key)) return &k;
      return nullptr;
    };
    auto drop = [&] { dropped.push_back(key); };
    if (std::find(kEveryRecord.begin(), kEveryRecord.end(), key) != kEveryRecord.end()) { drop(); continue; }
    if (const KeyRule* k = rule_for(Rule::beside); k && here.count(k->other)) { drop(); continue; }
    if (rule_for(Rule::infinite) && infinite(it)) { drop(); continue; }

    // Keys outside a section of a tool with subcommands go to the one on the command line.
    const CLI::App* in = target;
    if (in == app_ && !subs.empty() && option_name(*in, it.name).empty()) {
      if (chosen.empty())
        fail(fmt::format("key '{}' belongs to a subcommand: give one ({}) on the command line, or put "
                         "the key in its [SUBCOMMAND] section",
                         it.name, joined(subs)));
      in = chosen.front();
      it.parents = {in->get_name()};
    }
    if (std::string name = option_name(*in, it.name); !name.empty()) {
      it.name = name;
      out.push_back(std::move(it));
      continue;
    }
    if (const KeyRule* k = rule_for(Rule::alias)) {
      it.name = k->other;
      out.push_back(std::move(it));
      continue;
    }
    if (const KeyRule* k = rule_for(Rule::negated)) {
      it.name = k->other;
      for (auto& v : it.inputs)
        v = !v.empty() && v[0] == '-' ? v.substr(1) : "-" + (!v.empty() && v[0] == '+' ? v.substr(1) : v);
      out.push_back(std::move(it));
      continue;
    }
    if (rule_for(Rule::derived)) { drop(); continue; }
    const bool underscores = it.name.find('_') != std::string::npos;
    const std::string near = nearest(underscores ? key : it.name, key_names(*in, underscores));
    const std::string full = in == target && !it.parents.empty()
                                 ? CLI::detail::join(it.parents, ".") + "." + it.name
                                 : it.name;
    fail(fmt::format("unknown key '{}'{}", full, hint(underscores ? key : it.name, near, "'" + near + "'")));
  }
  if (!dropped.empty()) ignored_.emplace_back(file, std::move(dropped));
  return out;
}

std::shared_ptr<CheckedConfig> check_config(CLI::App& app, const std::string& tool) {
  auto reader = std::make_shared<CheckedConfig>(app, tool);
  app.config_formatter(reader);
  app.allow_config_extras(CLI::config_extras_mode::error);  // the reader refuses them first

  std::vector<std::string> ignored = kEveryRecord, infinite_keys;
  std::string sets;
  for (const auto& k : rules_of(tool)) {
    switch (k.rule) {
      case Rule::derived: ignored.push_back(k.key); break;
      case Rule::beside: ignored.push_back(fmt::format("{} if {} is there too", k.key, k.other)); break;
      case Rule::infinite: infinite_keys.push_back(k.key); break;
      case Rule::alias: sets += fmt::format("; {} sets --{}", k.key, k.other); break;
      case Rule::negated: sets += fmt::format("; {} sets --{} to -{}", k.key, k.other, k.key); break;
    }
  }
  if (!infinite_keys.empty()) ignored.push_back(joined(infinite_keys) + " if infinite");
  const bool has_subs = !subcommand_names(app).empty();
  app.get_config_ptr()->description(fmt::format(
      "read options from a TOML file of KEY = VALUE lines (the command line overrides it). KEY is an "
      "option's long name, '_' or '-' between words (t_end = 2 is --t-end 2); an unknown key is an "
      "error. {} A file holding a run's /parameters/{} attributes repeats the run: the keys recorded "
      "that are not options are ignored, and named on stderr: {}{}.",
      has_subs ? "A [SUBCOMMAND] section holds that subcommand's keys (one file can hold them all); "
                 "keys outside a section go to the subcommand on the command line."
               : "Sections are refused.",
      tool, joined(ignored), sets));
  return reader;
}

}  // namespace gj::cli
