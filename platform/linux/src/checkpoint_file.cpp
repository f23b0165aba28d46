#include "qfusion/linux/checkpoint_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace qfusion::linux_backend {
namespace {

std::string syserr(const std::string& what) { return what + ": " + std::strerror(errno); }

bool write_all(int fd, const std::uint8_t* p, std::size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

void test_pause(int ms) {
  if (ms <= 0) return;
  timespec ts{};
  ts.tv_sec = ms / 1000;
  ts.tv_nsec = static_cast<long>(ms % 1000) * 1'000'000;
  while (::nanosleep(&ts, &ts) != 0 && errno == EINTR) {
  }
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

}  // namespace

std::string checkpoint_path(const std::string& dir) { return dir + "/checkpoint"; }
std::string checkpoint_tmp_path(const std::string& dir) { return dir + "/checkpoint.tmp"; }

std::int64_t wall_now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

bool write_checkpoint_file(const std::string& dir, const core::EngineSnapshot& s, std::string& error,
                           int step_delay_ms) {
  std::uint8_t buf[core::kCheckpointSize];
  if (!core::encode_checkpoint(s, buf, sizeof buf)) {
    error = "checkpoint encoding failed";
    return false;
  }
  const std::string tmp = checkpoint_tmp_path(dir), dst = checkpoint_path(dir);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0640);
  if (fd < 0) {
    error = syserr("cannot create " + tmp);
    return false;
  }
  if (!write_all(fd, buf, sizeof buf)) {
    error = syserr("write " + tmp);
    ::close(fd);
    return false;
  }
  test_pause(step_delay_ms);
  if (::fsync(fd) != 0) {
    error = syserr("fsync " + tmp);
    ::close(fd);
    return false;
  }
  if (::close(fd) != 0) {
    error = syserr("close " + tmp);
    return false;
  }
  test_pause(step_delay_ms);
  if (::rename(tmp.c_str(), dst.c_str()) != 0) {
    error = syserr("rename " + tmp + " -> " + dst);
    return false;
  }
  test_pause(step_delay_ms);
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0) {
    error = syserr("open directory " + dir);
    return false;
  }
  const bool synced = ::fsync(dfd) == 0;
  if (!synced) error = syserr("fsync directory " + dir);
  ::close(dfd);
  return synced;
}

LoadedCheckpoint read_checkpoint_file(const std::string& path) {
  LoadedCheckpoint l;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
  if (fd < 0) {
    l.result = errno == ENOENT ? LoadedCheckpoint::Result::Missing : LoadedCheckpoint::Result::Unreadable;
    l.error = syserr("cannot open " + path);
    return l;
  }
  // One byte more than a checkpoint, so a longer file is seen as such.
  std::uint8_t buf[core::kCheckpointSize + 1];
  std::size_t n = 0;
  while (n < sizeof buf) {
    const ssize_t r = ::read(fd, buf + n, sizeof buf - n);
    if (r < 0) {
      if (errno == EINTR) continue;
      l.result = LoadedCheckpoint::Result::Unreadable;
      l.error = syserr("read " + path);
      ::close(fd);
      return l;
    }
    if (r == 0) break;
    n += static_cast<std::size_t>(r);
  }
  ::close(fd);
  l.status = core::decode_checkpoint(buf, n, l.snap);
  if (l.status == core::CheckpointStatus::Ok) {
    l.result = LoadedCheckpoint::Result::Ok;
  } else {
    l.result = LoadedCheckpoint::Result::Invalid;
    l.error = path + ": " + core::to_string(l.status) + " (" + std::to_string(n) + (n > core::kCheckpointSize ? "+" : "") +
              " bytes)";
  }
  return l;
}

bool move_aside(const std::string& path, std::string& moved_to, std::string& error) {
  moved_to = path + ".bad";
  if (::rename(path.c_str(), moved_to.c_str()) != 0) {
    error = syserr("rename " + path + " -> " + moved_to);
    return false;
  }
  return true;
}

