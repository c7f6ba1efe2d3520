#pragma once
// The generic force loop (included by the engine_*.cpp instantiation files only).
//
// 1. Pairs: for each awake grain i and listed partner j (grain or wall particle) in contact, the
//    contact law gives the force on i (and the torque), stored per pair slot; i gets the sum of
//    its own pairs, j the opposite forces, each particle summing them in slot order. One thread
//    does it in one pass (pairs_serial), several in one pass each over a range of rows and a
//    gather for the particles whose pairs span two ranges (pairs_parallel), bitwise the same.
// 2. Wall: each link once, then per wall particle its tether and links in a fixed order.
#include <algorithm>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "dem/engine.hpp"
#include "dem/kernels.hpp"

namespace gj::dem {

// Two spheres touch when their overlap exceeds 1e-12 d: lattice neighbours at exactly d (the
// incoming crystal), whose distance is 1 within round-off, are not contacts.
inline constexpr double kTouch2 = 1.0 - 2e-12;

template <class Law>
class Engine final : public ForceEngine {
 public:
  Engine(Law law, Tether tether, Link link, Eigen::Vector3d gravity)
      : law_(law), tether_(tether), link_(link), gravity_(gravity) {}
  [[nodiscard]] int history_size() const override { return Law::history_size; }
  [[nodiscard]] bool needs_spin() const override { return Law::needs_spin; }

  void compute(System& s, double dt) override {
    const auto n_pairs = static_cast<Eigen::Index>(s.list.size());
    if (s.pair_force.cols() != n_pairs) s.pair_force.setZero(3, n_pairs);
    if constexpr (Law::needs_spin)
      if (s.pair_torque.cols() != n_pairs) s.pair_torque.setZero(3, n_pairs);
    if (static_cast<Eigen::Index>(s.touching.size()) != n_pairs) s.touching.assign(n_pairs, 0);
    int threads = 1;
#ifdef _OPENMP
    threads = omp_get_max_threads();
#endif
    if (threads > 1)
      pairs_parallel(s, dt, threads);
    else
      pairs_serial(s, dt);

    // Gravity acts on the grains only (the target is held by its tethers).
    if (gravity_.squaredNorm() > 0)
      for (std::size_t m = 0; m < s.moving_grains; ++m)
        if (s.active[s.moving[m]]) s.a.col(s.moving[m]) += gravity_;

    s.target_force.setZero();
    if (s.n_wall > 0) wall_forces(s);
  }

 private:
  // Plain pointers to the arrays of a System, taken once per pass. A store through the char
  // flags may alias anything, so the data pointers inside System and its vectors would be
  // reloaded after each one; local copies are not.
  struct View {
    const double* x;
    const double* v;
    const double* w;
    double* a;
    double* alpha;
    double* pair_force;
    double* pair_torque;
    double* history;
    char* touching;
    const char* active;
    const std::int32_t* start;
    const std::int32_t* partner;
    const std::int32_t* rstart;
    const std::int32_t* rslot;
    Eigen::Index n_grains;
    explicit View(System& s)
        : x(s.x.data()), v(s.v.data()), w(Law::needs_spin ? s.w.data() : nullptr), a(s.a.data()),
          alpha(Law::needs_spin ? s.alpha.data() : nullptr), pair_force(s.pair_force.data()),
          pair_torque(Law::needs_spin ? s.pair_torque.data() : nullptr), history(s.history.data()),
          touching(s.touching.data()), active(s.active.data()), start(s.list.start.data()),
          partner(s.list.partner.data()), rstart(s.list.rstart.data()), rslot(s.list.rslot.data()),
          n_grains(s.n_grains) {}
  };
  static Eigen::Map<const Vec3> col(const double* p, Eigen::Index i) { return Eigen::Map<const Vec3>(p + 3 * i); }
  static Eigen::Map<Vec3> col(double* p, Eigen::Index i) { return Eigen::Map<Vec3>(p + 3 * i); }

