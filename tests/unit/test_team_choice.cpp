// TeamChoice (dem/team_choice.hpp): which of the team and one thread the steps run on, given
// the times they take. Here the times come from a model machine, so that each case knows which
// choice is faster at every step.
#include <catch2/catch.hpp>
#include <functional>

#include "dem/team_choice.hpp"

using gj::dem::TeamChoice;

namespace {
struct Outcome {
  double seconds = 0;       // the run's wall time
  double best = 0;          // had every step run on the faster choice
  std::int64_t alone = 0;   // steps on one thread
  std::int64_t wrong = 0;   // steps on the slower choice
};
// `steps` steps, step k taking cost(team, k) seconds.
Outcome run(TeamChoice& choice, std::int64_t steps, const std::function<double(bool, std::int64_t)>& cost) {
  Outcome o;
  for (std::int64_t k = 0; k < steps; ++k) {
    const bool team = choice.team();
    const double t = cost(team, k), other = cost(!team, k);
    o.seconds += t;
    o.best += std::min(t, other);
    o.alone += !team;
    o.wrong += t > other;
    choice.record(t);
  }
  return o;
}
}  // namespace

TEST_CASE("team choice: fixed runs every step on the team", "[team]") {
  TeamChoice fixed(false);
  const Outcome o = run(fixed, 100000, [](bool team, std::int64_t) { return team ? 2.0 : 1.0; });
  CHECK(o.alone == 0);
  CHECK(fixed.steps_alone() == 0);
  CHECK(fixed.changes() == 0);
}

TEST_CASE("team choice: a quiet machine keeps the team, trying one thread ever less often", "[team]") {
  // Two threads 1.5 times as fast as one (the standard scene on free cores), 125,000 steps.
  TeamChoice c(true);
  CHECK_FALSE(c.team());  // (a run starts on one thread)
  const Outcome o = run(c, 125000, [](bool team, std::int64_t) { return team ? 1.0 : 1.5; });
  CHECK(c.team());
  CHECK(c.changes() == 1);
  CHECK(o.alone == c.steps_alone());
  CHECK(o.alone > 0);                                  // it does try
  CHECK(static_cast<double>(o.alone) / 125000 < 0.03);  // but rarely
  CHECK(o.seconds < 1.015 * o.best);
}

TEST_CASE("team choice: a busy core sends the steps to one thread", "[team]") {
  // Another program on one of the two cores: the team takes twice as long as one thread.
  TeamChoice c(true);
  const Outcome o = run(c, 125000, [](bool team, std::int64_t) { return team ? 2.0 : 1.0; });
  CHECK_FALSE(c.team());
  CHECK(c.changes() == 0);
  CHECK(static_cast<double>(o.alone) / 125000 > 0.99);
  CHECK(o.seconds < 1.02 * o.best);  // at least 0.98 times as fast as one thread throughout
}

TEST_CASE("team choice: a trial costs a block's time at most, however slow the team", "[team]") {
  // The team's steps 50 times as slow as one thread's (its second thread seldom on a core).
  TeamChoice c(true);
  const Outcome o = run(c, 125000, [](bool team, std::int64_t) { return team ? 50.0 : 1.0; });
  CHECK(c.changes() == 0);
  const TeamChoice::Settings set;
  // trials after the first block and each stretch, 1 + 4 + 8 + .. blocks apart; each of them
  // costs at most a block's time and one step
  std::int64_t trials = 0;
  for (std::int64_t blocks = set.first_stretch, stretch = set.first_stretch; blocks * set.block < 125000;
       stretch = std::min(2 * stretch, set.longest), blocks += stretch)
    ++trials;
  CHECK(o.seconds - o.best <= static_cast<double>(trials) * (static_cast<double>(set.block) + 50.0));
  CHECK(o.seconds < 1.05 * o.best);
}

TEST_CASE("team choice: it follows a load that comes and goes", "[team]") {
  // Busy from step 40,000 to 120,000 of 200,000 (on the team from the first trial on).
  const auto busy = [](std::int64_t k) { return k >= 40000 && k < 120000; };
  const auto cost = [&](bool team, std::int64_t k) { return team ? (busy(k) ? 2.0 : 1.0) : 1.5; };
  TeamChoice c(true);
  std::int64_t first_alone = -1, back = -1;
  for (std::int64_t k = 0; k < 200000; ++k) {
    const bool team = c.team();
    // (a trial of one thread before the load does not count: the choice itself changes)
    if (busy(k) && c.changes() == 2 && first_alone < 0) first_alone = k;
    if (k >= 120000 && c.changes() == 3 && back < 0) back = k;
    c.record(cost(team, k));
  }
  REQUIRE(first_alone >= 0);
  REQUIRE(back >= 0);
  // Each change comes within one longest stretch (and its trial) of the change of load.
  const TeamChoice::Settings set;
  const std::int64_t reach = (set.longest + 1) * set.block;
  CHECK(first_alone - 40000 <= reach);
  CHECK(back - 120000 <= reach);
  CHECK(c.changes() == 3);
}

TEST_CASE("team choice: equal speeds and noise do not make it flip back and forth", "[team]") {
  // Each step's time varies by +-1 % at random around the same mean for both choices.
  std::uint64_t state = 12345;
  const auto noise = [&] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) / 9007199254740992.0;  // [0, 1)
  };
  TeamChoice c(true);
  run(c, 125000, [&](bool, std::int64_t) { return 1.0 + 0.02 * (noise() - 0.5); });
  CHECK(c.changes() <= 1);
}

TEST_CASE("team choice: settings that cannot work are refused", "[team]") {
  TeamChoice::Settings s;
  s.block = 0;
  CHECK_THROWS_AS(TeamChoice(true, s), std::invalid_argument);
  s = {};
  s.longest = s.after_change - 1;
  CHECK_THROWS_AS(TeamChoice(true, s), std::invalid_argument);
}
