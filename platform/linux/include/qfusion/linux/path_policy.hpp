// Where qfusiond may write (docs/linux-backend.md, "Least privilege").
//
// The write roots are paths.state_dir, paths.log_dir and, under systemd,
// $STATE_DIRECTORY and $LOGS_DIRECTORY (each may list several directories,
// ':'-separated). Every path the daemon would write (recording.dir /
// --record, --stats, the checkpoint) must resolve inside one of them, after
// resolving "." / ".." and symlinks; a path that does not exist yet is
// resolved through its longest existing parent. With no root at all the
// policy is unrestricted (development) and says so.
#pragma once

#include <string>
#include <vector>

namespace qfusion::linux_backend {

// Absolute, canonical form of `path` (relative to the working directory).
// false + error when the existing part cannot be resolved (a dangling or
// looping symlink, a permission error, a file used as a directory).
bool resolve_path(const std::string& path, std::string& out, std::string& error);

// Both canonical: is `path` root itself or below it?
bool path_within(const std::string& path, const std::string& root);

class WritePolicy {
 public:
  // Adds a root; `name` says where it came from ("paths.state_dir").
  // Empty paths are ignored.
  bool add_root(const std::string& name, const std::string& path, std::string& error);
  // Adds each ':'-separated entry of an environment variable's value.
  bool add_root_list(const std::string& name, const std::string& list, std::string& error);

  bool unrestricted() const { return roots_.empty(); }
  // what: the key or option that names the path ("recording.dir").
  bool check(const std::string& what, const std::string& path, std::string& error) const;
  std::string describe() const;  // "paths.state_dir=/var/lib/qfusion (...)" or the development note

 private:
  struct Root {
    std::string name, path, resolved;
  };
  std::vector<Root> roots_;
};

}  // namespace qfusion::linux_backend