  // The contact between awake grain i and its listed partner j in slot k: false when apart (a
  // pair that was touching is then cleared once; the others cost no write). Otherwise stores
  // the pair's force (and torque) in its slot and returns them in c.
  [[gnu::always_inline]] bool contact(const View& s, Eigen::Index i, bool ai, const Vec3& x_i, std::int32_t k,
                                      std::int32_t j, double dt, ContactForce& c) const {
    constexpr int H = Law::history_size;
    const Vec3 r_ij = x_i - col(s.x, j);
    const double r2 = r_ij.squaredNorm();
    if (r2 >= kTouch2 || r2 == 0.0 || !ai || !s.active[j]) {
      if (s.touching[k]) {
        s.touching[k] = 0;
        col(s.pair_force, k).setZero();
        if constexpr (Law::needs_spin) col(s.pair_torque, k).setZero();
        if constexpr (H > 0) std::fill_n(s.history + static_cast<std::size_t>(k) * H, H, 0.0);
      }
      return false;
    }
    s.touching[k] = 1;
    const Vec3 v_ij = col(s.v, i) - col(s.v, j);
    Vec3 w_sum = Vec3::Zero();
    if constexpr (Law::needs_spin) w_sum = col(s.w, i) + (j < s.n_grains ? Vec3(col(s.w, j)) : Vec3::Zero());
    Vec3 spv = Vec3::Zero();
    double* spring = H ? s.history + static_cast<std::size_t>(k) * H : nullptr;
    if constexpr (H > 0) spv = Eigen::Map<Vec3>(spring);
    c = law_(r_ij, r2, v_ij, w_sum, &spv, dt);
    if constexpr (H > 0) Eigen::Map<Vec3>{spring} = spv;
    col(s.pair_force, k) = c.force;
    if constexpr (Law::needs_spin) col(s.pair_torque, k) = c.torque;
    return true;
  }

  // One thread: each pair's force goes straight to both particles (the partner gets it with the
  // opposite sign, its torque as it is). Rows are visited in ascending i and every partner j > i,
  // so each particle receives its reverse pairs in ascending slot order and before its own row:
  // a_p = (own sum + reverse sum) / m is bitwise what the parallel pass and gather give.
  // Precondition: a and alpha of every listed particle are zero. The integration step zeroes
  // each particle's storage for the next acceleration as it reads the last one (Simulation::
  // Integrate), so no separate pass over the awake particles is needed here.
  void pairs_serial(System& sys, double dt) const {
    const View s(sys);
    const Eigen::Index ng = s.n_grains;
    const std::int32_t* moving = sys.moving.data();
    const std::size_t n_moving = sys.moving.size(), n_moving_grains = sys.moving_grains;
    std::int64_t contacts = 0;
    double max_overlap = 0;
    ContactForce c;
    for (std::size_t m = 0; m < n_moving_grains; ++m) {
      const Eigen::Index i = moving[m];
      const bool ai = s.active[i];
      const Vec3 x_i = col(s.x, i);
      Vec3 f_i = Vec3::Zero(), t_i = Vec3::Zero();
      for (auto k = s.start[i]; k < s.start[i + 1]; ++k) {
        const auto j = s.partner[k];
        if (!contact(s, i, ai, x_i, k, j, dt, c)) continue;
        f_i += c.force;
        col(s.a, j) -= c.force;
        if constexpr (Law::needs_spin) {
          t_i += c.torque;
          if (j < ng) col(s.alpha, j) += c.torque;
        }
        ++contacts;
        max_overlap = std::max(max_overlap, c.overlap);
      }
      col(s.a, i) = (f_i + col(s.a, i)) / kMass;
      if constexpr (Law::needs_spin) col(s.alpha, i) = (t_i + col(s.alpha, i)) / kInertia;
    }
    for (auto m = n_moving_grains; m < n_moving; ++m)  // the wall: reverse pairs only
      col(s.a, moving[m]) = (Vec3::Zero() + col(s.a, moving[m])) / kMass;
    sys.contacts = contacts;
    sys.max_overlap = max_overlap;
    sys.gathered = 0;
  }

