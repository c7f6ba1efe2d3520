#pragma once
// What a force pass reads and writes (pairs_serial.hpp, pairs_parallel.hpp): the System's arrays
// as plain pointers, the row of each pair slot, and the pair slots' storage sized to the list.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "dem/contact.hpp"
#include "dem/system.hpp"
#include "dem/vec4.hpp"

namespace gj::dem {

// Plain pointers to the arrays of a System, taken once per pass. A store through the char
// flags may alias anything, so the data pointers inside System and its vectors would be
// reloaded after each one; local copies are not. spin = false leaves w, alpha and pair_torque
// null (a law without torques reads none of them).
struct PassView {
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
  PassView(System& s, bool spin);
};

// Column i of a 3 x n array, as Eigen's 3-vector, and as the pair loop's 3-vector (vec4.hpp),
// with a store into one.
inline Eigen::Map<const Vec3> col(const double* p, Eigen::Index i) { return Eigen::Map<const Vec3>(p + 3 * i); }
inline Eigen::Map<Vec3> col(double* p, Eigen::Index i) { return Eigen::Map<Vec3>(p + 3 * i); }
inline PairVec get(const double* p, Eigen::Index i) { return load3<PairVec>(p + 3 * i); }
inline void put(double* p, Eigen::Index i, const PairVec& v) { store3(p + 3 * i, v); }
// Column i of a 4 x n array whose fourth row is padding (the pair slots' forces and torques,
// the one-thread pass's own sums): x, y and z read as above, all four written at once. A record
// of four doubles is written by one store (a record of three takes a 16-byte and an 8-byte store,
// and its load spans both), and in Eigen's arrays, aligned to 32 bytes, it never spans two cache
// lines: docs/PERFORMANCE.md, "Records of four doubles". What the fourth row holds is not
// defined, and nothing reads it.
inline PairVec get4(const double* p, Eigen::Index i) { return load3<PairVec>(p + 4 * i); }
inline void put4(double* p, Eigen::Index i, const PairVec& v) { store_padded(p + 4 * i, v); }
inline Eigen::Map<const Vec3> col4(const double* p, Eigen::Index i) { return Eigen::Map<const Vec3>(p + 4 * i); }

// The row (grain i) of each slot of the pair list, remade when the list is.
class SlotRows {
 public:
  void update(const System& sys);
  [[nodiscard]] const std::int32_t* data() const { return row_of_.data(); }

 private:
  std::vector<std::int32_t> row_of_;
  std::int64_t version_ = -1;  // System::list_version of row_of_
};

// The per-slot arrays (pair_force, pair_torque with spin, touching) at the list's size, zero
// where new.
void fit_pair_arrays(System& s, bool spin);

}  // namespace gj::dem
