// The helper threads sleep while there is nothing to do: a thread that
// polls costs a wakeup per period all day (the recorder polled every 20 ms,
// the checkpoint writer every 5 ms: under emulation that was a third of
// qfusiond's excess CPU over a raw echo). Counted as the thread's voluntary
// context switches (/proc/self/task/TID/status), which every sleep adds.
#include <catch2/catch.hpp>
#include <dirent.h>
#include <stdlib.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>

#include "qfusion/linux/checkpointer.hpp"
#include "qfusion/linux/recorder.hpp"

namespace lb = qfusion::linux_backend;

namespace {
// The voluntary context switches of this process's thread named NAME; -1
// when there is no such thread.
long voluntary_switches(const char* name) {
  DIR* d = opendir("/proc/self/task");
  if (d == nullptr) return -1;
  long v = -1;
  while (dirent* e = readdir(d)) {
    if (e->d_name[0] == '.') continue;
    const std::string task = std::string("/proc/self/task/") + e->d_name;
    std::string comm;
    std::ifstream(task + "/comm") >> comm;
    if (comm != name) continue;
    std::ifstream st(task + "/status");
    for (std::string key; st >> key;) {
      if (key == "voluntary_ctxt_switches:") {
        st >> v;
        break;
      }
    }
  }
  closedir(d);
  return v;
}

// Idle budget: 300 ms idle. A 20 ms poll gives 15 switches, a 5 ms poll 60;
// a blocked thread gives 0. 3 leaves room for the start-up's own waits.
constexpr auto kIdle = std::chrono::milliseconds(300);
constexpr long kMaxIdleSwitches = 3;

template <class Pred>
bool within_1s(Pred p) {
  for (int i = 0; i < 200; ++i) {
    if (p()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return p();
}
}  // namespace

TEST_CASE("recorder thread without a recording sleeps until a log line or stop") {
  lb::Recorder r;
  std::string err;
  REQUIRE(r.start("", "vcan0", false, err));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // settled
  const long v0 = voluntary_switches("qf-recorder");
  REQUIRE(v0 >= 0);
  std::this_thread::sleep_for(kIdle);
  const long v1 = voluntary_switches("qf-recorder");
  CHECK(v1 - v0 <= kMaxIdleSwitches);
  // ... and wakes for a log line (no lost wakeup) and for stop.
  r.text("idle test line");
  CHECK(within_1s([&] { return r.written() == 1; }));
  const auto t0 = std::chrono::steady_clock::now();
  r.stop();
  CHECK(std::chrono::steady_clock::now() - t0 < std::chrono::milliseconds(500));
}

TEST_CASE("checkpoint writer sleeps between snapshots and wakes for stop") {
  char tmpl[] = "/tmp/qf-idle-ckpt-XXXXXX";
  REQUIRE(mkdtemp(tmpl) != nullptr);
  const std::string dir = tmpl;
  {
    lb::Checkpointer c;
    lb::CheckpointerConfig cc;
    cc.dir = dir + "/state";
    std::string err;
    REQUIRE(c.start(cc, err));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const long v0 = voluntary_switches("qf-checkpoint");
    REQUIRE(v0 >= 0);
    std::this_thread::sleep_for(kIdle);
    const long v1 = voluntary_switches("qf-checkpoint");
    CHECK(v1 - v0 <= kMaxIdleSwitches);
    const auto t0 = std::chrono::steady_clock::now();
    c.stop();
    CHECK(std::chrono::steady_clock::now() - t0 < std::chrono::milliseconds(500));
    CHECK(c.written() == 0);
  }
  std::remove((dir + "/state").c_str());
  std::remove(dir.c_str());
}
