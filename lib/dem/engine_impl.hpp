#pragma once
// The generic force loop (included by the engine_*.cpp instantiation files only).
//
// 1. Pairs: for each awake grain i and listed partner j (grain or wall particle) in contact, the
//    contact law gives the force on i (and the torque), stored per pair slot; i gets the sum of
//    its own pairs, j the opposite forces, each particle summing them in slot order. The
//    distances are tested first, over all slots at once (list_near), and the slots within
//    contact distance listed for the law. One thread does it in one pass (pairs_serial),
//    several in one pass each over a range of rows and a gather for the particles whose pairs
//    span two ranges (pairs_parallel), bitwise the same.
// 2. Wall: each link once, then per wall particle its tether and links in a fixed order.
// With several threads, the step's integration can run in the same region, each thread
// integrating its own ranges first (step_and_compute).
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cstring>
#include <limits>
#include <span>
#include <thread>


#include "core/threads.hpp"
#include "dem/balance.hpp"
#include "dem/engine.hpp"
#include "dem/kernels.hpp"

namespace gj::dem {

template <class Law>
class Engine final : public ForceEngine {
 public:
  Engine(Law law, Tether tether, Link link, Eigen::Vector3d gravity)
      : law_(law), tether_(tether), link_(link), gravity_(gravity) {}
  [[nodiscard]] int history_size() const override { return Law::history_size; }
  [[nodiscard]] bool needs_spin() const override { return Law::needs_spin; }

  void compute(System& s, double dt) override {
    prepare(s);
    const int threads = max_threads();
    if (threads > 1) {
      pairs_parallel(s, dt, threads, nullptr);
    } else {
      pairs_serial(s, dt);
      wall_serial(s);
    }
    add_gravity(s);
  }

  void step_and_compute(System& s, double dt, StepWork& work) override {
    prepare(s);
    pairs_parallel(s, dt, max_threads(), &work);
    add_gravity(s);
  }

  void integrate(System& s, StepWork& work) override {
    const int threads = max_threads();
    const auto n_rows = static_cast<std::int64_t>(s.moving_grains), n_moving = static_cast<std::int64_t>(s.moving.size());
    if (threads == 1) {
      work.integrate(0, n_moving, 0);
      work.dormant(0, 1);
      return;
    }
    const bool current = split_.version == s.list_version && split_.chunks == threads;
    if (!current) equal_cuts_ = equal_rows(n_rows, threads);
    const std::int64_t* cuts = current ? split_.rows.data() : equal_cuts_.data();
    Busy* busy = current ? split_.busy.data() : nullptr;
    using Clock = std::chrono::steady_clock;
#pragma omp parallel
    {
      const auto [team, me] = this_team();
      for (int ch = me; ch < threads; ch += team) {
        const auto t0 = Clock::now();
        work.integrate(cuts[ch], cuts[ch + 1], me);
        if (ch == 0) work.integrate(n_rows, n_moving, me);  // the wall
        if (busy) busy[ch].seconds += std::chrono::duration<double>(Clock::now() - t0).count();
      }
      work.dormant(me, team);
    }
  }

 private:
  void prepare(System& s) {
    const auto n_pairs = static_cast<Eigen::Index>(s.list.size());
    if (s.pair_force.cols() != n_pairs) s.pair_force.setZero(3, n_pairs);
    if constexpr (Law::needs_spin)
      if (s.pair_torque.cols() != n_pairs) s.pair_torque.setZero(3, n_pairs);
    if (static_cast<Eigen::Index>(s.touching.size()) != n_pairs) s.touching.assign(n_pairs, 0);
    link_force_.resize(3, static_cast<Eigen::Index>(s.wall.links.size()));
    wall_hit_.resize(3, s.n_wall);
  }
  // Gravity acts on the grains only (the target is held by its tethers).
  void add_gravity(System& s) const {
    if (gravity_.squaredNorm() > 0)
      for (std::size_t m = 0; m < s.moving_grains; ++m)
        if (s.active[s.moving[m]]) s.a.col(s.moving[m]) += gravity_;
  }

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
  // The pair loop's 3-vectors (vec4.hpp): column i of a 3 x n array, and a store into one.
  using V = PairVec;
  static V get(const double* p, Eigen::Index i) { return load3<V>(p + 3 * i); }
  static void put(double* p, Eigen::Index i, const V& v) { store3(p + 3 * i, v); }

