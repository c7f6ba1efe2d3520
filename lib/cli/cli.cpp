#include "cli/cli.hpp"

#include <charconv>
#include <cstdlib>
#include <cmath>
#include <iostream>
#include <string_view>

#include "cli/config.hpp"
#include "core/error.hpp"
#include "core/threads.hpp"
#include "granjet/version.hpp"

namespace gj::cli {

namespace {

// One line: CLI11 messages sometimes span lines.
std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

CLI::Validator number_check(const std::function<std::string(double)>& check,
                            const std::string& desc) {
  return CLI::Validator(
      [check](std::string& s) -> std::string {
        double x = 0;
        std::size_t used = 0;
        try {
          x = std::stod(s, &used);
        } catch (...) {
          return "'" + s + "' is not a number";
        }
        if (used != s.size()) return "'" + s + "' is not a number";
        if (!std::isfinite(x)) return "'" + s + "' is not a finite number";
        return check(x);
      },
      desc);
}

std::string fmt_num(double x) { return fmt::format("{:g}", x); }

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

// For a tool with subcommands given none: which word was taken for one, and the valid ones;
// "" otherwise.
std::string subcommand_problem(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::App* s : app.get_subcommands([](const CLI::App*) { return true; }))
    names.push_back(s->get_name());
  if (names.empty() || !app.get_subcommands().empty()) return "";
  const auto rest = app.remaining();
  if (rest.empty() || rest.front().empty() || rest.front()[0] == '-')
    return fmt::format("a subcommand is required: one of {}", joined(names));
  const std::string& word = rest.front();
  const std::string near = nearest(word, names);
  return fmt::format("unknown subcommand '{}'{}; the subcommands are {}", word,
                     edit_distance(word, near) <= 2 ? fmt::format(" (did you mean '{}'?)", near) : "",
                     joined(names));
}

}  // namespace

CLI::Validator finite() {
  return number_check([](double) { return std::string(); }, "FINITE");
}
CLI::Validator positive() {
  return number_check([](double x) { return x > 0 ? "" : fmt_num(x) + " must be > 0"; }, "> 0");
}
CLI::Validator non_negative() {
  return number_check([](double x) { return x >= 0 ? "" : fmt_num(x) + " must be >= 0"; }, ">= 0");
}
CLI::Validator in_range(double lo, double hi) {
  return number_check(
      [lo, hi](double x) {
        return (x >= lo && x <= hi) ? std::string()
                                    : fmt::format("{:g} is out of range [{:g}, {:g}]", x, lo, hi);
      },
      fmt::format("in [{:g}, {:g}]", lo, hi));
}
CLI::Validator below(double lo, double hi) {
  return number_check(
      [lo, hi](double x) {
        return (x >= lo && x < hi) ? std::string()
                                   : fmt::format("{:g} is out of range [{:g}, {:g})", x, lo, hi);
      },
      fmt::format("in [{:g}, {:g})", lo, hi));
}
CLI::Validator above(double lo, double hi) {
  return number_check(
      [lo, hi](double x) {
        return (x > lo && x <= hi) ? std::string()
                                   : fmt::format("{:g} is out of range ({:g}, {:g}]", x, lo, hi);
      },
      fmt::format("in ({:g}, {:g}]", lo, hi));
}

CLI::Option* add_output(CLI::App& app, std::string& path) {
  return app
      .add_option("-o,--output", path,
                  "output file; written under a temporary name and renamed when complete")
      ->required();
}

CLI::Option* add_seed(CLI::App& app, std::uint64_t& seed, const std::string& what) {
  // Checked on the text: CLI11's conversion saturates an out-of-range integer silently, and a
  // seed above kMaxSeed would not survive the int64 attribute it is recorded in.
  const CLI::Validator range(
      [](std::string& s) -> std::string {
        std::uint64_t v = 0;
        const char* end = s.data() + s.size();
        const auto [ptr, ec] = std::from_chars(s.data(), end, v);
        const bool digits = !s.empty() && s.find_first_not_of("0123456789") == std::string::npos;
        const bool negative = s.size() > 1 && s[0] == '-' &&
                              s.find_first_not_of("0123456789", 1) == std::string::npos;
        if (!digits && !negative) return fmt::format("'{}' is not an integer in [0, {}]", s, kMaxSeed);
        if (negative || ec != std::errc() || ptr != end || v > kMaxSeed)
          return fmt::format("{} is out of range [0, {}]", s, kMaxSeed);
        return "";
      },
      fmt::format("in [0, {}]", kMaxSeed));
  return app
      .add_option("--seed", seed, "random seed for " + what + " (same seed, same file)")
      ->check(range)
      ->capture_default_str();
}

void set_example(CLI::App& app, const std::string& example) {
  app.footer("Example:\n  " + example);
}

CLI::Option* add_threads(CLI::App& app, int& threads) {
  return app.add_option("--threads", threads, "worker threads (0: all cores); not given: SLURM_CPUS_PER_TASK where set")
      ->check(CLI::Range(0, 4096))
      ->capture_default_str();
}

int cores() { return gj::cores(); }

void set_threads(int threads) { gj::set_threads(threads); }

int threads_default(int fallback) {
  const char* env = std::getenv("SLURM_CPUS_PER_TASK");
  if (env == nullptr) return fallback;
  const std::string_view s(env);
  int n = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), n);
  if (s.empty() || ec != std::errc() || ptr != s.data() + s.size() || n < 1 || n > 4096) return fallback;
  return n;
}

int run_tool(int argc, char** argv, const ToolInfo& info,
             const std::function<void(CLI::App&)>& setup,
             const std::function<void(const io::Provenance&)>& run) {
  CLI::App app(info.description, info.name);
  app.set_version_flag("--version", std::string(info.name) + " (granjet) " + kVersionString);
  app.set_config("--config", "", "read options from a TOML file (the command line overrides it)");
  if (!info.example.empty()) set_example(app, info.example);
  app.get_formatter()->column_width(34);
  app.fallthrough();  // subcommands pass on what is not theirs: --config after a subcommand
  setup(app);
  const auto config = check_config(app, info.name);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ValidationError& e) {
    std::cerr << info.name << ": " << one_line(e.what()) << "\n";
    return 1;
  } catch (const CLI::ConversionError& e) {
    std::cerr << info.name << ": " << one_line(e.what()) << "\n";
    return 1;
  } catch (const CLI::FileError& e) {
    std::cerr << info.name << ": " << one_line(e.what()) << "\n";
    return 1;
  } catch (const CLI::ConfigError& e) {  // a config file's content is input
    std::cerr << info.name << ": " << one_line(e.what()) << "\n";
    return 1;
  } catch (const CLI::ParseError& e) {
    const std::string sub = subcommand_problem(app);
    std::cerr << info.name << ": " << one_line(sub.empty() ? e.what() : sub) << " (see --help)\n";
    return 2;
  }
  for (const auto& [file, keys] : config->ignored())
    std::cerr << info.name << ": note: --config " << file << ": ignored as recorded values that are not "
              << "options: " << joined(keys) << "\n";
  try {
    run(io::Provenance{info.name, io::join_command_line(argc, argv)});
    return 0;
  } catch (const UsageError& e) {
    std::cerr << info.name << ": " << one_line(e.what()) << " (see --help)\n";
    return 2;
  } catch (const InputError& e) {
    std::cerr << info.name << ": " << one_line(e.what()) << "\n";
    return 1;
  } catch (const std::bad_alloc&) {
    std::cerr << info.name << ": out of memory\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << info.name << ": error: " << one_line(e.what()) << "\n";
    return 1;
  }
}

}  // namespace gj::cli
