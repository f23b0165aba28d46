#include "qfusion/monitor/screen_layout.hpp"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <limits>

#include "qfusion/core/counters.hpp"
#include "qfusion/monitor/flag_names.hpp"

namespace qfusion::monitor {

namespace {

std::string fmt(const char* f, ...) __attribute__((format(printf, 1, 2)));
std::string fmt(const char* f, ...) {
  char buf[512];
  va_list ap;
  va_start(ap, f);
  std::vsnprintf(buf, sizeof buf, f, ap);
  va_end(ap);
  return buf;
}

unsigned long long ull(std::uint64_t v) { return static_cast<unsigned long long>(v); }

const char* decision_name(int d) { return core::to_string(static_cast<hal::ShotDecision>(d)); }

// Two text columns side by side: left padded to `width`.
std::string beside(const std::string& left, const std::string& right, std::size_t width) {
  std::string l = left.substr(0, width);
  l.resize(width, ' ');
  return l + right;
}

// The trace: the newest fused accelerations, one column per bucket of
// samples (their mean), scaled to the rows between the min and max shown.
void trace_lines(const MonitorState& s, int cols, int rows, std::vector<std::string>& out) {
  const int label = 12;
  const int width = std::max(1, cols - label);
  const std::size_t n = s.trace.size();
  if (rows <= 0) return;
  if (n == 0) {
    out.push_back("trace: no fused frame yet");
    for (int r = 1; r < rows; ++r) out.emplace_back();
    return;
  }
  const std::size_t columns = std::min<std::size_t>(static_cast<std::size_t>(width), n);
  std::vector<double> col(columns, 0.0);
  for (std::size_t c = 0; c < columns; ++c) {
    const std::size_t a = c * n / columns, b = (c + 1) * n / columns;
    double sum = 0.0;
    std::size_t k = 0;
    for (std::size_t i = a; i < b; ++i) {
      if (std::isfinite(s.trace.at(i).accel)) {
        sum += s.trace.at(i).accel;
        ++k;
      }
    }
    col[c] = k > 0 ? sum / static_cast<double>(k) : std::numeric_limits<double>::quiet_NaN();
  }
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (double v : col) {
    if (std::isfinite(v)) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  }
  if (!std::isfinite(lo)) lo = hi = 0.0;
  if (hi - lo < 1e-9) {
    lo -= 1e-6;
    hi += 1e-6;
  }
  std::vector<std::string> grid(static_cast<std::size_t>(rows), std::string(columns, ' '));
  for (std::size_t c = 0; c < columns; ++c) {
    if (!std::isfinite(col[c])) continue;
    const int r = static_cast<int>(std::lround((hi - col[c]) / (hi - lo) * (rows - 1)));
    grid[static_cast<std::size_t>(std::clamp(r, 0, rows - 1))][c] = '*';
  }
  for (int r = 0; r < rows; ++r) {
    std::string lab(static_cast<std::size_t>(label), ' ');
    if (r == 0) lab = fmt("%+11.6f ", hi);
    if (r == rows - 1) lab = fmt("%+11.6f ", lo);
    out.push_back(lab + grid[static_cast<std::size_t>(r)]);
  }
}

}  // namespace

std::vector<std::string> screen_lines(const MonitorState& s, const ScreenInfo& info, int cols, int rows) {
  std::vector<std::string> out;
  if (cols < kMinColumns || rows < kMinRows) {
    out.push_back(fmt("terminal too small: %dx%d, qfusion-monitor needs %dx%d (q quits)", cols, rows, kMinColumns,
                      kMinRows));
  } else {
    const auto& c = s.counts;
    std::string state = info.stale ? "STALE" : "LIVE";
    if (info.recording) {
      state += info.paused ? "  PAUSED" : "";
      state += info.ended ? "  END OF LOG" : "";
    }
    out.push_back(fmt("qfusion-monitor  %s%s  %s", info.source.c_str(),
                      info.recording ? fmt("  speed x%g", info.speed).c_str() : "", state.c_str()));
    out.push_back(fmt("frames %llu  fused %llu  status frames %llu  sets %llu  last frame %.2f s ago",
                      ull(c.frames), ull(c.fused), ull(c.status_frames), ull(c.status_sets),
                      static_cast<double>(info.age_ns) * 1e-9));
    out.push_back(fmt("bad frames %llu (fused %llu, status %llu, broken sets %llu)  fused gaps %llu  other ids %llu"
                      "  source errors %llu",
                      ull(c.bad_total()), ull(c.bad_fused), ull(c.bad_status), ull(c.broken_sets), ull(c.fused_gaps),
                      ull(c.other_ids), ull(info.source_errors)));
    out.emplace_back();
    if (s.have_fused) {
      const auto& f = s.last_fused;
      out.push_back(fmt("fused   accel %+.6f m/s^2  sigma %.6f m/s^2", f.accel, f.accel_sigma));
      out.push_back(fmt("        flags 0x%02x %s", f.flags, fused_flag_names(f.flags).c_str()));
    } else {
      out.push_back("fused   no frame yet");
      out.emplace_back();
    }
    // Navigation (velocity, position) has its own frame once the protocol
    // carries one; its line goes here.
    if (s.have_status) {
      const auto& st = s.last_status;
      out.push_back(fmt("status  health 0x%04x %s", st.health_flags, health_flag_names(st.health_flags).c_str()));
      out.push_back(fmt("        bias %+.9f m/s^2  sigma %.9f m/s^2  scale %+.8f", st.bias, st.bias_sigma,
                        st.scale_factor));
      out.push_back(fmt("        faults: classical %u  trigger %u  readout %u  shots rejected %u", st.classical_faults,
                        st.trigger_faults, st.readout_faults, st.shots_rejected));
    } else {
      out.push_back("status  no complete set yet");
      out.emplace_back();
      out.emplace_back();
    }
    out.emplace_back();
    // Decisions (left) beside the last shots (right), newest first.
    std::vector<std::string> left{"decisions"}, right{"last shots   fringe  decision          p_wrong   margin"};
    for (int d = 0; d < kDecisionCount; ++d) left.push_back(fmt("  %-16s %6llu", decision_name(d), ull(c.decisions[d])));
    for (std::size_t i = 0; i < s.shots.size(); ++i) {
      const auto& sh = s.shots.at(s.shots.size() - 1 - i);
      // PWrong's top code (255) stands for p_wrong <= 10^-63.75, read back as 0.
      const std::string p = sh.p_wrong > 0.0 ? fmt("%8.1e", sh.p_wrong) : std::string("  <1e-63");
      right.push_back(fmt("  #%-2u %12d  %-16s %s  %6.1f", sh.counter, sh.fringe, core::to_string(sh.decision),
                          p.c_str(), sh.margin));
    }
    const std::size_t block = std::max(left.size(), right.size());
    for (std::size_t i = 0; i < block; ++i)
      out.push_back(beside(i < left.size() ? left[i] : "", i < right.size() ? right[i] : "", 28));
    const int footer = 1;
    const int trace_rows = rows - static_cast<int>(out.size()) - footer - 1;
    out.push_back(fmt("fused accel, last %zu frames [m/s^2]", s.trace.size()));
    trace_lines(s, cols, trace_rows, out);
    while (static_cast<int>(out.size()) < rows - footer) out.emplace_back();
    out.resize(static_cast<std::size_t>(rows - footer));
    out.push_back(info.recording ? "q quit  space pause/resume" : "q quit");
  }
  for (auto& l : out)
    if (static_cast<int>(l.size()) > cols) l.resize(static_cast<std::size_t>(cols));
  out.resize(static_cast<std::size_t>(std::max(rows, 0)));
  return out;
}

std::string snapshot_text(const MonitorState& s, const ScreenInfo& info) {
  const auto& c = s.counts;
  std::string t;
  t += fmt("source %s\n", info.source.c_str());
  t += fmt("frames %llu\nfused %llu\nstatus_frames %llu\nstatus_sets %llu\n", ull(c.frames), ull(c.fused),
           ull(c.status_frames), ull(c.status_sets));
  t += fmt("bad_fused %llu\nbad_status %llu\nbroken_sets %llu\nfused_gaps %llu\nother_ids %llu\nsource_errors %llu\n",
           ull(c.bad_fused), ull(c.bad_status), ull(c.broken_sets), ull(c.fused_gaps), ull(c.other_ids),
           ull(info.source_errors));
  for (int d = 0; d < kDecisionCount; ++d) t += fmt("decision %s %llu\n", decision_name(d), ull(c.decisions[d]));
  if (s.have_fused)
    t += fmt("accel %.6f\naccel_sigma %.6f\nfused_flags 0x%02x\n", s.last_fused.accel, s.last_fused.accel_sigma,
             s.last_fused.flags);
  if (s.have_status) {
    const auto& st = s.last_status;
    t += fmt("health_flags 0x%04x\nbias %.9f\nbias_sigma %.9f\nscale_factor %.8f\nfringe %d\nshots_rejected %u\n",
             st.health_flags, st.bias, st.bias_sigma, st.scale_factor, st.fringe, st.shots_rejected);
  }
  t += fmt("age_s %.3f\nstale %d\n", static_cast<double>(info.age_ns) * 1e-9, info.stale ? 1 : 0);
  return t;
}

}  // namespace qfusion::monitor