  // Slots are visited in two passes. list_near() tests the distance of every slot in [k0, k1)
  // (row_of: each slot's row, grain i), without a branch: the slots within contact distance are
  // written to `listed` (in slot order; it needs room for k1 - k0 entries, each slot's written
  // at or before its own place), the others' flags cleared (a pair that was touching then has its flag cleared; its other slot
  // state is left as it is, no longer meaningful, System). A listed slot keeps its flag, which
  // contact() reads. Returns how many were listed. (No branch on the test, which few slots pass,
  // at random: a branch would be mispredicted often, docs/PERFORMANCE.md "The pair list"; on
  // AVX2 four slots are tested at once.) The distance is that of contact(): r2 = dot(r_ij, r_ij),
  // r_ij = x_i - x_j.
  static std::int32_t list_near(const View& s, const std::int32_t* row_of, std::int32_t k0, std::int32_t k1,
                                std::int32_t* listed) {
    std::int32_t n_near = 0;
    std::int32_t k = k0;
#if defined(__AVX2__)
    // per mask of four lanes: the byte shuffle that packs the kept 32-bit lanes first, and the
    // bytes of the kept lanes
    alignas(16) static constexpr std::array<std::array<std::int8_t, 16>, 16> pack = [] {
      std::array<std::array<std::int8_t, 16>, 16> t{};
      for (int mask = 0; mask < 16; ++mask) {
        int o = 0;
        for (int l = 0; l < 4; ++l)
          if (mask >> l & 1) {
            for (int b = 0; b < 4; ++b) t[mask][4 * o + b] = static_cast<std::int8_t>(4 * l + b);
            ++o;
          }
        for (; o < 4; ++o)
          for (int b = 0; b < 4; ++b) t[mask][4 * o + b] = -1;
      }
      return t;
    }();
    static constexpr std::array<std::uint32_t, 16> keep = [] {
      std::array<std::uint32_t, 16> t{};
      for (int mask = 0; mask < 16; ++mask)
        for (int l = 0; l < 4; ++l)
          if (mask >> l & 1) t[mask] |= 0xffu << (8 * l);
      return t;
    }();
    const double* x = s.x;
    const __m256d touch2 = _mm256_set1_pd(Law::range2), zero = _mm256_setzero_pd();
    __m128i kv = _mm_add_epi32(_mm_set1_epi32(k0), _mm_setr_epi32(0, 1, 2, 3));
    const __m128i four = _mm_set1_epi32(4);
    for (; k + 4 <= k1; k += 4, kv = _mm_add_epi32(kv, four)) {
      // r_ij of the four slots squared lane by lane, then turned into x^2, y^2, z^2 of the four
      const auto sq = [&](std::int32_t kk) {
        const __m256d r = _mm256_sub_pd(load3<V4>(x + 3 * static_cast<std::int64_t>(row_of[kk])).v,
                                        load3<V4>(x + 3 * static_cast<std::int64_t>(s.partner[kk])).v);
        return _mm256_mul_pd(r, r);
      };
      const __m256d s0 = sq(k), s1 = sq(k + 1), s2 = sq(k + 2), s3 = sq(k + 3);
      const __m256d t0 = _mm256_unpacklo_pd(s0, s1), t1 = _mm256_unpackhi_pd(s0, s1);
      const __m256d t2 = _mm256_unpacklo_pd(s2, s3), t3 = _mm256_unpackhi_pd(s2, s3);
      const __m256d xx = _mm256_permute2f128_pd(t0, t2, 0x20), yy = _mm256_permute2f128_pd(t1, t3, 0x20),
                    zz = _mm256_permute2f128_pd(t0, t2, 0x31);
      const __m256d q = _mm256_add_pd(_mm256_add_pd(xx, yy), zz);  // as dot(): (x^2 + y^2) + z^2
      // within: !(q >= range2) && q != 0 (NaN goes on to contact(), as it always did)
      const int in = _mm256_movemask_pd(
          _mm256_andnot_pd(_mm256_cmp_pd(q, touch2, _CMP_GE_OQ), _mm256_cmp_pd(q, zero, _CMP_NEQ_UQ)));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(listed + n_near),
                       _mm_shuffle_epi8(kv, _mm_load_si128(reinterpret_cast<const __m128i*>(pack[in].data()))));
      n_near += __builtin_popcount(static_cast<unsigned>(in));
      std::uint32_t t;
      std::memcpy(&t, s.touching + k, 4);
      t &= keep[in];
      std::memcpy(s.touching + k, &t, 4);
    }
#endif
    for (; k < k1; ++k) {
      const V r = get(s.x, row_of[k]) - get(s.x, s.partner[k]);
      const double q = dot(r, r);
      const bool in = !(q >= Law::range2) && q != 0.0;
      listed[n_near] = k;
      n_near += in;
      s.touching[k] = static_cast<char>(s.touching[k] & -static_cast<int>(in));
    }
    return n_near;
  }
  // Then the contact between awake grain i and its listed partner j in slot k, within contact
  // distance (list_near()): false when apart all the same (either of them inactive). Otherwise stores
  // the pair's force (and torque) and spring in its slot and returns them in c; a pair that was
  // apart starts from a zero spring.
  [[gnu::always_inline]] bool contact(const View& s, Eigen::Index i, bool ai, const V& r_ij, double r2,
                                      std::int32_t k, std::int32_t j, double dt, ContactForce<V>& c) const {
    constexpr int H = Law::history_size;
    if (!ai || !s.active[j]) {
      s.touching[k] = 0;
      return false;
    }
    const bool was_touching = s.touching[k];
    s.touching[k] = 1;
    const V v_ij = get(s.v, i) - get(s.v, j);
    V w_sum = zero_vector<V>();
    if constexpr (Law::needs_spin) w_sum = get(s.w, i) + (j < s.n_grains ? get(s.w, j) : zero_vector<V>());
    V spv = zero_vector<V>();
    double* spring = H ? s.history + static_cast<std::size_t>(k) * H : nullptr;
    if constexpr (H > 0)
      if (was_touching) spv = load3<V>(spring);
    c = law_(r_ij, r2, v_ij, w_sum, &spv, dt);
    if constexpr (H > 0) store3(spring, spv);
    put(s.pair_force, k, c.force);
    if constexpr (Law::needs_spin) put(s.pair_torque, k, c.torque);
    return true;
  }

