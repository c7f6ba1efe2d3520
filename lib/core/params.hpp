#pragma once
// Parameters: an ordered list of named values (integers, reals, strings, real vectors).
// Each tool writes the effective values it used to /parameters/<tool> (docs/FORMAT.md), so every
// number in a file can be traced back to them. Lengths are in d, times in d/u0 (docs/MODEL.md, Units).
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace gj {

using ParamValue = std::variant<std::int64_t, double, std::string, std::vector<double>>;

class Parameters {
 public:
  void set(const std::string& key, ParamValue value);
  void set(const std::string& key, int value) { set(key, ParamValue{std::int64_t{value}}); }
  void set(const std::string& key, long value) { set(key, ParamValue{std::int64_t{value}}); }
  void set(const std::string& key, long long value) { set(key, ParamValue{std::int64_t{value}}); }
  void set(const std::string& key, double value) { set(key, ParamValue{value}); }
  void set(const std::string& key, const char* value) { set(key, ParamValue{std::string(value)}); }
  void set(const std::string& key, const std::string& value) { set(key, ParamValue{value}); }

  [[nodiscard]] bool has(const std::string& key) const { return find(key) != nullptr; }
  [[nodiscard]] const ParamValue* find(const std::string& key) const;

  // Typed access; throws InputError naming `where` and the key if missing or of another type.
  [[nodiscard]] double real(const std::string& key, const std::string& where = "") const;
  [[nodiscard]] std::int64_t integer(const std::string& key, const std::string& where = "") const;
  [[nodiscard]] std::string text(const std::string& key, const std::string& where = "") const;

  [[nodiscard]] const std::vector<std::pair<std::string, ParamValue>>& entries() const {
    return entries_;
  }

 private:
  std::vector<std::pair<std::string, ParamValue>> entries_;
};

// The reduced units of docs/MODEL.md; every file records them in /parameters/units.
struct Units {
  double d = 1.0;   // grain diameter
  double m = 1.0;   // grain mass
  double u0 = 1.0;  // incident jet speed
  [[nodiscard]] Parameters as_parameters() const;
};

}  // namespace gj
