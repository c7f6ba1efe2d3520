// The registry of compiled contact laws: one line per combination of a normal and a tangential
// law (each compiled clipped and unclipped). A law is a header on contact.hpp (law_hooke.hpp,
// law_hertz_mindlin.hpp) plus one line below.
#include "dem/laws.hpp"

#include <algorithm>
#include <map>
#include <vector>

#include "core/error.hpp"
#include "dem/engine_impl.hpp"
#include "dem/law_hertz_mindlin.hpp"
#include "dem/law_hooke.hpp"

namespace gj::dem {

namespace {

template <template <bool> class Normal, class Tangential>
class Model final : public ContactModel {
 public:
  explicit Model(const DemParams::Resolved& p) : p_(p) {}
  [[nodiscard]] std::string normal() const override { return Normal<false>::name; }
  [[nodiscard]] std::string tangential() const override { return Tangential::name; }
  [[nodiscard]] int history_size() const override { return Tangential::history_size; }
  [[nodiscard]] bool needs_spin() const override { return Tangential::needs_spin; }
  [[nodiscard]] double range2() const override { return Normal<false>::range2; }
  [[nodiscard]] bool linear() const override { return Normal<false>::linear; }
  [[nodiscard]] Collision collision(double speed) const override {
    return p_.clip ? Normal<true>::from(p_).collision(speed) : Normal<false>::from(p_).collision(speed);
  }
  [[nodiscard]] PairMode mode(double overlap) const override { return Normal<false>::from(p_).mode(overlap); }
  [[nodiscard]] double overlap_for_speed(double v) const override {
    return Normal<false>::from(p_).overlap_for_speed(v);
  }
  [[nodiscard]] std::unique_ptr<ForceEngine> engine(const DemParams::Resolved& p) const override {
    const Tangential t = Tangential::from(p);
    if (p.clip) return make_engine_for(ContactLaw<Normal<true>, Tangential>{Normal<true>::from(p), t}, p);
    return make_engine_for(ContactLaw<Normal<false>, Tangential>{Normal<false>::from(p), t}, p);
  }

 private:
  DemParams::Resolved p_;
};

struct Entry {
  std::string normal, tangential;
  std::unique_ptr<ContactModel> (*make)(const DemParams::Resolved&);
};
template <template <bool> class Normal, class Tangential>
Entry line() {
  return {Normal<false>::name, Tangential::name,
          [](const DemParams::Resolved& p) -> std::unique_ptr<ContactModel> { return std::make_unique<Model<Normal, Tangential>>(p); }};
}

// The registry: --normal N --tangential T runs the line (N, T).
const std::vector<Entry>& registry() {
  static const std::vector<Entry> laws{
      line<NormalHooke, Frictionless>(),
      line<NormalHooke, CundallStrack>(),
      line<NormalHertz, Frictionless>(),
      line<NormalHertz, Mindlin>(),
  };
  return laws;
}

}  // namespace

// A normal law's own friction: the first line of the registry that pairs it with one.
std::string default_tangential(const std::string& normal) {
  for (const Entry& e : registry())
    if (e.normal == normal && e.tangential != Frictionless::name) return e.tangential;
  return Frictionless::name;
}

std::vector<std::string> normal_laws() {
  std::vector<std::string> v;
  for (const Entry& e : registry())
    if (std::find(v.begin(), v.end(), e.normal) == v.end()) v.push_back(e.normal);
  return v;
}

std::vector<std::string> tangential_laws() {
  std::vector<std::string> v;
  for (const Entry& e : registry())
    if (std::find(v.begin(), v.end(), e.tangential) == v.end()) v.push_back(e.tangential);
  return v;
}

std::string compiled_laws() {
  std::map<std::string, std::vector<std::string>> by_normal;
  std::vector<std::string> order;
  for (const Entry& e : registry()) {
    if (!by_normal.count(e.normal)) order.push_back(e.normal);
    by_normal[e.normal].push_back(e.tangential);
  }
  std::string s;
  for (const auto& n : order) {
    s += (s.empty() ? "" : "; ") + n + " with ";
    const auto& t = by_normal[n];
    for (std::size_t k = 0; k < t.size(); ++k) s += (k == 0 ? "" : k + 1 == t.size() ? " or " : ", ") + t[k];
  }
  return s;
}

std::unique_ptr<ContactModel> contact_model(const DemParams::Resolved& p) {
  for (const Entry& e : registry())
    if (e.normal == p.normal && e.tangential == p.tangential) return e.make(p);
  throw UsageError(fmt::format("--normal {} with --tangential {} is not a compiled contact law (the laws: {})",
                               p.normal, p.tangential, compiled_laws()));
}

}  // namespace gj::dem
