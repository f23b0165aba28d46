// The write-path policy of qfusiond: paths resolve through ".." and
// symlinks (a not-yet-existing path through its existing parent) and must
// land inside a write root.
#include <catch2/catch.hpp>

#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <string>

#include "qfusion/linux/path_policy.hpp"
#include "qfusion/linux/privileges.hpp"

#include <sys/capability.h>

namespace lb = qfusion::linux_backend;

namespace {

struct Tree {
  std::string root;  // canonical
  Tree() {
    char t[] = "/tmp/qfusion-paths-XXXXXX";
    REQUIRE(mkdtemp(t) != nullptr);
    char real[4096];
    REQUIRE(realpath(t, real) != nullptr);
    root = real;
    REQUIRE(::mkdir((root + "/state").c_str(), 0755) == 0);
    REQUIRE(::mkdir((root + "/state/rec").c_str(), 0755) == 0);
    REQUIRE(::mkdir((root + "/logs").c_str(), 0755) == 0);
    REQUIRE(::mkdir((root + "/elsewhere").c_str(), 0755) == 0);
    // state/escape -> ../elsewhere (a symlink out), state/inner -> rec (stays in)
    REQUIRE(::symlink("../elsewhere", (root + "/state/escape").c_str()) == 0);
    REQUIRE(::symlink("rec", (root + "/state/inner").c_str()) == 0);
    REQUIRE(::symlink("/nonexistent/target", (root + "/state/dangling").c_str()) == 0);
    // link-to-state -> state (the root itself named through a symlink)
    REQUIRE(::symlink("state", (root + "/link-to-state").c_str()) == 0);
  }
  ~Tree() { std::system(("rm -rf '" + root + "'").c_str()); }
};

std::string resolved(const std::string& p) {
  std::string out, err;
  REQUIRE(lb::resolve_path(p, out, err));
  return out;
}

}  // namespace

TEST_CASE("paths resolve through '..', '.', symlinks and missing components", "[paths]") {
  Tree t;
  const std::string r = t.root;
  CHECK(resolved(r + "/state/./rec/") == r + "/state/rec");
  CHECK(resolved(r + "/state/rec/../../logs") == r + "/logs");
  CHECK(resolved(r + "/state/escape/x") == r + "/elsewhere/x");
  CHECK(resolved(r + "/state/inner/run1") == r + "/state/rec/run1");
  CHECK(resolved(r + "/link-to-state/new/deeper/file") == r + "/state/new/deeper/file");
  // Missing components, then ".." back into existing ground, then a symlink.
  CHECK(resolved(r + "/state/missing/../escape/y") == r + "/elsewhere/y");
  CHECK(resolved(r + "/state/missing/more/../../../logs/a") == r + "/logs/a");
  CHECK(resolved("/../../") == "/");
  std::string out, err;
  CHECK_FALSE(lb::resolve_path(r + "/state/dangling/x", out, err));
  CHECK(err.find("dangling") != std::string::npos);
  CHECK_FALSE(lb::resolve_path("", out, err));
  // Relative paths are relative to the working directory.
  char cwd[4096];
  REQUIRE(getcwd(cwd, sizeof cwd) != nullptr);
  REQUIRE(chdir((r + "/state").c_str()) == 0);
  CHECK(resolved("rec/x") == r + "/state/rec/x");
  CHECK(resolved("../logs") == r + "/logs");
  REQUIRE(chdir(cwd) == 0);
}

TEST_CASE("path_within compares whole components", "[paths]") {
  CHECK(lb::path_within("/var/lib/qfusion", "/var/lib/qfusion"));
  CHECK(lb::path_within("/var/lib/qfusion/rec", "/var/lib/qfusion"));
  CHECK_FALSE(lb::path_within("/var/lib/qfusion2/rec", "/var/lib/qfusion"));
  CHECK_FALSE(lb::path_within("/var/lib", "/var/lib/qfusion"));
  CHECK(lb::path_within("/anything", "/"));
}

