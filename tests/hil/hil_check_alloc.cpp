// qfusion-hil-check alloc: no allocation in the steady state (the preloaded
// counter's snapshots).
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "hil_check.hpp"

namespace qfusion::hilcheck {

// The allocation counter's snapshots (tests/hil/alloc_count.cpp): the first
// and the last snapshot of FILE, per thread. The loop thread (tid == pid)
// and every thread not named in --allow must not have allocated in between.
// Not vacuous: the counter must have seen the daemon's start-up allocations
// on the loop thread (it was really preloaded), and both snapshots must exist.
int alloc_check(const std::string& path, long pid, const std::vector<std::string>& allow) {
  struct Thread {
    std::string name;
    std::uint64_t first = 0, last = 0;
    bool in_first = false;
  };
  std::map<long, Thread> th;
  std::ifstream f(path);
  std::string line;
  int snapshots = 0, complete = 0;
  std::map<long, std::pair<std::string, std::uint64_t>> cur;
  bool first_done = false;
  while (std::getline(f, line)) {
    std::istringstream is(line);
    std::string tag;
    is >> tag;
    if (tag == "snapshot") {
      snapshots++;
      cur.clear();
    } else if (tag == "thread") {
      long tid = 0;
      std::string name;
      std::uint64_t n = 0;
      if (is >> tid >> name >> n) cur[tid] = {name, n};
    } else if (tag == "end") {
      complete++;
      for (const auto& [tid, v] : cur) {
        Thread& t = th[tid];
        if (v.first != "?") t.name = v.first;  // an exited thread shows "?"
        if (!first_done) {
          t.first = v.second;
          t.in_first = true;
        }
        t.last = v.second;
      }
      first_done = true;
    }
  }
  check(snapshots >= 2 && complete == snapshots, "allocation snapshots: " + std::to_string(complete) + " complete of " +
                                                     std::to_string(snapshots) + " (>= 2)");
  const auto main_it = th.find(pid);
  check(main_it != th.end() && main_it->second.in_first && main_it->second.first > 0,
        "the counter saw the loop thread's start-up allocations (" +
            std::to_string(main_it == th.end() ? 0 : main_it->second.first) + ")");
  for (const auto& [tid, t] : th) {
    const std::uint64_t d = t.last - t.first;
    const bool is_loop = tid == pid;
    const std::string who = (is_loop ? std::string("loop thread ") : std::string("thread ")) + t.name + " (" +
                            std::to_string(tid) + ")";
    measure("steady_state_allocations_" + (is_loop ? std::string("loop") : t.name), static_cast<double>(d), "calls");
    const bool allowed = !is_loop && std::find(allow.begin(), allow.end(), t.name) != allow.end();
    if (allowed) {
      std::printf("check: note %s: %llu allocations in the steady state (allowed: not the loop)\n", who.c_str(),
                  static_cast<unsigned long long>(d));
    } else {
      check(d == 0, who + ": " + std::to_string(d) + " allocations between the snapshots (" +
                        std::to_string(t.first) + " -> " + std::to_string(t.last) + "), expected 0");
    }
  }
  return failures ? 1 : 0;
}

}  // namespace qfusion::hilcheck
