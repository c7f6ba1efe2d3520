#include "io/atomic.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include "core/error.hpp"

namespace gj::io {

std::string temporary_beside(const std::string& final_path) {
  namespace fs = std::filesystem;
  if (final_path.empty()) fail("no output file given (use -o FILE)");
  const fs::path p(final_path);
  const fs::path dir = folder_of(final_path);
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) fail("{}: folder '{}' does not exist", final_path, dir.string());
  if (fs::is_directory(p, ec)) fail("{}: is a folder, not a file", final_path);
  std::string prefix(1, '.');
  prefix.append(p.filename().string()).append(".tmp.");
  // Stale temporaries of this name: their writer's process is gone (kill -9 leaves them).
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string other = it->path().filename().string();
    if (other.size() <= prefix.size() || other.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string pid = other.substr(prefix.size());
    if (pid.size() > 9 || pid.find_first_not_of("0123456789") != std::string::npos) continue;
    const long id = std::stol(pid);
    if (id <= 0 || id == ::getpid()) continue;
    if (::kill(static_cast<pid_t>(id), 0) == -1 && errno == ESRCH) {
      std::error_code rm;
      fs::remove(it->path(), rm);
    }
  }
  return temporary_name(final_path, ::getpid());
}

std::string folder_of(const std::string& path) {
  const std::filesystem::path p(path);
  return p.has_parent_path() ? p.parent_path().string() : std::string(".");
}

std::string final_name(const std::string& path) {
  const std::filesystem::path p(path);
  const std::string name = p.filename().string(), tail = ".tmp." + std::to_string(::getpid());
  if (name.size() <= tail.size() + 1 || name[0] != '.' || name.compare(name.size() - tail.size(), tail.size(), tail) != 0)
    return path;
  const std::string final = name.substr(1, name.size() - tail.size() - 1);
  return (p.has_parent_path() ? p.parent_path() / final : std::filesystem::path(final)).string();
}

std::string temporary_name(const std::string& final_path, long pid) {
  const std::filesystem::path p(final_path);
  std::string name(1, '.');
  name.append(p.filename().string()).append(".tmp.").append(std::to_string(pid));
  return (p.has_parent_path() ? p.parent_path() / name : std::filesystem::path(name)).string();
}

namespace {

namespace fs = std::filesystem;

// Who a path is: the file's device and inode, or, for a name that does not exist yet, its
// folder's device and inode and its own name.
struct Identity {
  bool exists = false;
  dev_t dev = 0;
  ino_t ino = 0;
  std::string name;
  bool operator==(const Identity& o) const {
    return exists == o.exists && dev == o.dev && ino == o.ino && name == o.name;
  }
};

bool identify(const std::string& path, Identity& id) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) {
    id = {true, st.st_dev, st.st_ino, {}};
    return true;
  }
  const fs::path p(path);
  const fs::path dir = folder_of(path);
  if (::stat(dir.c_str(), &st) != 0) return false;
  id = {false, st.st_dev, st.st_ino, p.filename().string()};
  return true;
}

std::string said(const NamedPath& f) { return f.option + " " + f.path; }

}  // namespace

std::vector<NamedPath> named(const std::string& option, const std::vector<std::string>& paths) {
  std::vector<NamedPath> out;
  for (const auto& p : paths) out.push_back({option, p});
  return out;
}

void check_paths(const std::vector<NamedPath>& inputs, const std::vector<NamedPath>& outputs,
                 const std::vector<std::pair<std::string, std::string>>& may_replace) {
  std::vector<std::pair<const NamedPath*, Identity>> seen_in, seen_out;
  for (const auto& in : inputs) {
    Identity id;
    if (!in.path.empty() && identify(in.path, id) && id.exists) seen_in.emplace_back(&in, id);
  }
  for (const auto& out : outputs) {
    if (out.path.empty()) continue;
    const fs::path p(out.path);
    const fs::path dir = folder_of(out.path);
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) fail("{}: folder '{}' does not exist", said(out), dir.string());
    if (fs::is_directory(p, ec)) fail("{}: is a folder, not a file", said(out));
    Identity id;
    if (!identify(out.path, id)) fail("{}: cannot look up the folder '{}'", said(out), dir.string());
    for (const auto& [in, in_id] : seen_in) {
      const bool allowed = std::find(may_replace.begin(), may_replace.end(),
                                     std::make_pair(out.option, in->option)) != may_replace.end();
      if (id == in_id && !allowed)
        fail("{} is the input {}: an output never replaces an input (choose another name)", said(out),
             said(*in));
    }
    for (const auto& [other, other_id] : seen_out)
      if (id == other_id) fail("{} and {} name the same file (choose two names)", said(*other), said(out));
    seen_out.emplace_back(&out, id);
    // A file can be created there: the probe takes the name of this process's own temporary.
    const std::string probe = temporary_name(out.path, ::getpid());
    const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
    if (fd < 0) {
      const int err = errno;
      if (err != EEXIST) fail("{}: cannot write in the folder '{}': {}", said(out), dir.string(), std::strerror(err));
    } else {
      ::close(fd);
      ::unlink(probe.c_str());
    }
  }
}

}  // namespace gj::io
