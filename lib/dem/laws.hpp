#pragma once
// The compiled contact laws, one registry line each (laws.cpp; ARCHITECTURE.md, "Adding a
// contact law"), and what the rest of demrun asks of the law a run uses: the parameter
// resolution (e, t_c, the dt bound), the simulation (the overlap scale of its wakes), the
// checkpoint reader (the same bound again) and the force engine itself.
#include <memory>
#include <string>
#include <vector>

#include "dem/contact.hpp"
#include "dem/params.hpp"

namespace gj::dem {

class ForceEngine;

class ContactModel {
 public:
  virtual ~ContactModel() = default;
  [[nodiscard]] virtual std::string normal() const = 0;
  [[nodiscard]] virtual std::string tangential() const = 0;
  [[nodiscard]] virtual int history_size() const = 0;  // doubles kept per contact
  [[nodiscard]] virtual bool needs_spin() const = 0;
  [[nodiscard]] virtual double range2() const = 0;  // in contact when r^2 < range2 (d = 1)
  // e, t_c and the pair mode do not depend on the speed or the overlap.
  [[nodiscard]] virtual bool linear() const = 0;
  // A head-on collision of two grains at relative normal speed `speed` [u0].
  [[nodiscard]] virtual Collision collision(double speed) const = 0;
  // The pair contact linearised at `overlap` (the stiffest mode for the dt bound).
  [[nodiscard]] virtual PairMode mode(double overlap) const = 0;
  // The overlap whose release gives a pair the relative speed v (the wakes' tolerance).
  [[nodiscard]] virtual double overlap_for_speed(double v) const = 0;
  [[nodiscard]] virtual std::unique_ptr<ForceEngine> engine(const DemParams::Resolved& p) const = 0;
};

// The law of p.normal and p.tangential with p's coefficients and p.clip; UsageError naming the
// compiled combinations when there is none of these names.
std::unique_ptr<ContactModel> contact_model(const DemParams::Resolved& p);
// "hooke with none or cundall-strack; hertz with none or mindlin"
std::string compiled_laws();
// The names of the registry's normal and tangential laws, in its order (each once): demrun's
// --normal and --tangential accept these.
std::vector<std::string> normal_laws();
std::vector<std::string> tangential_laws();

}  // namespace gj::dem