TEST_CASE("the write policy: inside, outside, '..', symlink escape, not yet existing", "[paths]") {
  Tree t;
  const std::string r = t.root;
  lb::WritePolicy p;
  std::string err;
  CHECK(p.unrestricted());
  CHECK(p.check("recording.dir", "/etc/anything", err));  // development: allowed
  CHECK(p.describe().find("development") != std::string::npos);

  REQUIRE(p.add_root("paths.state_dir", r + "/state", err));
  REQUIRE(p.add_root("paths.log_dir", r + "/logs", err));
  REQUIRE(p.add_root("paths.log_dir", "", err));  // empty: ignored
  CHECK_FALSE(p.unrestricted());

  CHECK(p.check("recording.dir", r + "/state/rec", err));
  CHECK(p.check("--stats", r + "/logs/stats.txt", err));               // not yet existing
  CHECK(p.check("--record", r + "/state/new/run/1", err));             // several levels missing
  CHECK(p.check("--record", r + "/state/inner/x", err));               // a symlink that stays inside
  CHECK(p.check("--record", r + "/link-to-state/x", err));             // the root through a symlink
  CHECK(p.check("the checkpoint", r + "/state", err));                 // the root itself

  CHECK_FALSE(p.check("recording.dir", r + "/elsewhere/rec", err));
  CHECK(err.find("recording.dir = " + r + "/elsewhere/rec resolves to " + r + "/elsewhere/rec, outside") !=
        std::string::npos);
  CHECK(err.find("paths.state_dir = " + r + "/state") != std::string::npos);
  CHECK_FALSE(p.check("--stats", r + "/state/../elsewhere/s.txt", err));  // '..'
  CHECK(err.find("resolves to " + r + "/elsewhere/s.txt") != std::string::npos);
  CHECK_FALSE(p.check("--record", r + "/state/escape/rec", err));          // symlink escape
  CHECK(err.find("resolves to " + r + "/elsewhere/rec") != std::string::npos);
  CHECK_FALSE(p.check("--record", r + "/state/missing/../../elsewhere", err));
  CHECK_FALSE(p.check("--record", r + "/state2", err));                    // a prefix is not a parent
  CHECK_FALSE(p.check("--record", r + "/state/dangling/x", err));
  CHECK(err.find("cannot be resolved") != std::string::npos);
}

TEST_CASE("systemd directory lists add every entry as a root", "[paths]") {
  Tree t;
  lb::WritePolicy p;
  std::string err;
  REQUIRE(p.add_root_list("$STATE_DIRECTORY", t.root + "/state:" + t.root + "/logs", err));
  CHECK(p.check("--record", t.root + "/state/a", err));
  CHECK(p.check("--record", t.root + "/logs/a", err));
  CHECK_FALSE(p.check("--record", t.root + "/elsewhere/a", err));
  CHECK(p.describe().find("$STATE_DIRECTORY = " + t.root + "/logs") != std::string::npos);
}

TEST_CASE("the capabilities qfusiond keeps follow the backend and SCHED_FIFO", "[privileges]") {
  CHECK(lb::required_capabilities(false, 0).empty());
  CHECK(lb::required_capabilities(false, 50).empty());  // the sim backend needs none
  CHECK(lb::required_capabilities(true, 0) == std::vector<int>{CAP_NET_RAW});
  CHECK(lb::required_capabilities(true, 10) == std::vector<int>{CAP_NET_RAW, CAP_SYS_NICE});
  CHECK(lb::capability_names({CAP_NET_RAW, CAP_SYS_NICE}) == "cap_net_raw,cap_sys_nice");
  CHECK(lb::capability_names({}) == "none");
  std::vector<int> caps;
  std::string err;
  REQUIRE(lb::parse_capability_names("net_raw,cap_sys_nice", caps, err));
  CHECK(caps == std::vector<int>{CAP_NET_RAW, CAP_SYS_NICE});
  CHECK_FALSE(lb::parse_capability_names("net_raw,flying", caps, err));
  CHECK(err == "unknown capability 'cap_flying'");
}