  // Several threads. Thread c of T owns the rows of a contiguous range c of the awake grains
  // (equal counts), visited in ascending order as with one thread:
  // 1. Pair pass: each pair's force on i (and torque) is stored in its slot and added to i's own
  //    sum. The opposite force goes straight to the partner j, as with one thread, when j is
  //    "direct": every pair in which j is the partner, and j's own row, lie in range c, so one
  //    thread adds them in slot order and j's row finishes it, a_j = (own + reverse) / m. Most
  //    grains are direct; the others (partners on both sides of a range boundary) and the wall
  //    keep their own sum in a.
  // 2. Gather, over those others only: each sums the pairs where it is the partner, with the
  //    opposite force, in slot order, and adds its own sum.
  // Either way the result is bitwise the one-thread result, and Newton's third law holds exactly.
  struct Split {
    std::int64_t version = -1;          // System::list_version it was made for
    int chunks = 0;
    std::vector<std::int64_t> rows;      // range c: entries rows[c] .. rows[c+1] of System::moving
    std::vector<char> direct;            // per particle (see above)
    std::vector<std::int32_t> gathered;  // the awake particles that are not direct
  };
  void update_split(const System& sys, int chunks) {
    Split& sp = split_;
    if (sp.version == sys.list_version && sp.chunks == chunks) return;
    sp.version = sys.list_version;
    sp.chunks = chunks;
    const auto& L = sys.list;
    const auto n_rows = static_cast<std::int64_t>(sys.moving_grains);
    sp.rows.resize(chunks + 1);
    std::vector<std::int32_t> first_slot(chunks + 1);  // rows ascend, so each range's slots are contiguous
    for (int c = 0; c <= chunks; ++c) {
      sp.rows[c] = n_rows * c / chunks;
      first_slot[c] = sp.rows[c] < n_rows ? L.start[sys.moving[sp.rows[c]]] : static_cast<std::int32_t>(L.size());
    }
    auto chunk_of_slot = [&](std::int32_t k) {
      int c = 0;
      while (k >= first_slot[c + 1]) ++c;
      return c;
    };
    sp.direct.assign(sys.size(), 0);
    sp.gathered.clear();
    for (int c = 0; c < chunks; ++c)
      for (auto m = sp.rows[c]; m < sp.rows[c + 1]; ++m) {
        const auto p = sys.moving[m];
        const auto r0 = L.rstart[p], r1 = L.rstart[p + 1];
        const bool direct = r0 == r1 || (chunk_of_slot(L.rslot[r0]) == c && chunk_of_slot(L.rslot[r1 - 1]) == c);
        sp.direct[p] = direct;
        if (!direct) sp.gathered.push_back(p);
      }
    for (auto m = sys.moving_grains; m < sys.moving.size(); ++m) sp.gathered.push_back(sys.moving[m]);  // the wall
  }

