// Checkpoint files and the periodic writer (platform/linux): atomic replace,
// leftover temp files ignored, refusals moved aside with a reason, clear
// errors for a directory the daemon may not write, the start-up decision.
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

#include "qfusion/core/engine.hpp"
#include "qfusion/linux/checkpoint_file.hpp"
#include "qfusion/linux/checkpointer.hpp"

namespace lb = qfusion::linux_backend;
namespace core = qfusion::core;
namespace hal = qfusion::hal;

namespace {

class NullSink : public hal::OutputSink {
 public:
  void on_fused(const hal::FusedOutput&) override {}
  void on_shot(const hal::ShotStatus&) override {}
};

struct TempDir {
  std::string path;
  TempDir() {
    char t[] = "/tmp/qfusion-ckpt-XXXXXX";
    REQUIRE(mkdtemp(t) != nullptr);
    path = t;
  }
  ~TempDir() { std::system(("rm -rf '" + path + "'").c_str()); }
};

bool exists(const std::string& p) {
  struct stat st{};
  return ::stat(p.c_str(), &st) == 0;
}

void write_bytes(const std::string& p, const std::string& bytes) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f << bytes;
}

std::string read_bytes(const std::string& p) {
  std::string out;
  const int fd = ::open(p.c_str(), O_RDONLY);
  if (fd < 0) return out;
  char buf[4096];
  ssize_t n = 0;
  while ((n = ::read(fd, buf, sizeof buf)) > 0) out.append(buf, static_cast<std::size_t>(n));
  ::close(fd);
  return out;
}

core::EngineSnapshot snap_of(const core::EngineConfig& cfg, std::uint64_t seq, double bias) {
  NullSink sink;
  core::Engine e(cfg, sink);
  core::BiasFilter::Vec x;
  x << bias, 0.0, 0.0;
  core::BiasFilter::Mat P = core::BiasFilter::Mat::Zero();
  P(0, 0) = 1e-8;
  P(1, 1) = 1e-7;
  e.restore_filter(x, P);
  core::EngineSnapshot s;
  e.snapshot(s);
  s.sequence = seq;
  s.wall_ns = lb::wall_now_ns() - 2'000'000'000;  // taken 2 s ago
  return s;
}

}  // namespace

TEST_CASE("a checkpoint file is replaced atomically and leaves no temp file", "[checkpoint][file]") {
  TempDir d;
  const core::EngineConfig cfg;
  std::string err;
  REQUIRE(lb::write_checkpoint_file(d.path, snap_of(cfg, 1, 1e-3), err));
  CHECK_FALSE(exists(lb::checkpoint_tmp_path(d.path)));
  const std::string first = read_bytes(lb::checkpoint_path(d.path));
  CHECK(first.size() == core::kCheckpointSize);
  REQUIRE(lb::write_checkpoint_file(d.path, snap_of(cfg, 2, 2e-3), err));
  const lb::LoadedCheckpoint l = lb::read_checkpoint_file(lb::checkpoint_path(d.path));
  REQUIRE(l.result == lb::LoadedCheckpoint::Result::Ok);
  CHECK(l.snap.sequence == 2u);
  CHECK(l.snap.x[0] == 2e-3);
  struct stat st{};
  REQUIRE(::stat(lb::checkpoint_path(d.path).c_str(), &st) == 0);
  CHECK((st.st_mode & 0777) == 0640);
}

TEST_CASE("a leftover temp file (a crash mid-write) is ignored and then replaced", "[checkpoint][file]") {
  TempDir d;
  const core::EngineConfig cfg;
  std::string err;
  REQUIRE(lb::write_checkpoint_file(d.path, snap_of(cfg, 5, 1e-3), err));
  // What a kill between write() and rename() leaves: half a new checkpoint.
  write_bytes(lb::checkpoint_tmp_path(d.path), read_bytes(lb::checkpoint_path(d.path)).substr(0, 100));
  lb::LoadedCheckpoint l = lb::read_checkpoint_file(lb::checkpoint_path(d.path));
  REQUIRE(l.result == lb::LoadedCheckpoint::Result::Ok);
  CHECK(l.snap.sequence == 5u);
  // And a leftover temp file that is bigger than a checkpoint is truncated.
  write_bytes(lb::checkpoint_tmp_path(d.path), std::string(4096, 'x'));
  REQUIRE(lb::write_checkpoint_file(d.path, snap_of(cfg, 6, 1e-3), err));
  CHECK_FALSE(exists(lb::checkpoint_tmp_path(d.path)));
  l = lb::read_checkpoint_file(lb::checkpoint_path(d.path));
  REQUIRE(l.result == lb::LoadedCheckpoint::Result::Ok);
  CHECK(l.snap.sequence == 6u);
}

