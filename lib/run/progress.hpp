#pragma once
// Progress of a long run on stderr: a bar when stderr is a terminal, plain log lines otherwise
// (make -j, pipes, CI), nothing with "none"; and a one-line summary at the end.
#include <chrono>
#include <cstdint>
#include <string>

namespace gj::dem {

class Progress {
 public:
  enum class Mode { bar, log, none };
  static Mode parse(const std::string& mode);  // auto|bar|log|none
  Progress(Mode mode, std::string tool, std::int64_t total_steps, std::int64_t first_step = 0);
  // Cheap to call every step: prints at most a few times a second (bar) or every 10 % / 60 s (log).
  void update(std::int64_t step, double time, std::int64_t in_flight, std::int64_t particles);
  void finish(std::int64_t step, double time, std::int64_t in_flight, const std::string& outcome);
  [[nodiscard]] double elapsed() const;
  [[nodiscard]] double grain_steps() const { return grain_steps_; }

 private:
  Mode mode_;
  std::string tool_;
  std::int64_t total_, first_;
  std::chrono::steady_clock::time_point start_, last_;
  double grain_steps_ = 0;
  int last_decile_ = -1;
  bool drew_bar_ = false;
};

}  // namespace gj::dem
