#include "analysis/trajectory.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"

namespace gj::analysis {

namespace {

constexpr const char* kGroup = "grains";

std::string show(const ParamValue& v) {
  if (const auto* i = std::get_if<std::int64_t>(&v)) return fmt::format("{}", *i);
  if (const auto* x = std::get_if<double>(&v)) return fmt::format("{:g}", *x);
  if (const auto* s = std::get_if<std::string>(&v)) return "'" + *s + "'";
  const auto& vec = std::get<std::vector<double>>(v);
  std::string out = "[";
  for (std::size_t k = 0; k < vec.size(); ++k) out += fmt::format("{}{:g}", k ? ", " : "", vec[k]);
  return out + "]";
}

bool provenance_key(const std::string& key) {
  return key == "seed" || key == "command_line" || key == "version";
}

}  // namespace

Trajectory::Trajectory(const std::string& path) : file_(path) {
  const std::string& p = file_.path();
  if (!file_.has("particles/grains"))
    fail("{}: missing particle group /particles/grains (not a demrun trajectory?)", p);
  for (const char* required : {"position", "velocity"})
    if (!file_.has(fmt::format("particles/grains/{}", required)))
      fail("{}: missing /particles/grains/{}", p, required);
  grains_ = file_.count(kGroup);
  times_ = file_.times(kGroup, "position");
  steps_ = file_.steps(kGroup, "position");
  if (times_.empty()) fail("{}: /particles/grains/position has no frames", p);
  for (std::size_t k = 0; k < times_.size(); ++k)
    if (!std::isfinite(times_[k]))
      fail("{}: /particles/grains/position/time: non-finite value (NaN or Inf) at entry {}", p, k);

  has_spin_ = file_.has("particles/grains/angular_velocity");
  has_virial_ = file_.has("particles/grains/virial");
  has_state_ = file_.has("particles/grains/state");
  const auto n = static_cast<h5::Size>(grains_);
  auto check = [&](const char* element, h5::Dims per_frame) {
    const h5::Dims dims = file_.shape(kGroup, element);
    h5::Dims want{times_.size()};
    want.insert(want.end(), per_frame.begin(), per_frame.end());
    if (dims != want) {
      std::string w;
      for (auto d : want) w += fmt::format("[{}]", d);
      fail("{}: /particles/grains/{}/value has the wrong shape (expected {} as position)", p,
           element, w);
    }
    if (file_.times(kGroup, element) != times_)
      fail("{}: /particles/grains/{}/time differs from /particles/grains/position/time", p,
           element);
  };
  check("velocity", {n, 3});
  if (has_spin_) check("angular_velocity", {n, 3});
  if (has_virial_) check("virial", {n, 3, 3});
  if (has_state_) check("state", {n});
}

void Trajectory::require_virial() const {
  if (!has_virial_)
    fail("{}: missing /particles/grains/virial (the contact stress needs it: rerun demrun with "
         "--virial)",
         path());
}

std::vector<h5::Size> Trajectory::frames_in(const TimeWindow& w) const {
  std::vector<h5::Size> out;
  for (h5::Size k = 0; k < times_.size(); ++k)
    if (w.contains(times_[k])) out.push_back(k);
  return out;
}

void Trajectory::read(h5::Size frame, const FrameRequest& req, Frame& out) const {
  out.index = frame;
  out.step = steps_.at(frame);
  out.time = times_.at(frame);
  out.position = file_.vectors(kGroup, "position", frame);
  out.velocity = file_.vectors(kGroup, "velocity", frame);
  if (req.spin && has_spin_)
    out.angular_velocity = file_.vectors(kGroup, "angular_velocity", frame);
  else
    out.angular_velocity.reset();
  if (req.virial) {
    require_virial();
    out.virial = file_.tensors(kGroup, "virial", frame);
  } else {
    out.virial.reset();
  }
  if (has_state_)
    out.state = file_.flags(kGroup, "state", frame);
  else
    out.state.clear();
}

std::vector<Trajectory> open_trajectories(const std::vector<std::string>& paths) {
  if (paths.empty()) throw UsageError("no trajectory given");
  std::vector<Trajectory> out;
  out.reserve(paths.size());
  for (const auto& p : paths) out.emplace_back(p);
  return out;
}

void require_same_scene(const std::vector<Trajectory>& inputs) {
  if (inputs.size() < 2) return;
  const Trajectory& first = inputs.front();
  for (std::size_t k = 1; k < inputs.size(); ++k) {
    const Trajectory& other = inputs[k];
    for (const char* tool : {"jetgen", "wallgen", "demrun"}) {
      const auto a = first.file().maybe_parameters(tool);
      const auto b = other.file().maybe_parameters(tool);
      if (!a && !b) continue;
      if (!a || !b)
        fail("{}: not the scene of {}: /parameters/{} is in one file only", other.path(),
             first.path(), tool);
      auto compare = [&](const Parameters& x, const Parameters& y, bool swapped) {
        for (const auto& [key, value] : x.entries()) {
          if (provenance_key(key)) continue;
          const ParamValue* v = y.find(key);
          if (!v)
            fail("{}: not the scene of {}: /parameters/{} has no attribute '{}' in {}",
                 other.path(), first.path(), tool, key, swapped ? first.path() : other.path());
          if (!(*v == value)) {
            const ParamValue& va = swapped ? *v : value;
            const ParamValue& vb = swapped ? value : *v;
            fail("{}: not the scene of {}: /parameters/{}/{} is {} there, {} here", other.path(),
                 first.path(), tool, key, show(va), show(vb));
          }
        }
      };
      compare(*a, *b, false);
      compare(*b, *a, true);
    }
  }
}

std::optional<std::string> interrupted(const io::InputFile& in) {
  const auto finished = h5::read_attr(in.root(), "finished");
  if (!finished) return std::nullopt;
  const auto* i = std::get_if<std::int64_t>(&*finished);
  const auto* x = std::get_if<double>(&*finished);
  if (!(i && *i == 0) && !(x && *x == 0)) return std::nullopt;
  const auto reason = h5::read_attr(in.root(), "stop_reason");
  const auto* text = reason ? std::get_if<std::string>(&*reason) : nullptr;
  if (!text || text->empty()) return std::string("unknown");
  std::string one_line = *text;  // the warning stays one line whatever the file says
  std::replace_if(one_line.begin(), one_line.end(), [](char c) { return c == '\n' || c == '\r'; }, ' ');
  return one_line;
}

void Unfinished::record(Parameters& p) const {
  std::string list;
  for (const auto& path : paths) list += (list.empty() ? "" : " ") + path;
  p.set("inputs_unfinished", static_cast<std::int64_t>(paths.size()));
  p.set("unfinished_inputs", list);
}

Unfinished find_unfinished(const std::vector<const io::InputFile*>& inputs, const std::string& tool,
                           const std::function<std::string(std::size_t)>& consequence) {
  Unfinished u;
  for (std::size_t k = 0; k < inputs.size(); ++k)
    if (const auto reason = interrupted(*inputs[k])) {
      u.paths.push_back(inputs[k]->path());
      u.notes += fmt::format("{}: warning: {} is an interrupted run (finished = 0, stop_reason: {}): {}\n", tool,
                             inputs[k]->path(), *reason, consequence(k));
    }
  return u;
}

std::vector<std::size_t> for_each_frame(const std::vector<Trajectory>& inputs,
                                        const TimeWindow& window, const FrameRequest& req,
                                        const std::function<void(const Frame&)>& visit) {
  std::vector<std::size_t> visited(inputs.size(), 0);
  Frame frame;
  for (std::size_t k = 0; k < inputs.size(); ++k) {
    frame.input = k;
    for (h5::Size f : inputs[k].frames_in(window)) {
      inputs[k].read(f, req, frame);
      visit(frame);
      ++visited[k];
    }
  }
  return visited;
}

}  // namespace gj::analysis