ResumeDecision decide_resume(const LoadedCheckpoint& l, const std::string& path, const core::EngineConfig& cfg,
                             std::int64_t wall_now, double max_age_s) {
  ResumeDecision d;
  using R = LoadedCheckpoint::Result;
  if (l.result == R::Missing) {
    d.message = "no checkpoint at " + path + ": starting fresh";
    return d;
  }
  if (l.result == R::Unreadable) {
    d.message = "checkpoint refused: " + l.error + "; starting fresh";
    return d;
  }
  d.move_aside = true;
  if (l.result == R::Invalid) {
    d.message = "checkpoint refused: " + l.error + "; starting fresh";
    return d;
  }
  const core::CheckpointCompat c = core::check_compatible(l.snap, cfg);
  if (!c.ok) {
    d.message = "checkpoint refused: " + path + " was written for another configuration: " + c.field + " = " +
                fmt("%.9g", c.checkpoint_value) + " in the checkpoint, " + fmt("%.9g", c.config_value) +
                " configured; starting fresh";
    return d;
  }
  d.age_s = static_cast<double>(wall_now - l.snap.wall_ns) * 1e-9;
  if (l.snap.wall_ns > wall_now) {
    d.message = "checkpoint refused: " + path + " is from the future (" + fmt("%.3f", -d.age_s) +
                " s ahead of CLOCK_REALTIME: was the clock stepped back?); starting fresh";
    return d;
  }
  if (d.age_s > max_age_s) {
    d.message = "checkpoint refused: " + path + " is " + fmt("%.0f", d.age_s) + " s old, older than " +
                "paths.checkpoint_max_age_s = " + fmt("%.0f", max_age_s) + "; starting fresh";
    return d;
  }
  d.resume = true;
  d.move_aside = false;
  d.outage_s = d.age_s;  // <= max_age_s: the cap
  const double b = l.snap.x[0] + l.snap.x[1];
  const double var_b = l.snap.P[0] + 2.0 * l.snap.P[1] + l.snap.P[4];
  d.message = "resumed from checkpoint " + path + ": age " + fmt("%.3f", d.age_s) + " s, bias " + fmt("%.6e", b) +
              " m/s^2 (sigma " + fmt("%.2e", std::sqrt(var_b > 0.0 ? var_b : 0.0)) + " before the outage), scale " +
              fmt("%.3e", l.snap.x[2]) + ", fringe " + std::to_string(l.snap.last_fringe) + ", " +
              std::to_string(l.snap.shots_accepted) + " shots behind it, checkpoint #" +
              std::to_string(l.snap.sequence);
  return d;
}

std::string describe(const core::EngineSnapshot& s) {
  char b[1024];
  const double var_b = s.P[0] + 2.0 * s.P[1] + s.P[4];
  std::snprintf(b, sizeof b,
                "format_version %u\nsize_bytes %zu\nsequence %llu\nwall_ns %lld\nengine_t_ns %lld\n"
                "config_hash 0x%016llx\nmode %s\nestimate_scale_factor %d\nchannels %d\n"
                "half_interrogation_s %.17g\nwavelength_m %.17g\n"
                "bias_const %.9e\nbias_gm %.9e\nscale_factor %.9e\nbias %.9e\nbias_sigma %.3e\n"
                "P %.6e %.6e %.6e / %.6e %.6e %.6e / %.6e %.6e %.6e\n"
                "filter_started %d\nfilter_t_ns %lld\nhave_accepted_shot %d\nlast_fringe %d\nshots_accepted %llu\n"
                "pending_shots %d\n",
                core::kCheckpointVersion, core::kCheckpointSize, static_cast<unsigned long long>(s.sequence),
                static_cast<long long>(s.wall_ns), static_cast<long long>(s.engine_t_ns),
                static_cast<unsigned long long>(s.config_hash), s.identity.mode == 0 ? "paper" : "qfusion",
                s.identity.estimate_scale_factor, s.identity.channels, s.identity.half_interrogation_s,
                s.identity.wavelength_m, s.x[0], s.x[1], s.x[2], s.x[0] + s.x[1], std::sqrt(var_b > 0 ? var_b : 0.0),
                s.P[0], s.P[1], s.P[2], s.P[3], s.P[4], s.P[5], s.P[6], s.P[7], s.P[8], s.filter_started,
                static_cast<long long>(s.filter_t_ns), s.have_accepted_shot, s.last_fringe,
                static_cast<unsigned long long>(s.shots_accepted), s.pending_shots);
  std::string out = b;
  out += "estimate_fringe " + std::to_string(s.identity.estimate_fringe) + "\n";
  for (int ch = 0; s.identity.estimate_fringe != 0 && ch < s.identity.channels && ch < core::kMaxChannels; ++ch) {
    const core::FringeSnapshot& f = s.fringe[ch];
    std::snprintf(b, sizeof b,
                  "fringe%d offset %.6f contrast %.6f sigma_offset %.3e sigma_contrast %.3e "
                  "rates %.3e %.3e started %d t_s %.6f\n",
                  ch, f.offset, f.contrast, std::sqrt(f.var_offset > 0 ? f.var_offset : 0.0),
                  std::sqrt(f.var_contrast > 0 ? f.var_contrast : 0.0), f.x[2], f.x[3], f.started, f.t_s);
    out += b;
  }
  const auto jitter = [&b](const char* name, const core::JitterSnapshot& j) {
    std::snprintf(b, sizeof b, "%s_jitter n %d mean_s %.9e var_s2 %.6e\n", name, j.n, j.mean_s, j.var_s2);
    return std::string(b);
  };
  out += jitter("classical", s.classical_jitter) + jitter("trigger", s.trigger_jitter);
  return out;
}

}  // namespace qfusion::linux_backend
