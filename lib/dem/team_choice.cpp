#include "dem/team_choice.hpp"

#include <algorithm>
#include <stdexcept>

namespace gj::dem {

TeamChoice::TeamChoice(bool adaptive, Settings settings)
    : adaptive_(adaptive), set_(settings), stretch_(settings.first_stretch), left_(settings.first_stretch * settings.block) {
  if (set_.block < 1 || set_.first_stretch < 1 || set_.after_change < 1 || set_.longest < set_.after_change)
    throw std::invalid_argument("TeamChoice: blocks and stretches must be at least 1, longest >= after_change");
}

void TeamChoice::record(double seconds) {
  if (!adaptive_) return;
  if (!team()) ++alone_;
  if (trial_) {
    // The trial's block against the stretch's last block, just before it (the scene changes
    // slowly: neighbouring blocks carry about the same work). A trial that can no longer win
    // ends at once, so that one costs at most a block's time, however slow the other choice.
    trial_sum_ += seconds;
    const bool lost = trial_sum_ >= (1 - set_.margin) * last_;
    if (--left_ > 0 && !lost) return;
    trial_ = false;
    if (!lost) {
      team_ = !team_;
      ++changes_;
      stretch_ = set_.after_change;
    } else {
      stretch_ = std::min(2 * stretch_, set_.longest);
    }
    left_ = stretch_ * set_.block;
    last_ = 0;
    return;
  }
  if (left_ <= set_.block) last_ += seconds;  // (the stretch's last block)
  if (--left_ > 0) return;
  trial_ = true;
  trial_sum_ = 0;
  left_ = set_.block;
}

}  // namespace gj::dem