  // One thread: each pair's force goes straight to both particles (the partner gets it with the
  // opposite sign, its torque as it is). Rows are visited in ascending i and every partner j > i,
  // so each particle receives its reverse pairs in ascending slot order and before its own row:
  // a_p = (own sum + reverse sum) / m is bitwise what the parallel pass and gather give.
  // Precondition: a and alpha of every listed particle are zero. The integration step zeroes
  // each particle's storage for the next acceleration as it reads the last one (Simulation::
  // Integrate), so no separate pass over the awake particles is needed here.
  //
  // The slots within contact distance (list_near over all of them) are visited in one loop over
  // all rows, each slot's row read from row_of_ (rows are short, and a loop per row pays a
  // mispredicted exit for each): i's own sum is kept in own_ (its storage zero between
  // passes) and finished after the loop, a_i = (own + reverse) / m in the same order of
  // additions as a loop per row.
  void pairs_serial(System& sys, double dt) {
    update_rows(sys);
    if (own_f_.cols() != sys.n_grains) {  // (zero between passes)
      own_f_.setZero(3, sys.n_grains);
      if constexpr (Law::needs_spin) own_t_.setZero(3, sys.n_grains);
    }
    const View s(sys);
    const Eigen::Index ng = s.n_grains;
    const std::int32_t* moving = sys.moving.data();
    const std::int32_t* row_of = row_of_.data();
    double* own_f = own_f_.data();
    double* own_t = Law::needs_spin ? own_t_.data() : nullptr;
    const std::size_t n_moving = sys.moving.size(), n_moving_grains = sys.moving_grains;
    const auto n_slots = static_cast<std::int32_t>(sys.list.size());
    std::int64_t contacts = 0;
    double max_overlap = 0;
    ContactForce<V> c;
    near_.resize(static_cast<std::size_t>(n_slots));
    std::int32_t* const listed = near_.data();
    const std::int32_t n_near = list_near(s, row_of, 0, n_slots, listed);
    for (std::int32_t h = 0; h < n_near; ++h) {
      const std::int32_t k = listed[h], i = row_of[k], j = s.partner[k];
      const V r_ij = get(s.x, i) - get(s.x, j);
      if (!contact(s, i, s.active[i], r_ij, dot(r_ij, r_ij), k, j, dt, c)) continue;
      put(own_f, i, get(own_f, i) + c.force);
      put(s.a, j, get(s.a, j) - c.force);
      if constexpr (Law::needs_spin) {
        put(own_t, i, get(own_t, i) + c.torque);
        if (j < ng) put(s.alpha, j, get(s.alpha, j) + c.torque);
      }
      ++contacts;
      max_overlap = std::max(max_overlap, c.overlap);
    }
    for (std::size_t m = 0; m < n_moving_grains; ++m) {
      const Eigen::Index i = moving[m];
      put(s.a, i, (get(own_f, i) + get(s.a, i)) / kMass);
      put(own_f, i, zero_vector<V>());
      if constexpr (Law::needs_spin) {
        put(s.alpha, i, (get(own_t, i) + get(s.alpha, i)) / kInertia);
        put(own_t, i, zero_vector<V>());
      }
    }
    for (auto m = n_moving_grains; m < n_moving; ++m)  // the wall: reverse pairs only
      col(s.a, moving[m]) = (Vec3::Zero() + col(s.a, moving[m])) / kMass;
    sys.contacts = contacts;
    sys.max_overlap = max_overlap;
    sys.gathered = 0;
  }
  // row_of_ for the current list.
  void update_rows(const System& sys) {
    if (rows_version_ == sys.list_version) return;
    rows_version_ = sys.list_version;
    row_of_.resize(sys.list.size());
    const auto n_rows = static_cast<std::int64_t>(sys.moving_grains);
#pragma omp parallel for schedule(static)
    for (std::int64_t m = 0; m < n_rows; ++m) {
      const auto i = sys.moving[m];
      std::fill(row_of_.begin() + sys.list.start[i], row_of_.begin() + sys.list.start[i + 1], i);
    }
  }

