#pragma once
// Neighbour search: a Verlet pair list with skin, built from a cell list (or by brute force, for
// tests). Particles are indexed grains first [0, n_grains), then wall particles. A pair (i, j)
// has i < j and is stored once; wall-wall pairs are never listed (wall particles interact
// through their links only). Simulation::step rebuilds the list when some awake particle has moved
// more than half the skin since the build (x_ref), so every pair closer than d is always listed.
//
// Layout (CSR): the partners of i are partner[start[i] .. start[i+1]), ascending. The reverse
// index lists, for each j, the pair slots k where j is the partner (ascending i), so forces can be
// gathered per particle in a fixed order: results do not depend on the number of threads.
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

namespace gj::dem {

struct PairList {
  std::vector<std::int32_t> start;    // [n + 1]
  std::vector<std::int32_t> partner;  // [pairs]
  std::vector<std::int32_t> rstart;   // [n + 1]
  std::vector<std::int32_t> rslot;    // [pairs]: pair slots, grouped by partner
  Eigen::Matrix3Xd x_ref;             // positions at the build of the listed particles (other
                                      // columns unspecified); 3 x n
  double cutoff = 0;                  // d + skin
  [[nodiscard]] std::size_t size() const { return partner.size(); }
  [[nodiscard]] Eigen::Index particles() const { return static_cast<Eigen::Index>(start.size()) - 1; }
};

// Pairs of the listed particles (`members`: indices ascending) with |x_i - x_j| < cutoff, not
// both wall particles. Rows of particles not in `members` are empty. `reuse` lends its storage
// to x_ref (a previous list's, to spare the allocation: only the members' columns are copied).
PairList build_cell_list(const Eigen::Matrix3Xd& x, const std::vector<std::int32_t>& members,
                         Eigen::Index n_grains, double cutoff, Eigen::Matrix3Xd reuse = {});
// A list of n particles whose rows hold the given pairs (i, j), i < j: start and partner by
// counting sort on i, each row in the pairs' order (pairs sorted by (i, j) give sorted rows, and
// pair m then sits in slot m). No reverse index (reverse_index of a finished list is the
// caller's), no x_ref.
PairList list_of_pairs(Eigen::Index n, std::span<const std::array<std::int32_t, 2>> pairs);
// The same for the particles whose `active` flag is set.
PairList build_cell_list(const Eigen::Matrix3Xd& x, const std::vector<char>& active,
                         Eigen::Index n_grains, double cutoff);
PairList build_brute_force(const Eigen::Matrix3Xd& x, const std::vector<char>& active,
                           Eigen::Index n_grains, double cutoff);

// The indices whose flag is set, ascending.
std::vector<std::int32_t> members_of(const std::vector<char>& flags);

}  // namespace gj::dem
