#pragma once
// Whether a step shares its work among the threads or runs on one, chosen by measuring both.
//
// Two threads beat one only while both have a core: with another program busy on one of the
// cores, the thread there runs in short turns, and each step waits for its part (a run on two
// threads then takes twice as long as on one: docs/PERFORMANCE.md, "A busy machine"). The
// results are bitwise the same either way, so the choice can follow the machine: the steps are
// timed in blocks: a run starts on one thread, and after each stretch on the current choice one
// block runs on the other;
// the faster is kept (a trial ends as soon as it has lost, so it costs a block's time at most).
// A stretch doubles while the choice holds (the other is then tried less
// and less often) and starts short again after a change, so a run follows a machine whose load
// comes and goes within a few stretches, and on a steady machine spends a few per cent of its
// blocks on the slower choice at most.
#include <cstdint>

namespace gj::dem {

class TeamChoice {
 public:
  struct Settings {
    std::int64_t block = 128;         // steps timed together (a few list builds and scheduler turns)
    std::int64_t first_stretch = 1;   // blocks on one thread before the first trial of the team
    std::int64_t after_change = 4;    // blocks of a stretch after the choice changed
    std::int64_t longest = 128;       // blocks of a stretch at most
    double margin = 0.02;             // the other choice must be this much faster to be taken
  };
  // adaptive = false: every step on the team (the choice never changes).
  explicit TeamChoice(bool adaptive = false) : TeamChoice(adaptive, Settings{}) {}
  TeamChoice(bool adaptive, Settings settings);

  // Whether the next step runs on the team.
  [[nodiscard]] bool team() const { return adaptive_ ? (trial_ ? !team_ : team_) : true; }
  // The wall time of that step, in seconds.
  void record(double seconds);

  [[nodiscard]] bool adaptive() const { return adaptive_; }
  [[nodiscard]] std::int64_t steps_alone() const { return alone_; }  // steps run on one thread
  [[nodiscard]] std::int64_t changes() const { return changes_; }    // times the choice changed

 private:
  bool adaptive_;
  Settings set_;
  bool team_ = false;   // the current choice (first one thread: a trial of the team, however
                        // slow, then costs a block's time at most, which a first block on it would not)
  bool trial_ = false;  // the block running now tries the other one
  std::int64_t stretch_;           // blocks of the current stretch
  std::int64_t left_;              // steps left in the stretch (or the trial)
  double last_ = 0, trial_sum_ = 0;  // seconds: the stretch's last block, and the trial so far
  std::int64_t alone_ = 0, changes_ = 0;
};

}  // namespace gj::dem
