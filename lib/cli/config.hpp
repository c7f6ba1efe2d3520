#pragma once
// --config FILE, the TOML config of every tool (CLI11's reader, checked): each key must name an
// option, by its long name with '_' or '-' between words (t_end = 2 is --t-end 2), so that a
// misspelled key is refused instead of ignored. A tool's own /parameters/<tool> record, written
// as KEY = VALUE lines, is accepted too, so that a run can be repeated from its file: the values
// it records that are not options (derived ones, e.g. demrun's t_c) are ignored, by the rules of
// config.cpp's table, which --help of --config spells out. Sections: [SUBCOMMAND] for a tool
// with subcommands (fitkin); keys outside a section then go to the subcommand on the command line.
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

namespace gj::cli {

class CheckedConfig : public CLI::ConfigTOML {
 public:
  CheckedConfig(CLI::App& app, std::string tool) : app_(&app), tool_(std::move(tool)) {}

  // CLI11 reads each --config file through this: the items, resolved to option names (or
  // dropped as a record's derived values); throws CLI::ConfigError naming an unknown key or
  // section and the nearest valid name.
  std::vector<CLI::ConfigItem> from_config(std::istream& input) const override;

  // The keys dropped as derived values, per file, for a note on stderr.
  [[nodiscard]] const std::vector<std::pair<std::string, std::vector<std::string>>>& ignored() const {
    return ignored_;
  }

 private:
  CLI::App* app_;
  std::string tool_;
  mutable std::size_t files_read_ = 0;  // CLI11 reads the --config files last to first
  mutable std::vector<std::pair<std::string, std::vector<std::string>>> ignored_;
};

// Sets `app`'s config reader to a CheckedConfig (returned, for its notes) and --config's help to
// the rules; call once the options and subcommands are set up.
std::shared_ptr<CheckedConfig> check_config(CLI::App& app, const std::string& tool);

// Levenshtein distance (insertions, deletions, substitutions), for the nearest-name hints.
std::size_t edit_distance(const std::string& a, const std::string& b);

// The candidate nearest to `name` ("" if none), ties to the first.
std::string nearest(const std::string& name, const std::vector<std::string>& candidates);

}  // namespace gj::cli
