#pragma once
// Atomic output, shared by every writer (HDF5 and TSV): a file is written under a temporary name
// in its final folder (".NAME.tmp.PID") and renamed into place once complete. And the check of a
// tool's file names before any work, so that no input is ever replaced and no finished run is
// thrown away for want of a writable folder.
#include <string>
#include <utility>
#include <vector>

namespace gj::io {

// Checks that the folder of `final_path` exists and that the path is not a folder; returns the
// temporary name to write to. Throws InputError naming the path otherwise. Temporaries of the
// same final name left by writers that no longer run (killed with SIGKILL, or by the machine
// going down) are removed: ".NAME.tmp.PID" whose PID is not a live process on this machine.
std::string temporary_beside(const std::string& final_path);
// The folder a file of that path lies in ("." for a bare name).
std::string folder_of(const std::string& path);
// The temporary name that process `pid` writes `final_path` under.
std::string temporary_name(const std::string& final_path, long pid);
// The final name of a temporary this process writes (for messages: a user knows the name they
// gave, not its temporary); any other path unchanged.
std::string final_name(const std::string& path);

// A file named on the command line and the option that named it ("-o", "--jet", "trajectory").
struct NamedPath {
  std::string option;
  std::string path;
};

// Checks a tool's files before it does any work. Every output's folder exists and a file can be
// created in it (a probe file under the output's temporary name, removed at once); no output is
// a folder; no output is the same file as an input or as another output. Files are compared by
// device and inode (a name that does not exist yet by its folder's and its own name), so that
// "./x.h5", "dir/../x.h5" and symlinks are seen through. `may_replace` lists the (output option,
// input option) pairs where writing over the input is the intended use (demrun's --checkpoint
// over the --resume file it continues). Outputs with an empty path are skipped. Throws
// InputError naming the options and paths.
// The same option for several files (positional inputs, one per seed).
std::vector<NamedPath> named(const std::string& option, const std::vector<std::string>& paths);

void check_paths(const std::vector<NamedPath>& inputs, const std::vector<NamedPath>& outputs,
                 const std::vector<std::pair<std::string, std::string>>& may_replace = {});

}  // namespace gj::io