  void pairs_parallel(System& sys, double step_dt, int threads) {
    update_split(sys, threads);
    const View shared(sys);
    const Eigen::Index ng = sys.n_grains;
    const std::int32_t* moving = sys.moving.data();
    const char* direct_of = split_.direct.data();
    const std::int64_t* rows = split_.rows.data();
    const int chunks = split_.chunks;
    const std::int32_t* gathered = split_.gathered.data();
    const auto n_gathered = static_cast<std::int64_t>(split_.gathered.size());
    std::int64_t contacts = 0;
    double max_overlap = 0;
#pragma omp parallel reduction(+ : contacts) reduction(max : max_overlap)
    {
      // Private copies: a store through the char flags may alias anything shared.
      const View s = shared;
      const double dt = step_dt;
      const char* direct = direct_of;
      int team = 1, me = 0;
#ifdef _OPENMP
      team = omp_get_num_threads();
      me = omp_get_thread_num();
#endif
      ContactForce c;
      for (int ch = me; ch < chunks; ch += team)
        for (auto m = rows[ch]; m < rows[ch + 1]; ++m) {
          const Eigen::Index i = moving[m];
          const bool ai = s.active[i];
          const Vec3 x_i = col(s.x, i);
          Vec3 f_i = Vec3::Zero(), t_i = Vec3::Zero();  // the sum over i's own pairs, in slot order
          for (auto k = s.start[i]; k < s.start[i + 1]; ++k) {
            const auto j = s.partner[k];
            if (!contact(s, i, ai, x_i, k, j, dt, c)) continue;
            f_i += c.force;
            if (direct[j]) {  // (only grains are direct)
              col(s.a, j) -= c.force;
              if constexpr (Law::needs_spin) col(s.alpha, j) += c.torque;
            }
            if constexpr (Law::needs_spin) t_i += c.torque;
            ++contacts;
            max_overlap = std::max(max_overlap, c.overlap);
          }
          if (direct[i]) {  // every reverse pair has arrived
            col(s.a, i) = (f_i + col(s.a, i)) / kMass;
            if constexpr (Law::needs_spin) col(s.alpha, i) = (t_i + col(s.alpha, i)) / kInertia;
          } else {  // the own sum for now: the gather adds the reverse pairs and divides by m
            col(s.a, i) = f_i;
            if constexpr (Law::needs_spin) col(s.alpha, i) = t_i;
          }
        }
#pragma omp barrier
      // Every slot holds its force now. Slots apart hold zeros: summing them costs less than a
      // branch would.
#pragma omp for schedule(static) nowait
      for (std::int64_t g = 0; g < n_gathered; ++g) {
        const Eigen::Index p = gathered[g];
        const bool grain = p < ng;
        Vec3 f = Vec3::Zero(), t = Vec3::Zero();
        for (auto m = s.rstart[p]; m < s.rstart[p + 1]; ++m) {
          const auto k = s.rslot[m];
          f -= col(s.pair_force, k);
          if constexpr (Law::needs_spin) t += col(s.pair_torque, k);
        }
        col(s.a, p) = ((grain ? Vec3(col(s.a, p)) : Vec3::Zero()) + f) / kMass;
        if constexpr (Law::needs_spin)
          if (grain) col(s.alpha, p) = (Vec3(col(s.alpha, p)) + t) / kInertia;
      }
    }
    sys.contacts = contacts;
    sys.max_overlap = max_overlap;
    sys.gathered = n_gathered;
  }

  void wall_forces(System& s) {
    const Eigen::Index ng = s.n_grains, nw = s.n_wall;
    const auto& W = s.wall;
    for (Eigen::Index q = 0; q < nw; ++q) s.target_force += s.a.col(ng + q) * kMass;  // grains on the wall
    // Each link once, then each wall particle sums its tether and links in a fixed order.
    const auto n_links = static_cast<std::int64_t>(W.links.size());
    link_force_.resize(3, n_links);
#pragma omp parallel
    {
#pragma omp for schedule(static)
      for (std::int64_t k = 0; k < n_links; ++k) {
        const Eigen::Index a = ng + W.links[k][0], b = ng + W.links[k][1];
        link_force_.col(k) = link_(s.x.col(a) - s.x.col(b), s.v.col(a) - s.v.col(b), W.rest[k]);
      }
#pragma omp for schedule(static)
      for (Eigen::Index q = 0; q < nw; ++q) {
        const Eigen::Index p = ng + q;
        Vec3 f = tether_(s.x.col(p), W.anchor.col(q), s.v.col(p));
        for (auto m = W.lstart[q]; m < W.lstart[q + 1]; ++m) {
          const auto [k, sign] = W.lentries[m];
          f += sign * link_force_.col(k);
        }
        s.a.col(p) += f / kMass;
      }
    }
  }

  Eigen::Matrix3Xd link_force_;  // scratch: the force on links[k][0] of each link
  Split split_;                   // pairs_parallel's ranges, remade with the list
  Law law_;
  Tether tether_;
  Link link_;
  Eigen::Vector3d gravity_;
};

template <class Law>
std::unique_ptr<ForceEngine> make_engine_for(const Law& law, const DemParams::Resolved& p) {
  return std::make_unique<Engine<Law>>(law, Tether{p.kp, p.eta_p}, Link{p.kp, p.eta_p}, p.gravity);
}

}  // namespace gj::dem