  // Several threads. Thread c of T owns the rows of a contiguous range c of the awake grains,
  // visited in ascending order as with one thread:
  // 1. Pair pass: each pair's force on i (and torque) is stored in its slot and added to i's own
  //    sum. The opposite force goes straight to the partner j, as with one thread, when j is
  //    "direct": every pair in which j is the partner, and j's own row, lie in range c, so one
  //    thread adds them in slot order and j's row finishes it, a_j = (own + reverse) / m. Most
  //    grains are direct; the others (partners on both sides of a range boundary) and the wall
  //    keep their own sum in a.
  // 2. Gather, over those others only, each range's as soon as the pair passes it reads are done:
  //    each sums the pairs where it is the partner, with the opposite force, in slot order, and
  //    adds its own sum; a wall particle then its tether and links (computed by the first
  //    thread done with its pair passes, on the wall's new state), as wall_serial does.
  // Either way the result is bitwise the one-thread result, and Newton's third law holds exactly,
  // wherever the ranges are cut. They are cut anew with each pair list, for equal time: each
  // range's work is timed (the links, done by whichever thread is free first, are not counted),
  // and the next cuts are placed by those times (dem/balance.hpp).
  //
  // With a StepWork (step_and_compute), each thread first integrates the particles of its own
  // ranges (range 0 the wall first), in ascending order, telling how far it has come, and goes
  // on to its rows. A row needs the new state of its partners only, all of them later grains
  // or wall particles: before its distances are tested, a range waits only for the particles
  // of other ranges that its rows reach (Split::waits), the first grains above the cut, which
  // their thread integrates first, and the wall.
  // Seconds spent on a range, in a cache line of its own: each thread adds to its ranges' times
  // several times a step, and a line shared by both would move between the cores each time.
  struct alignas(64) Busy {
    double seconds = 0;
  };
  struct Wait {
    int range;          // the range whose integration it waits for (chunks: the wall)
    std::int64_t need;  // how many of its entries must be integrated (the wall: 1, all)
  };
  struct Split {
    std::int64_t version = -1;          // System::list_version it was made for
    int chunks = 0;
    std::vector<std::int64_t> rows;      // range c: entries rows[c] .. rows[c+1] of System::moving
    std::vector<std::int32_t> first;     // range c: the grains with indices in [first[c], first[c+1])
    std::vector<Busy> busy;              // time spent on each range since the split
    std::vector<std::vector<Wait>> waits;  // per range: the most it needs of each other one
    std::vector<std::int64_t> first_need;  // per range: the most the others need of it
    std::vector<std::int32_t> slots;       // range c: slots slots[c] .. slots[c+1] (its rows')
    std::vector<char> direct;            // per particle (see above)
    // Per range, the awake particles that are not direct and are gathered by its thread: its own
    // grains, and the wall particles whose last pair is in its rows (so that the ranges before,
    // which it reads too, are usually done by then; a wall particle with no pairs goes to the
    // ranges in turn).
    std::vector<std::vector<std::int32_t>> gathered;
    // Per range, the other ranges whose pair passes its gather reads (the slots of its gathered
    // particles' reverse pairs): it waits for those only, not for every range.
    std::vector<std::vector<int>> gather_waits;
    std::int64_t n_gathered = 0;
  };
  void update_split(const System& sys, int chunks) {
    Split& sp = split_;
    if (sp.version == sys.list_version && sp.chunks == chunks) return;
    const auto& L = sys.list;
    const auto n_rows = static_cast<std::int64_t>(sys.moving_grains);
    const Eigen::Index ng = sys.n_grains;
    const std::span<const std::int32_t> grains(sys.moving.data(), sys.moving_grains);
    if (sp.chunks == chunks && sp.version >= 0) {
      std::vector<double> density(chunks);
      for (int c = 0; c < chunks; ++c)
        density[c] = sp.busy[c].seconds / static_cast<double>(std::max<std::int64_t>(sp.rows[c + 1] - sp.rows[c], 1));
      sp.rows = balance_rows(grains, sp.first, density, std::max<std::int64_t>(64, n_rows / (8 * chunks)));
    } else {
      sp.rows = equal_rows(n_rows, chunks);
    }
    sp.version = sys.list_version;
    sp.chunks = chunks;
    sp.first.resize(chunks + 1);
    for (int c = 0; c <= chunks; ++c)
      sp.first[c] = c == 0 ? 0 : sp.rows[c] < n_rows ? grains[sp.rows[c]] : static_cast<std::int32_t>(ng);
    sp.busy.assign(chunks, Busy{});
    std::vector<std::int32_t>& first_slot = sp.slots;  // rows ascend, so each range's slots are contiguous
    first_slot.resize(chunks + 1);
    for (int c = 0; c <= chunks; ++c)
      first_slot[c] = sp.rows[c] < n_rows ? L.start[sys.moving[sp.rows[c]]] : static_cast<std::int32_t>(L.size());
    auto chunk_of_slot = [&](std::int32_t k) {
      int c = 0;
      while (k >= first_slot[c + 1]) ++c;
      return c;
    };
    auto range_of_grain = [&](std::int32_t j) {
      int c = 0;
      while (c + 1 < chunks && j >= sp.first[c + 1]) ++c;
      return c;
    };
    sp.direct.assign(sys.size(), 0);
    sp.gathered.assign(chunks, {});
    sp.waits.assign(chunks, {});
    // (the ranges in parallel: each writes its own rows' flags, gathered and waits only)
#pragma omp parallel for schedule(static)
    for (int c = 0; c < chunks; ++c) {
      std::vector<std::int64_t> needed(chunks + 1, 0);  // per range, and the wall: entries waited for
      auto wait_for = [&](int r, std::int64_t need) {
        if (r != c) needed[r] = std::max(needed[r], need);
      };
      for (auto m = sp.rows[c]; m < sp.rows[c + 1]; ++m) {
        const auto p = sys.moving[m];
        const auto r0 = L.rstart[p], r1 = L.rstart[p + 1];
        const bool direct = r0 == r1 || (chunk_of_slot(L.rslot[r0]) == c && chunk_of_slot(L.rslot[r1 - 1]) == c);
        sp.direct[p] = direct;
        if (!direct) sp.gathered[c].push_back(p);
        // The ranges this row reaches: partners ascend, grains first, then wall particles.
        const auto k0 = L.start[p], k1 = L.start[p + 1];
        if (k0 == k1) continue;
        const auto* wall_from = std::lower_bound(L.partner.data() + k0, L.partner.data() + k1, static_cast<std::int32_t>(ng));
        if (wall_from != L.partner.data() + k1) wait_for(chunks, 1);
        if (wall_from == L.partner.data() + k0) continue;
        // The ranges up to that of the last grain partner; of that one, the entries up to it.
        const auto last = wall_from[-1];
        const int r_last = range_of_grain(last);
        if (r_last == c) continue;
        for (int r = c + 1; r < r_last; ++r) wait_for(r, sp.rows[r + 1] - sp.rows[r]);
        const auto at = std::lower_bound(grains.begin(), grains.end(), last) - grains.begin();
        wait_for(r_last, at + 1 - sp.rows[r_last]);
      }
      for (int r = 0; r <= chunks; ++r)
        if (needed[r] > 0) sp.waits[c].push_back({r, needed[r]});
    }
    for (auto m = sys.moving_grains; m < sys.moving.size(); ++m) {  // the wall (after the grains)
      const auto p = sys.moving[m];
      const int c = L.rstart[p] < L.rstart[p + 1] ? chunk_of_slot(L.rslot[L.rstart[p + 1] - 1])
                                                  : static_cast<int>((m - sys.moving_grains) % chunks);
      sp.gathered[c].push_back(p);
    }
    sp.gather_waits.assign(chunks, {});
    std::vector<char> reads(chunks);
    for (int c = 0; c < chunks; ++c) {
      std::fill(reads.begin(), reads.end(), 0);
      for (const auto p : sp.gathered[c])
        for (auto r = L.rstart[p]; r < L.rstart[p + 1]; ++r) reads[chunk_of_slot(L.rslot[r])] = 1;
      for (int r = 0; r < chunks; ++r)
        if (reads[r] && r != c) sp.gather_waits[c].push_back(r);
    }
    sp.first_need.assign(chunks + 1, 0);
    for (const auto& w : sp.waits)
      for (const auto& [r, need] : w) sp.first_need[r] = std::max(sp.first_need[r], need);
    sp.n_gathered = 0;
    for (const auto& g : sp.gathered) sp.n_gathered += static_cast<std::int64_t>(g.size());
    if (static_cast<int>(ready_.size()) < chunks + 1) ready_ = std::vector<Flag>(chunks + 1);
    if (static_cast<int>(paired_.size()) < chunks) paired_ = std::vector<Flag>(chunks);
  }

