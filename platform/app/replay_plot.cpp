#include "replay_plot.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <dirent.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <vector>

extern char** environ;

namespace qfusion::app {

namespace {
constexpr const char* kPython = "/usr/bin/python3";
}

bool TempDir::make(const char* prefix, std::string& err) {
  const char* tmp = std::getenv("TMPDIR");
  std::string templ = std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/" + prefix + ".XXXXXX";
  std::vector<char> buf(templ.begin(), templ.end());
  buf.push_back('\0');
  if (::mkdtemp(buf.data()) == nullptr) {
    err = "cannot create a temporary directory " + templ + ": " + std::strerror(errno);
    return false;
  }
  path_ = buf.data();
  return true;
}

TempDir::~TempDir() {
  if (path_.empty()) return;
  if (DIR* d = ::opendir(path_.c_str())) {
    while (const dirent* e = ::readdir(d)) {
      if (std::strcmp(e->d_name, ".") != 0 && std::strcmp(e->d_name, "..") != 0)
        ::unlink((path_ + "/" + e->d_name).c_str());
    }
    ::closedir(d);
  }
  ::rmdir(path_.c_str());
}

std::string plot_script(std::string& err) {
  const char* env = std::getenv("QFUSION_PLOT_SESSION");
  const std::string path = env != nullptr && *env != '\0' ? env : QFUSION_PLOT_SESSION_SCRIPT;
  if (::access(path.c_str(), R_OK) != 0) {
    err = "--plot: the drawing script " + path + " is not readable (" + std::strerror(errno) +
          "); set QFUSION_PLOT_SESSION to scripts/plot_session.py of the qfusion sources";
    return "";
  }
  return path;
}

bool draw_session(const std::string& fused_csv, const std::string& png, bool quiet, std::string& err) {
  const std::string script = plot_script(err);
  if (script.empty()) return false;
  if (::access(kPython, X_OK) != 0) {
    err = std::string("--plot: ") + kPython + " not found (Debian: python3, python3-numpy, python3-matplotlib)";
    return false;
  }
  std::vector<std::string> args = {kPython, script, fused_csv, "-o", png};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (quiet) posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, kPython, &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) {
    err = std::string("--plot: cannot start ") + kPython + ": " + std::strerror(rc);
    return false;
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      err = std::string("--plot: waitpid: ") + std::strerror(errno);
      return false;
    }
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    err = "--plot: " + script + " failed (" +
          (WIFEXITED(status) ? "exit " + std::to_string(WEXITSTATUS(status))
                             : "signal " + std::to_string(WTERMSIG(status))) +
          "); its message is above";
    return false;
  }
  return true;
}

}  // namespace qfusion::app