TEST_CASE("missing, truncated, foreign and oversized files are told apart", "[checkpoint][file]") {
  TempDir d;
  const std::string p = lb::checkpoint_path(d.path);
  CHECK(lb::read_checkpoint_file(p).result == lb::LoadedCheckpoint::Result::Missing);
  std::string err;
  REQUIRE(lb::write_checkpoint_file(d.path, snap_of(core::EngineConfig{}, 1, 1e-3), err));
  const std::string good = read_bytes(p);
  write_bytes(p, good.substr(0, good.size() - 1));
  lb::LoadedCheckpoint l = lb::read_checkpoint_file(p);
  CHECK(l.result == lb::LoadedCheckpoint::Result::Invalid);
  CHECK(l.status == core::CheckpointStatus::Truncated);
  CHECK(l.error.find("truncated") != std::string::npos);
  write_bytes(p, good + "x");
  CHECK(lb::read_checkpoint_file(p).status == core::CheckpointStatus::TooLong);
  write_bytes(p, "[paths]\nstate_dir = \"x\"\n");
  CHECK(lb::read_checkpoint_file(p).status == core::CheckpointStatus::BadMagic);
  std::string flipped = good;
  flipped[100] = static_cast<char>(flipped[100] ^ 0x10);
  write_bytes(p, flipped);
  CHECK(lb::read_checkpoint_file(p).status == core::CheckpointStatus::BadCrc);
  // A directory in its place cannot be read: unreadable, not "missing".
  ::unlink(p.c_str());
  REQUIRE(::mkdir(p.c_str(), 0700) == 0);
  CHECK(lb::read_checkpoint_file(p).result == lb::LoadedCheckpoint::Result::Unreadable);
}

TEST_CASE("writing where the user may not write fails with a clear error", "[checkpoint][file]") {
  // The tests run as root, which may write anywhere: the write is tried in
  // a child that has become nobody, in a root-owned 0755 directory.
  TempDir d;
  REQUIRE(::chmod(d.path.c_str(), 0755) == 0);
  int fds[2];
  REQUIRE(::pipe(fds) == 0);
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    ::close(fds[0]);
    if (::geteuid() == 0 && (::setresgid(65534, 65534, 65534) != 0 || ::setresuid(65534, 65534, 65534) != 0)) _exit(3);
    std::string err;
    const bool ok = lb::write_checkpoint_file(d.path, core::EngineSnapshot{}, err);
    lb::Checkpointer c;
    lb::CheckpointerConfig cc;
    cc.dir = d.path;
    std::string err2;
    const bool started = c.start(cc, err2);
    const std::string both = err + "\n" + err2;
    if (::write(fds[1], both.data(), both.size()) < 0) _exit(4);
    _exit(ok || started ? 1 : 0);
  }
  ::close(fds[1]);
  char buf[1024] = {};
  const ssize_t n = ::read(fds[0], buf, sizeof buf - 1);
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
  const std::string msg(buf, n > 0 ? static_cast<std::size_t>(n) : 0u);
  INFO(msg);
  CHECK(msg.find("cannot create " + lb::checkpoint_tmp_path(d.path) + ": Permission denied") != std::string::npos);
  CHECK(msg.find("paths.state_dir " + d.path + ": not writable by this user") != std::string::npos);
  CHECK_FALSE(exists(lb::checkpoint_path(d.path)));

  // A state directory below a regular file cannot even be created.
  lb::Checkpointer c;
  lb::CheckpointerConfig cc;
  write_bytes(d.path + "/file", "x");
  cc.dir = d.path + "/file/state";
  std::string err;
  CHECK_FALSE(c.start(cc, err));
  CHECK(err.find("cannot create: Not a directory") != std::string::npos);
}