  // How far the integration of a range (or the wall) has come in this step_and_compute call:
  // (call number << 32) | entries done. It only grows, from call to call and within one. (The
  // same for a range's pair pass, paired_, and the links, linked_: (pairs_parallel call << 32) | 1
  // once done; links_taken_ holds the call number itself.)
  struct alignas(64) Flag {
    std::atomic<std::int64_t> done{0};
  };
  static void report(Flag& f, std::int64_t pass, std::int64_t entries) {
    f.done.store((pass << 32) | entries, std::memory_order_release);
  }
  // A wait spins, and after kSpins turns also yields its core at each turn: the thread waited
  // for may then be off its core (more threads than cores, or another program running), and a
  // wait that only spun would hold the core it needs (docs/PERFORMANCE.md, "The thread split").
  // The waits of a run on free cores end well before that.
  static constexpr int kSpins = 1 << 14;
  static void await(const Flag& f, std::int64_t pass, std::int64_t need) {
    for (int turn = 0; f.done.load(std::memory_order_acquire) < ((pass << 32) | need);) {
      if (turn == kSpins) {
        std::this_thread::yield();
        continue;
      }
      ++turn;
#if defined(__x86_64__) || defined(__i386__)
      __builtin_ia32_pause();
#endif
    }
  }

  void pairs_parallel(System& sys, double step_dt, int threads, StepWork* work) {
    update_split(sys, threads);
    update_rows(sys);
    const View shared(sys);
    const Eigen::Index ng = sys.n_grains;
    const std::int32_t* moving = sys.moving.data();
    const auto n_rows = static_cast<std::int64_t>(sys.moving_grains), n_moving = static_cast<std::int64_t>(sys.moving.size());
    const char* direct_of = split_.direct.data();
    const std::int64_t* rows = split_.rows.data();
    const int chunks = split_.chunks;
    Busy* busy = split_.busy.data();
    const std::vector<Wait>* waits = split_.waits.data();
    const std::int64_t* first_need = split_.first_need.data();
    const std::int32_t* slots = split_.slots.data();
    const std::int32_t* row_of = row_of_.data();
    near_.resize(sys.list.size() + static_cast<std::size_t>(chunks));  // (each range's list 1 longer)
    std::int32_t* near = near_.data();
    const std::vector<std::int32_t>* gathered = split_.gathered.data();
    const auto n_links = static_cast<std::int64_t>(sys.wall.links.size());
    Flag* ready = ready_.data();
    Flag* paired = paired_.data();
    Flag& linked = linked_;
    Flag& links_taken = links_taken_;
    const std::vector<int>* gather_waits = split_.gather_waits.data();
    const std::int64_t pass = work ? ++passes_ : 0, call = ++calls_;
    std::int64_t contacts = 0;
    double max_overlap = 0;
    using Clock = std::chrono::steady_clock;
#pragma omp parallel reduction(+ : contacts) reduction(max : max_overlap)
    {
      // Private copies: a store through the char flags may alias anything shared.
      const View s = shared;
      const double dt = step_dt;
      const char* direct = direct_of;
      const auto [team, me] = this_team();
      if (work) {
        for (int ch = me; ch < chunks; ch += team) {
          const auto t0 = Clock::now();
          if (ch == 0) {
            work->integrate(n_rows, n_moving, me);
            report(ready[chunks], pass, 1);
          }
          report(ready[ch], pass, 0);
          // In two pieces: first what the other ranges wait for, then the rest. (Each piece
          // costs a search of the runs and splits one, so two pieces beat blocks:
          // docs/PERFORMANCE.md, "The thread split".)
          const auto m_first = std::min(rows[ch] + first_need[ch], rows[ch + 1]);
          if (m_first > rows[ch]) {
            work->integrate(rows[ch], m_first, me);
            report(ready[ch], pass, m_first - rows[ch]);
          }
          if (rows[ch + 1] > m_first) {
            work->integrate(m_first, rows[ch + 1], me);
            report(ready[ch], pass, rows[ch + 1] - rows[ch]);
          }
          busy[ch].seconds += std::chrono::duration<double>(Clock::now() - t0).count();
        }
      }
      ContactForce<V> c;
      for (int ch = me; ch < chunks; ch += team) {
        // The partners' new state first (Split::waits), then the distances of the range's slots
        // (list_near), then each row's listed slots in slot order. (The busy times leave the
        // waits out: they measure a range's work, which the next cuts share out.)
        if (work)
          for (const Wait& w : waits[ch]) await(ready[w.range], pass, w.need);
        const auto t0 = Clock::now();
        std::int32_t* const listed = near + slots[ch] + ch;
        const std::int32_t n_near = list_near(s, row_of, slots[ch], slots[ch + 1], listed);
        listed[n_near] = std::numeric_limits<std::int32_t>::max();  // (a sentinel past the last)
        const std::int32_t* h = listed;
        for (auto m = rows[ch]; m < rows[ch + 1]; ++m) {
          const Eigen::Index i = moving[m];
          const bool ai = s.active[i];
          const V x_i = get(s.x, i);
          V f_i = zero_vector<V>(), t_i = zero_vector<V>();  // the sum over i's own pairs, in slot order
          for (const auto k1 = s.start[i + 1]; *h < k1; ++h) {
            const std::int32_t k = *h, j = s.partner[k];
            const V r_ij = x_i - get(s.x, j);
            if (!contact(s, i, ai, r_ij, dot(r_ij, r_ij), k, j, dt, c)) continue;
            f_i += c.force;
            if (direct[j]) {  // (only grains are direct)
              put(s.a, j, get(s.a, j) - c.force);
              if constexpr (Law::needs_spin) put(s.alpha, j, get(s.alpha, j) + c.torque);
            }
            if constexpr (Law::needs_spin) t_i += c.torque;
            ++contacts;
            max_overlap = std::max(max_overlap, c.overlap);
          }
          if (direct[i]) {  // every reverse pair has arrived
            put(s.a, i, (f_i + get(s.a, i)) / kMass);
            if constexpr (Law::needs_spin) put(s.alpha, i, (t_i + get(s.alpha, i)) / kInertia);
          } else {  // the own sum for now: the gather adds the reverse pairs and divides by m
            put(s.a, i, f_i);
            if constexpr (Law::needs_spin) put(s.alpha, i, t_i);
          }
        }
        report(paired[ch], call, 1);
        busy[ch].seconds += std::chrono::duration<double>(Clock::now() - t0).count();
      }
      if (work) work->dormant(me, team);
      // The links, on the wall's new state, by the first thread done with its pair passes: the
      // other one is then still in its pass, which a gather may need. (Done before the thread's
      // pass by range 0's thread, which integrates the wall, the links would make the other
      // thread's gather wait for range 0's pass: docs/PERFORMANCE.md, "The thread split".) The
      // first to take them in this call finds a number from an earlier call there.
      if (links_taken.done.exchange(call, std::memory_order_relaxed) < call) {
        if (work) await(ready[chunks], pass, 1);
        for (std::int64_t k = 0; k < n_links; ++k) link_force(sys, k);
        report(linked, call, 1);
      }
      // The gather, no barrier before it: each range waits for the pair passes it reads
      // (Split::gather_waits), which every thread runs before any gather of its own. A barrier
      // would make each thread wait for the slower one twice a step, before and after the gather
      // (docs/PERFORMANCE.md, "The thread split"). Every
      // touching slot of those passes holds its force then (the others hold nothing meaningful:
      // skipped, which is bitwise the same as adding the zeros they stand for).
      for (int ch = me; ch < chunks; ch += team) {
        // (a range that gathers wall particles, which come last, needs the links, done after the
        // wall's integration, which zeroes the storage written here)
        if (!gathered[ch].empty() && gathered[ch].back() >= ng) await(linked, call, 1);
        for (const int r : gather_waits[ch]) await(paired[r], call, 1);
        const auto t0 = Clock::now();
        for (const Eigen::Index p : gathered[ch]) {
          const bool grain = p < ng;
          Vec3 f = Vec3::Zero(), t = Vec3::Zero();
          for (auto m = s.rstart[p]; m < s.rstart[p + 1]; ++m) {
            const auto k = s.rslot[m];
            if (!s.touching[k]) continue;
            f -= col(s.pair_force, k);
            if constexpr (Law::needs_spin) t += col(s.pair_torque, k);
          }
          col(s.a, p) = ((grain ? Vec3(col(s.a, p)) : Vec3::Zero()) + f) / kMass;
          if constexpr (Law::needs_spin)
            if (grain) col(s.alpha, p) = (Vec3(col(s.alpha, p)) + t) / kInertia;
          if (!grain) {  // the grains' push, then the tether and links
            wall_hit_.col(p - ng) = col(s.a, p) * kMass;
            put(s.a, p, get(s.a, p) + wall_force(sys, p - ng) / kMass);
          }
        }
        busy[ch].seconds += std::chrono::duration<double>(Clock::now() - t0).count();
      }
    }
    sys.target_force.setZero();
    for (Eigen::Index q = 0; q < sys.n_wall; ++q) sys.target_force += wall_hit_.col(q);
    sys.contacts = contacts;
    sys.max_overlap = max_overlap;
    sys.gathered = split_.n_gathered;
  }

