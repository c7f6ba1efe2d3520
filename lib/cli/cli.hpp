#pragma once
// The command-line layer every tool shares (CLI11). One main wrapper gives all tools the same
// --help, --version, --config, -o/--output, --seed and --threads, and the same exit codes:
//   0 success; 1 bad input or a failed run (a file, a dataset, a value out of range, NaN);
//   2 bad usage (unknown option, missing or conflicting options).
// Every error is one stderr line "tool: message".
#include <cstdint>
#include <functional>
#include <limits>
#include <string>

#include <CLI/CLI.hpp>

#include "io/h5md.hpp"

namespace gj::cli {

struct ToolInfo {
  std::string name;         // e.g. "jetgen"
  std::string description;  // one paragraph for --help
  std::string example;      // an example command line for the footer of --help
};

// Parses the command line with `setup`'s options, then calls `run`. Returns the exit status.
// `run` receives the provenance (tool name and command line) for its output file.
int run_tool(int argc, char** argv, const ToolInfo& info,
             const std::function<void(CLI::App&)>& setup,
             const std::function<void(const io::Provenance&)>& run);

// Shared options: the same name, meaning and help text in every tool.
CLI::Option* add_output(CLI::App& app, std::string& path);
// --seed: an integer in [0, kMaxSeed], the range an int64 attribute records exactly; anything
// else (negative, too large, not an integer) is refused with the range.
inline constexpr auto kMaxSeed = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
CLI::Option* add_seed(CLI::App& app, std::uint64_t& seed, const std::string& what);
CLI::Option* add_threads(CLI::App& app, int& threads);

// Validators: values must be finite numbers (NaN and Inf are refused) in a range.
CLI::Validator finite();
CLI::Validator positive();                       // finite, > 0
CLI::Validator non_negative();                   // finite, >= 0
CLI::Validator in_range(double lo, double hi);   // finite, lo <= x <= hi
CLI::Validator above(double lo, double hi);      // finite, lo < x <= hi
CLI::Validator below(double lo, double hi);      // finite, lo <= x < hi

// The "Example:" footer of --help; a subcommand gets its own this way (else its parent's).
void set_example(CLI::App& app, const std::string& example);

// Applies --threads (OpenMP); 0 means all cores.
void set_threads(int threads);
// The --threads of a run that does not give it: the CPUs Slurm gives the job step
// (SLURM_CPUS_PER_TASK, an integer in [1, 4096]) where set, so that `srun -c N tool ...` uses its N
// CPUs; `fallback` otherwise (unset, empty or not such an integer: Slurm sets it only with -c).
int threads_default(int fallback);
// The cores this process may run on (OpenMP's count).
int cores();

}  // namespace gj::cli