TEST_CASE("the start-up decision: resume, or refuse with the reason", "[checkpoint][file]") {
  core::EngineConfig cfg;
  const std::string p = "/state/checkpoint";
  const std::int64_t now = lb::wall_now_ns();
  lb::LoadedCheckpoint l;
  l.result = lb::LoadedCheckpoint::Result::Missing;
  lb::ResumeDecision d = lb::decide_resume(l, p, cfg, now, 3600.0);
  CHECK_FALSE(d.resume);
  CHECK_FALSE(d.move_aside);
  CHECK(d.message.find("starting fresh") != std::string::npos);

  l.result = lb::LoadedCheckpoint::Result::Invalid;
  l.error = p + ": CRC-32 mismatch (damaged)";
  d = lb::decide_resume(l, p, cfg, now, 3600.0);
  CHECK_FALSE(d.resume);
  CHECK(d.move_aside);
  CHECK(d.message.find("CRC-32 mismatch") != std::string::npos);

  l.result = lb::LoadedCheckpoint::Result::Ok;
  l.snap = snap_of(cfg, 9, 1.5e-3);
  // Exactly 2 s before `now`: snap_of's own clock read comes later (under
  // qemu-user, milliseconds later), which printed "age 1.998 s".
  l.snap.wall_ns = now - 2'000'000'000;
  d = lb::decide_resume(l, p, cfg, now, 3600.0);
  CHECK(d.resume);
  CHECK(d.age_s == Approx(2.0).margin(0.5));
  CHECK(d.outage_s == d.age_s);
  CHECK(d.message.find("resumed from checkpoint /state/checkpoint: age 2.") != std::string::npos);
  CHECK(d.message.find("bias 1.500000e-03") != std::string::npos);
  CHECK(d.message.find("checkpoint #9") != std::string::npos);

  d = lb::decide_resume(l, p, cfg, now, 1.0);  // older than the max age
  CHECK_FALSE(d.resume);
  CHECK(d.move_aside);
  CHECK(d.message.find("older than paths.checkpoint_max_age_s = 1") != std::string::npos);

  d = lb::decide_resume(l, p, cfg, l.snap.wall_ns - 5'000'000'000, 3600.0);  // clock stepped back
  CHECK_FALSE(d.resume);
  CHECK(d.message.find("from the future (5.000 s ahead") != std::string::npos);

  core::EngineConfig other = cfg;
  other.atom.half_interrogation_s = 5e-3;
  d = lb::decide_resume(l, p, other, now, 3600.0);
  CHECK_FALSE(d.resume);
  CHECK(d.move_aside);
  CHECK(d.message.find("another configuration: engine.atom.half_interrogation_s = 0.001 in the checkpoint, "
                       "0.005 configured") != std::string::npos);
}

TEST_CASE("the writer thread checkpoints once per period and at finish, and a restart resumes", "[checkpoint][file]") {
  TempDir d;
  core::EngineConfig cfg;
  NullSink sink;
  core::Engine e(cfg, sink);
  core::BiasFilter::Vec x;
  x << 3e-3, -1e-4, 0.0;
  e.restore_filter(x, e.filter().covariance());
  lb::Checkpointer c;
  lb::CheckpointerConfig cc;
  cc.dir = d.path + "/state";  // created by start()
  cc.period_s = 1.0;
  std::string err;
  REQUIRE(c.start(cc, err));
  CHECK(c.resume(e).find("no checkpoint at") != std::string::npos);
  // Engine time of the loop: 10.5 s of polls every 10 ms -> 10 periods.
  const std::int64_t t0 = 5'000'000'000;
  for (std::int64_t t = t0; t <= t0 + 10'500'000'000; t += 10'000'000) c.poll(e, t);
  CHECK(c.submitted() == 10u);
  c.finish(e);
  CHECK(c.submitted() == 11u);
  CHECK(c.failed() == 0u);
  CHECK(c.written() >= 1u);  // only the newest of a burst need be written
  CHECK(c.written() <= 11u);
  CHECK(c.written() + c.dropped() <= 11u);
  const lb::LoadedCheckpoint l = lb::read_checkpoint_file(lb::checkpoint_path(cc.dir));
  REQUIRE(l.result == lb::LoadedCheckpoint::Result::Ok);
  CHECK(l.snap.sequence == 11u);  // the last one is always on disk after finish()

  core::Engine e2(cfg, sink);
  lb::Checkpointer c2;
  REQUIRE(c2.start(cc, err));
  const std::string msg = c2.resume(e2);
  CHECK(msg.find("resumed from checkpoint") != std::string::npos);
  CHECK(c2.resumed());
  CHECK(e2.filter().bias() == Approx(3e-3 - 1e-4).epsilon(1e-3));  // GM part decays over the short outage
  c2.stop();

  // An incompatible configuration: refused, moved aside, engine fresh.
  core::EngineConfig paper = core::paper_config();
  core::Engine e3(paper, sink);
  lb::Checkpointer c3;
  REQUIRE(c3.start(cc, err));
  const std::string m3 = c3.resume(e3);
  CHECK(m3.find("checkpoint refused") != std::string::npos);
  CHECK(m3.find("engine.mode") != std::string::npos);
  CHECK(m3.find("moved aside to " + lb::checkpoint_path(cc.dir) + ".bad") != std::string::npos);
  CHECK_FALSE(c3.resumed());
  CHECK(e3.filter().bias() == 0.0);
  CHECK(exists(lb::checkpoint_path(cc.dir) + ".bad"));
  CHECK_FALSE(exists(lb::checkpoint_path(cc.dir)));
}

TEST_CASE("the test-only writer hooks come from the environment and malformed values are refused",
          "[checkpoint][file]") {
  struct Env {  // restores the environment whatever happens
    ~Env() {
      ::unsetenv("QFUSION_TEST_CHECKPOINT_STEP_DELAY_MS");
      ::unsetenv("QFUSION_TEST_CHECKPOINT_TRACE");
    }
  } env;
  lb::CheckpointerTestHooks h;
  std::string err;
  ::unsetenv("QFUSION_TEST_CHECKPOINT_STEP_DELAY_MS");
  ::unsetenv("QFUSION_TEST_CHECKPOINT_TRACE");
  REQUIRE(lb::checkpointer_test_hooks_from_env(h, err));
  CHECK(h.step_delay_ms == 0);  // production: no delay, no trace
  CHECK_FALSE(h.trace);

  ::setenv("QFUSION_TEST_CHECKPOINT_STEP_DELAY_MS", "40", 1);
  ::setenv("QFUSION_TEST_CHECKPOINT_TRACE", "1", 1);
  REQUIRE(lb::checkpointer_test_hooks_from_env(h, err));
  CHECK(h.step_delay_ms == 40);
  CHECK(h.trace);

  for (const char* bad : {"-1", "1001", "5ms", "x", "99999999999999999999"}) {
    ::setenv("QFUSION_TEST_CHECKPOINT_STEP_DELAY_MS", bad, 1);
    err.clear();
    CHECK_FALSE(lb::checkpointer_test_hooks_from_env(h, err));
    CHECK(err.find("QFUSION_TEST_CHECKPOINT_STEP_DELAY_MS") != std::string::npos);
  }
  ::setenv("QFUSION_TEST_CHECKPOINT_STEP_DELAY_MS", "0", 1);
  ::setenv("QFUSION_TEST_CHECKPOINT_TRACE", "yes", 1);
  CHECK_FALSE(lb::checkpointer_test_hooks_from_env(h, err));
  CHECK(err.find("QFUSION_TEST_CHECKPOINT_TRACE") != std::string::npos);

  // A malformed value stops the writer from starting, with the message.
  lb::Checkpointer c;
  lb::CheckpointerConfig cc;
  cc.dir = "/tmp";
  err.clear();
  CHECK_FALSE(c.start(cc, err));
  CHECK(err.find("QFUSION_TEST_CHECKPOINT_TRACE") != std::string::npos);
}