  // The wall on one thread: the grains' push on it (target_force), each link once, then per wall
  // particle its tether and links in a fixed order.
  void wall_serial(System& s) {
    const Eigen::Index ng = s.n_grains;
    s.target_force.setZero();
    for (Eigen::Index q = 0; q < s.n_wall; ++q) s.target_force += s.a.col(ng + q) * kMass;
    const auto n_links = static_cast<std::int64_t>(s.wall.links.size());
    for (std::int64_t k = 0; k < n_links; ++k) link_force(s, k);
    double* a = s.a.data();
    for (Eigen::Index q = 0; q < s.n_wall; ++q) put(a, ng + q, get(a, ng + q) + wall_force(s, q) / kMass);
  }
  // The force of link k on its first particle, into link_force_.
  void link_force(const System& s, std::int64_t k) {
    const auto& W = s.wall;
    const Eigen::Index a = s.n_grains + W.links[k][0], b = s.n_grains + W.links[k][1];
    const double *x = s.x.data(), *v = s.v.data();
    const V r_ab = get(x, a) - get(x, b), v_ab = get(v, a) - get(v, b);  // (V: not an Eigen expression)
    put(link_force_.data(), k, link_(r_ab, v_ab, W.rest[k]));
  }
  // Wall particle q's tether and links (link_force_ filled), summed in a fixed order.
  [[nodiscard]] V wall_force(const System& s, Eigen::Index q) const {
    const auto& W = s.wall;
    const Eigen::Index p = s.n_grains + q;
    V f = tether_(get(s.x.data(), p), get(W.anchor.data(), q), get(s.v.data(), p));
    for (auto m = W.lstart[q]; m < W.lstart[q + 1]; ++m) {
      const auto [k, sign] = W.lentries[m];
      f += static_cast<double>(sign) * get(link_force_.data(), k);
    }
    return f;
  }

  Eigen::Matrix3Xd link_force_;  // scratch: the force on links[k][0] of each link
  Eigen::Matrix3Xd wall_hit_;    // scratch: the grains' force on each wall particle
  Split split_;                   // pairs_parallel's ranges, remade with the list
  std::vector<Flag> ready_;       // per range (step_and_compute)
  std::vector<std::int64_t> equal_cuts_;  // integrate()'s ranges when the split is not current
  std::vector<Flag> paired_;      // per range: its pair pass is done (pairs_parallel)
  Flag linked_;                   // the links are done (pairs_parallel)
  Flag links_taken_;              // pairs_parallel: the last call whose links a thread has taken
  std::int64_t passes_ = 0;       // step_and_compute calls so far
  std::int64_t calls_ = 0;        // pairs_parallel calls so far
  std::vector<std::int32_t> row_of_;  // the row of each slot (for list rows_version_)
  std::vector<std::int32_t> near_;    // list_near's lists (pairs_parallel: one per range, each 1 longer)
  std::int64_t rows_version_ = -1;
  Eigen::Matrix3Xd own_f_, own_t_;  // pairs_serial: each grain's own sum (zero between passes)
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
