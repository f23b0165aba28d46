#include "qfusion/linux/path_policy.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>

namespace qfusion::linux_backend {
namespace {

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::size_t pos = 0;
  for (;;) {
    const std::size_t e = s.find(sep, pos);
    std::string part = s.substr(pos, e == std::string::npos ? std::string::npos : e - pos);
    if (!part.empty()) out.push_back(part);
    if (e == std::string::npos) break;
    pos = e + 1;
  }
  return out;
}

std::string parent_of(const std::string& p) {
  const std::size_t slash = p.rfind('/');
  return slash == 0 || slash == std::string::npos ? "/" : p.substr(0, slash);
}

std::string join(const std::string& a, const std::string& b) { return a == "/" ? "/" + b : a + "/" + b; }

}  // namespace

bool resolve_path(const std::string& path, std::string& out, std::string& error) {
  if (path.empty()) {
    error = "empty path";
    return false;
  }
  std::string cur;  // canonical and existing
  if (path[0] == '/') {
    cur = "/";
  } else {
    char cwd[PATH_MAX];
    if (::getcwd(cwd, sizeof cwd) == nullptr) {
      error = std::string("getcwd: ") + std::strerror(errno);
      return false;
    }
    cur = cwd;
  }
  // Components after the first one that does not exist: they cannot be
  // symlinks, but a ".." among them can lead back into existing ground,
  // where resolution resumes.
  std::vector<std::string> missing;
  for (const std::string& c : split(path, '/')) {
    if (c == ".") continue;
    if (c == "..") {
      if (!missing.empty()) {
        missing.pop_back();
      } else {
        cur = parent_of(cur);
      }
      continue;
    }
    if (!missing.empty()) {
      missing.push_back(c);
      continue;
    }
    const std::string cand = join(cur, c);
    struct stat st{};
    if (::lstat(cand.c_str(), &st) != 0) {
      if (errno != ENOENT) {
        error = cand + ": " + std::strerror(errno);
        return false;
      }
      missing.push_back(c);
      continue;
    }
    char real[PATH_MAX];
    if (::realpath(cand.c_str(), real) == nullptr) {
      error = cand + ": " + std::strerror(errno) + (S_ISLNK(st.st_mode) ? " (symlink target)" : "");
      return false;
    }
    cur = real;
  }
  for (const std::string& c : missing) cur = join(cur, c);
  out = cur;
  return true;
}

bool path_within(const std::string& path, const std::string& root) {
  if (root == "/") return true;
  return path == root || (path.size() > root.size() && path.compare(0, root.size(), root) == 0 && path[root.size()] == '/');
}

bool WritePolicy::add_root(const std::string& name, const std::string& path, std::string& error) {
  if (path.empty()) return true;
  Root r{name, path, ""};
  if (!resolve_path(path, r.resolved, error)) {
    error = name + " = " + path + ": " + error;
    return false;
  }
  roots_.push_back(r);
  return true;
}

bool WritePolicy::add_root_list(const std::string& name, const std::string& list, std::string& error) {
  for (const std::string& p : split(list, ':'))
    if (!add_root(name, p, error)) return false;
  return true;
}

bool WritePolicy::check(const std::string& what, const std::string& path, std::string& error) const {
  if (roots_.empty()) return true;
  std::string resolved;
  if (!resolve_path(path, resolved, error)) {
    error = what + " = " + path + ": cannot be resolved: " + error;
    return false;
  }
  for (const Root& r : roots_)
    if (path_within(resolved, r.resolved)) return true;
  error = what + " = " + path + " resolves to " + resolved + ", outside the directories qfusiond may write (" +
          describe() + ")";
  return false;
}

std::string WritePolicy::describe() const {
  if (roots_.empty())
    return "no paths.state_dir, paths.log_dir, $STATE_DIRECTORY or $LOGS_DIRECTORY: writes allowed anywhere "
           "(development)";
  std::string s;
  for (const Root& r : roots_) {
    s += (s.empty() ? "" : ", ") + r.name + " = " + r.path;
    if (r.resolved != r.path) s += " -> " + r.resolved;
  }
  return s;
}

}  // namespace qfusion::linux_backend
