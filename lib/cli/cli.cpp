#include "cli/cli.hpp"

#include <cmath>
#include <iostream>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "core/error.hpp"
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
  return app.add_option("--seed", seed, "random seed for " + what + " (same seed, same file)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
}

CLI::Option* add_threads(CLI::App& app, int& threads) {
  return app.add_option("--threads", threads, "worker threads (0: all cores)")
      ->check(CLI::Range(0, 4096))
      ->capture_default_str();
}

int cores() {
#ifdef _OPENMP
  return omp_get_num_procs();
#else
  return 1;
#endif
}

void set_threads(int threads) {
#ifdef _OPENMP
  omp_set_num_threads(threads > 0 ? threads : cores());
#else
  (void)threads;
#endif
}

int run_tool(int argc, char** argv, const ToolInfo& info,
             const std::function<void(CLI::App&)>& setup,
             const std::function<void(const io::Provenance&)>& run) {
  CLI::App app(info.description, info.name);
  app.set_version_flag("--version", std::string(info.name) + " (granjet) " + kVersionString);
  app.set_config("--config", "", "read options from a TOML file (the command line overrides it)");
  if (!info.example.empty()) app.footer("Example:\n  " + info.example);
  app.get_formatter()->column_width(34);
  setup(app);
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
  } catch (const CLI::ParseError& e) {
    std::cerr << info.name << ": " << one_line(e.what()) << " (see --help)\n";
    return 2;
  }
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
