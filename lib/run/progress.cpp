#include "run/progress.hpp"

#include <unistd.h>

#include <cstdio>

#include <fmt/format.h>

#include "core/error.hpp"

namespace gj::dem {

Progress::Mode Progress::parse(const std::string& mode) {
  if (mode == "auto") return isatty(STDERR_FILENO) ? Mode::bar : Mode::log;
  if (mode == "bar") return Mode::bar;
  if (mode == "log") return Mode::log;
  if (mode == "none") return Mode::none;
  fail("--progress '{}' is unknown (choose auto, bar, log or none)", mode);
}

Progress::Progress(Mode mode, std::string tool, std::int64_t total_steps, std::int64_t first_step)
    : mode_(mode), tool_(std::move(tool)), total_(std::max<std::int64_t>(total_steps, 1)),
      first_(first_step), start_(std::chrono::steady_clock::now()), last_(start_) {}

double Progress::elapsed() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

static std::string clock(double s) {
  if (!(s >= 0) || s > 1e7) return "--:--";
  const auto t = static_cast<long>(s + 0.5);
  return t >= 3600 ? fmt::format("{}:{:02}:{:02}", t / 3600, t / 60 % 60, t % 60)
                   : fmt::format("{:02}:{:02}", t / 60, t % 60);
}

void Progress::update(std::int64_t step, double time, std::int64_t in_flight, std::int64_t particles) {
  grain_steps_ += static_cast<double>(particles);
  if (mode_ == Mode::none || (step & 63) != 0) return;
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_).count();
  const double frac = static_cast<double>(step - first_) / static_cast<double>(total_ - first_ > 0 ? total_ - first_ : 1);
  const double el = elapsed();
  const double rate = el > 0 ? grain_steps_ / el : 0;
  const double eta = frac > 0 ? el * (1 - frac) / frac : -1;
  if (mode_ == Mode::bar) {
    if (since < 0.25) return;
    last_ = now;
    const int width = 24, filled = static_cast<int>(frac * width);
    std::fprintf(stderr, "\r%s [%s%s] %3.0f%% step %lld t=%.1f in flight %lld  %.3g grain-steps/s  ETA %s ",
                 tool_.c_str(), std::string(static_cast<std::size_t>(filled), '#').c_str(),
                 std::string(static_cast<std::size_t>(width - filled), '.').c_str(), 100 * frac,
                 static_cast<long long>(step), time, static_cast<long long>(in_flight), rate, clock(eta).c_str());
    drew_bar_ = true;
  } else {
    const int decile = static_cast<int>(frac * 10);
    if (decile <= last_decile_ && since < 60) return;
    last_decile_ = std::max(decile, last_decile_);
    last_ = now;
    std::fprintf(stderr, "%s: %3.0f%% step %lld t=%.2f in flight %lld, %.3g grain-steps/s, elapsed %s, ETA %s\n",
                 tool_.c_str(), 100 * frac, static_cast<long long>(step), time,
                 static_cast<long long>(in_flight), rate, clock(el).c_str(), clock(eta).c_str());
  }
  std::fflush(stderr);
}

void Progress::finish(std::int64_t step, double time, std::int64_t in_flight, const std::string& outcome) {
  if (mode_ == Mode::none) return;
  if (drew_bar_) std::fprintf(stderr, "\n");
  const double el = elapsed();
  std::fprintf(stderr, "%s: %s: %lld steps to t=%.4g in %s (%.3g grain-steps/s), %lld grains in flight\n",
               tool_.c_str(), outcome.c_str(), static_cast<long long>(step - first_), time,
               clock(el).c_str(), el > 0 ? grain_steps_ / el : 0.0, static_cast<long long>(in_flight));
}

}  // namespace gj::dem
