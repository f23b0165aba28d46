// Runs a piece of code that must abort (a broken precondition of the sim
// model library, contract.hpp) in a forked child, and reports how the child
// ended and what it wrote to stderr. Catch2 2.13 has no death tests.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>

namespace qfusion::test {

struct ChildEnd {
  bool aborted = false;  // killed by SIGABRT
  std::string stderr_text;
};

template <class F>
ChildEnd run_expecting_abort(F f) {
  ChildEnd end;
  int fds[2];
  if (pipe(fds) != 0) return end;
  std::fflush(stdout);
  std::fflush(stderr);
  const pid_t pid = fork();
  if (pid < 0) return end;
  if (pid == 0) {
    // The child: Catch2's own SIGABRT handler would report a fatal error
    // into the parent's output; the default action is what is tested.
    signal(SIGABRT, SIG_DFL);
    dup2(fds[1], STDERR_FILENO);
    close(fds[0]);
    close(fds[1]);
    if (std::freopen("/dev/null", "w", stdout) == nullptr) _exit(3);
    f();
    _exit(0);  // returned: no abort
  }
  close(fds[1]);
  char buf[512];
  for (;;) {
    const ssize_t n = read(fds[0], buf, sizeof buf);
    if (n <= 0) break;
    end.stderr_text.append(buf, static_cast<std::size_t>(n));
  }
  close(fds[0]);
  int status = 0;
  if (waitpid(pid, &status, 0) == pid) end.aborted = WIFSIGNALED(status) && WTERMSIG(status) == SIGABRT;
  return end;
}

}  // namespace qfusion::test
