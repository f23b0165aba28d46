// qfusion-replay: feeds a recorded session (candump log of the input frames +
// GPIO edge log) through core::Engine offline, in the order the live daemon
// processed it (protocol::Replayer: the same EventAssembler, engine and
// OutputStage as qfusiond), and writes the output frames as a candump log.
// The logs (and --expect's) are streamed a line at a time
// (protocol::RecordingStream), so memory does not grow with the session;
// only logs merged by time that are out of time order are loaded to sort.
//
//   qfusion-replay --config qfusiond.toml --candump can.log --gpio gpio.log
//                  [--out-candump out.log] [--csv fused.csv] [--expect live-out.log]
//                  [--smooth smoothed.csv]
//
// --smooth: after the replay, the whole session smoothed (fixed-interval
// Rauch-Tung-Striebel over the bias filter's steps, sim/include/qfusion/
// smoother), written as one row per fused output (docs/replay.md).
//
// Exit status: 0 ok, 1 --expect mismatch (or --strict and a bad log line),
// 2 bad arguments, configuration or unreadable file, 3 no frame of the
// recording was accepted (empty log, other frame ids than the configuration's,
// not a candump of this bus): nothing was replayed, which a script must not
// take for a pass (as grep exits 1 when nothing matched), 4 --smooth could
// not smooth the session (no accepted shot, a non-finite value) or write it.
#include <CLI/CLI.hpp>

#include <cinttypes>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "load_config.hpp"
#include "replay_expect.hpp"
#include "replay_plot.hpp"
#include "qfusion/config/daemon_config.hpp"
#include "qfusion/core/counters.hpp"
#include "qfusion/pipeline/replay_decimation.hpp"
#include "qfusion/protocol/candump.hpp"
#include "qfusion/protocol/nav_codec.hpp"
#include "qfusion/protocol/recording.hpp"
#include "qfusion/protocol/recording_stream.hpp"
#include "qfusion/protocol/replay.hpp"
#include "qfusion/smoother/rts_smoother.hpp"
#include "qfusion/smoother/smoothed_csv.hpp"

namespace {

using namespace qfusion;

constexpr int kExitNothingReplayed = 3;
constexpr int kExitNotSmoothed = 4;

class CsvSink final : public hal::OutputSink {
 public:
  bool open(const std::string& path, std::string& err) {
    fused_ = std::fopen(path.c_str(), "w");
    const std::string shots = path + ".shots.csv";
    shots_ = std::fopen(shots.c_str(), "w");
    if (fused_ == nullptr || shots_ == nullptr) {
      err = "cannot create " + path + " / " + shots;
      return false;
    }
    std::fputs("t_ns,seq,accel,accel_sigma,bias,scale_factor,velocity,position,fringe,flags\n", fused_);
    std::fputs("t_trigger_ns,seq,decision,channel_mask,branch,fringe,a_prior,a_prior_sigma,a_quantum,"
               "a_quantum_sigma,p_wrong,margin,innovation,bias,bias_sigma,scale_factor\n",
               shots_);
    return true;
  }
  ~CsvSink() override { close(); }
  // False if a write or the close failed (a full disk).
  bool close() {
    bool ok = true;
    for (std::FILE** f : {&fused_, &shots_}) {
      if (*f == nullptr) continue;
      ok = !std::ferror(*f) && ok;
      ok = std::fclose(*f) == 0 && ok;
      *f = nullptr;
    }
    return ok;
  }
  void on_fused(const hal::FusedOutput& o) override {
    std::fprintf(fused_, "%" PRId64 ",%u,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%d,%u\n", o.t, o.seq, o.accel,
                 o.accel_sigma, o.bias, o.scale_factor, o.velocity, o.position, o.fringe, o.flags);
  }
  void on_shot(const hal::ShotStatus& s) override {
    std::fprintf(shots_, "%" PRId64 ",%u,%s,%u,%d,%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                 s.t_trigger, s.seq, core::to_string(s.decision), s.channel_mask, s.branch, s.fringe, s.a_prior,
                 s.a_prior_sigma, s.a_quantum, s.a_quantum_sigma, s.p_wrong, s.margin, s.innovation, s.bias,
                 s.bias_sigma, s.scale_factor);
  }

 private:
  std::FILE* fused_ = nullptr;
  std::FILE* shots_ = nullptr;
};

// Every fused output to --csv (when set) and to the smoother's recorder (when set).
class TeeSink final : public hal::OutputSink {
 public:
  TeeSink(hal::OutputSink* csv, smoother::SessionRecorder* rec) : csv_(csv), rec_(rec) {}
  void on_fused(const hal::FusedOutput& o) override {
    if (csv_ != nullptr) csv_->on_fused(o);
    if (rec_ != nullptr) rec_->on_fused(o);
  }
  void on_shot(const hal::ShotStatus& s) override {
    if (csv_ != nullptr) csv_->on_shot(s);
  }

 private:
  hal::OutputSink* csv_;
  smoother::SessionRecorder* rec_;
};

std::string frame_text(const protocol::CanFrame& f) {
  char buf[protocol::kCandumpLineMax];
  protocol::format_candump_line(buf, sizeof buf, 0, "-", f);
  std::string s(buf);
  const std::size_t sp = s.rfind(' ');
  s = s.substr(sp + 1);
  if (!s.empty() && s.back() == '\n') s.pop_back();
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"qfusion-replay: replay a recorded qfusiond session through the fusion engine"};
  std::string config_path, candump_path, gpio_path, out_path, csv_path, expect_path, iface, smooth_path, plot_path;
  bool strict = false, quiet = false, in_memory = false;
  app.add_option("--config", config_path, "qfusiond configuration (TOML): engine, frame ids, trigger rule")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--candump", candump_path, "Recorded input frames (candump -l format, CLOCK_MONOTONIC stamps)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--gpio", gpio_path, "Recorded GPIO edge log (with health records)")->check(CLI::ExistingFile);
  app.add_option("--out-candump", out_path, "Write the output frames here (candump -l format)");
  app.add_option("--csv", csv_path, "Write the fused outputs to FILE and the shot statuses to FILE.shots.csv");
  app.add_option("--smooth", smooth_path,
                 "After the replay, smooth the whole session (fixed-interval RTS) and write the smoothed series to FILE");
  app.add_option("--expect", expect_path,
                 "Compare the output frames, in order, with this candump log (e.g. the live run's out.log); "
                 "stamps are ignored")
      ->check(CLI::ExistingFile);
  app.add_option("--plot", plot_path,
                 "Draw the session (fused acceleration and sigma, bias, decisions, fringe) into this PNG "
                 "(scripts/plot_session.py, python3-matplotlib; from --csv, or temporary CSVs)");
  app.add_option("--iface", iface, "Interface name written in --out-candump [default: can.interface]");
  app.add_flag("--strict", strict, "Fail (exit 1) if a log line cannot be parsed");
  app.add_flag("-q,--quiet", quiet, "Print only errors");
  // Hidden: the loaded path, the reference the streamed replay is tested
  // against (tests/platform/replay_memory_test.sh).
  app.add_flag("--in-memory", in_memory, "Load the logs into memory before replaying (memory grows with the recording)")
      ->group("");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }

  config::DaemonConfig cfg;
  if (!app::load_config_or_report("qfusion-replay", config_path, cfg)) return 2;
  if (iface.empty()) iface = cfg.can.interface;

  auto report_skipped = [](const std::string& e) { std::fprintf(stderr, "qfusion-replay: skipped: %s\n", e.c_str()); };
  std::string err;
  // The logs are streamed (memory independent of the session's length)
  // unless --in-memory, or a log merged by time is not in time order: then
  // it is loaded and sorted as a whole (RecordingStream::streamable).
  protocol::RecordingStream stream;
  protocol::Recording rec;
  if (!in_memory) {
    if (!stream.open(candump_path, gpio_path, cfg.can.ids, err)) {
      std::fprintf(stderr, "qfusion-replay: %s\n", err.c_str());
      return 2;
    }
    stream.set_error_sink(report_skipped);
    if (!stream.streamable()) {
      in_memory = true;
      std::fprintf(stderr,
                   "qfusion-replay: %s / %s have no recorded order (frames_before) and are not in time order: "
                   "loading them into memory to sort them (memory grows with the recording)\n",
                   candump_path.c_str(), gpio_path.c_str());
    } else if (strict && stream.check_lines() != 0) {
      return 1;
    }
  }
  std::uint64_t bad_lines = 0;
  if (in_memory) {
    std::vector<std::string> log_errors;
    if (!protocol::load_recording(candump_path, gpio_path, rec, log_errors)) {
      for (const auto& e : log_errors) std::fprintf(stderr, "qfusion-replay: %s\n", e.c_str());
      return 2;
    }
    for (const auto& e : log_errors) report_skipped(e);
    if (strict && !log_errors.empty()) return 1;
    bad_lines = log_errors.size();
  }

  app::ExpectCompare expect;
  if (!expect_path.empty() &&
      !expect.open(
          expect_path, [](const std::string& e) { std::fprintf(stderr, "qfusion-replay: %s\n", e.c_str()); }, err)) {
    std::fprintf(stderr, "qfusion-replay: %s\n", err.c_str());
    return 2;
  }

  protocol::RecordingWriter out;
  if (!out_path.empty() && !out.open("", "", out_path, iface, err)) {
    std::fprintf(stderr, "qfusion-replay: %s\n", err.c_str());
    return 2;
  }
  // --plot without --csv: the CSVs go to a temporary directory, removed after.
  app::TempDir plot_tmp;
  if (!plot_path.empty() && csv_path.empty()) {
    if (!plot_tmp.make("qfusion-replay", err)) {
      std::fprintf(stderr, "qfusion-replay: --plot: %s\n", err.c_str());
      return 2;
    }
    csv_path = plot_tmp.path() + "/session.csv";
  }
  CsvSink csv;
  if (!csv_path.empty() && !csv.open(csv_path, err)) {
    std::fprintf(stderr, "qfusion-replay: %s\n", err.c_str());
    return 2;
  }

  smoother::SessionRecorder recorder;
  smoother::SmoothedCsv smoothed;
  if (!smooth_path.empty() && (!recorder.open(err) || !smoothed.open(smooth_path, {}, err))) {
    std::fprintf(stderr, "qfusion-replay: --smooth: %s\n", err.c_str());
    return 2;
  }
  TeeSink tee(csv_path.empty() ? nullptr : &csv, smooth_path.empty() ? nullptr : &recorder);

  // With navigation frames on, --csv also writes FILE.nav.csv: every
  // navigation set as the codec decodes it from the frames sent.
  const std::uint32_t nav_every = protocol::nav_every(cfg.engine.classical.rate_hz, cfg.output.navigation_rate_hz);
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> nav_file(nullptr, &std::fclose);
  std::FILE* nav_csv = nullptr;
  if (!csv_path.empty() && nav_every > 0) {
    nav_file.reset(std::fopen((csv_path + ".nav.csv").c_str(), "w"));
    nav_csv = nav_file.get();
    if (nav_csv == nullptr) {
      std::fprintf(stderr, "qfusion-replay: cannot create %s.nav.csv\n", csv_path.c_str());
      return 2;
    }
    std::fputs("sample_counter,counter,velocity,velocity_sigma,position,position_sigma,resets,flags\n", nav_csv);
  }
  protocol::NavAssembler nav_asm(cfg.can.ids);
  protocol::Replayer rp(cfg.engine, cfg.can.ids, cfg.trigger());
  if (!smooth_path.empty()) rp.engine().set_filter_observer(&recorder);
  // The daemon's [output] decimation, as qfusiond applies it (every engine
  // output still goes to --csv).
  pipeline::ReplayDecimation decimation(
      rp, cfg.can.ids, static_cast<std::uint32_t>(cfg.output.decimation),
      [&](hal::TimeNs t, const protocol::CanFrame& f) {
        out.output(t, f);
        if (!expect_path.empty()) expect.on_frame(f);
        protocol::NavReadback nb;
        if (nav_csv != nullptr && f.id == cfg.can.ids.navigation && nav_asm.push(f, nb)) {
          std::fprintf(nav_csv, "%u,%u,%.17g,%.17g,%.17g,%.17g,%u,%u\n", nb.state.seq, nb.counter, nb.state.velocity,
                       nb.state.velocity_sigma, nb.state.position, nb.state.position_sigma,
                       static_cast<unsigned>(nb.state.resets), nb.flags);
        }
      },
      csv_path.empty() && smooth_path.empty() ? nullptr : &tee, nav_every);
  if (!rp.engine().configured()) {
    std::fprintf(stderr, "qfusion-replay: the engine refuses the configuration\n");
    return 2;
  }
  if (in_memory) {
    rp.run(rec);
  } else if (!rp.run(stream)) {
    std::fprintf(stderr, "qfusion-replay: read error in %s or %s: the replay is incomplete\n", candump_path.c_str(),
                 gpio_path.c_str());
    return 2;
  }
  const std::uint64_t n_frames = in_memory ? rec.frames.size() : stream.frames();
  const std::uint64_t n_edges = in_memory ? rec.edges.size() : stream.edges();
  const std::uint64_t n_health = in_memory ? rec.health.size() : stream.health_records();
  const bool ordered = in_memory ? rec.ordered : stream.ordered();
  if (!in_memory) bad_lines = stream.bad_lines();
  if (!out.close(err)) {
    std::fprintf(stderr, "qfusion-replay: %s\n", err.c_str());
    return 2;
  }

  int status = 0;
  const std::uint64_t accepted = rp.assembler().decode_counters().accepted;
  if (!smooth_path.empty() && accepted > 0) {
    const smoother::SmoothResult sr = smoother::smooth_session(recorder, smoother::smoother_config(cfg.engine), smoothed);
    if (!sr.ok || !smoothed.close(err)) {
      std::fprintf(stderr, "qfusion-replay: --smooth: %s\n", sr.ok ? err.c_str() : sr.error.c_str());
      return kExitNotSmoothed;
    }
    if (!quiet) {
      std::printf("smoothed: %" PRIu64 " samples over %" PRIu64 " accepted shots -> %s\n", sr.samples, sr.nodes,
                  smooth_path.c_str());
    }
  }
  if (accepted == 0) {
    // Always printed (also with --quiet): an error-level finding.
    std::fprintf(stderr,
                 "qfusion-replay: no frame accepted: %" PRIu64 " frames read from %s, none decoded with the configured "
                 "ids (can.ids in %s) -- nothing was replayed\n",
                 n_frames, candump_path.c_str(), config_path.c_str());
  }
  if (!expect_path.empty()) {
    if (!expect.finish()) {
      std::fprintf(stderr, "qfusion-replay: read error in %s\n", expect_path.c_str());
      return 2;
    }
    if (!expect.same()) {
      status = 1;
      std::fprintf(stderr,
                   "qfusion-replay: MISMATCH against %s: %" PRIu64 " expected frames, %" PRIu64 " replayed",
                   expect_path.c_str(), expect.expected(), expect.replayed());
      if (expect.has_difference()) {
        std::fprintf(stderr, "; first difference at frame %" PRIu64 ": expected %s, replayed %s",
                     expect.first_difference(), frame_text(expect.expected_frame()).c_str(),
                     frame_text(expect.replayed_frame()).c_str());
      }
      std::fputc('\n', stderr);
    } else if (!quiet) {
      std::printf("expect: %" PRIu64 " frames identical to %s\n", expect.replayed(), expect_path.c_str());
    }
  }

  if (!quiet) {
    const auto& dc = rp.assembler().decode_counters();
    const auto& tc = rp.assembler().trigger_counters();
    const auto& ec = rp.engine().counters();
    std::printf("recording: %" PRIu64 " frames, %" PRIu64 " edges, %" PRIu64 " health records, order %s, %" PRIu64
                " bad lines\n",
                n_frames, n_edges, n_health, ordered ? "recorded" : "by time", bad_lines);
    std::printf("decoder: frames %" PRIu64 " accepted %" PRIu64, dc.frames, dc.accepted);
    for (int r = 1; r < protocol::kRejectCount; ++r) {
      std::printf(" %s %" PRIu64, protocol::to_string(static_cast<protocol::Reject>(r)), dc.rejected[r]);
    }
    std::printf(" classical_gaps %" PRIu64 " readout_gaps %" PRIu64 " not_available %" PRIu64 " batch_frames %" PRIu64
                " batch_samples %" PRIu64 "\n",
                dc.classical_gaps, dc.readout_gaps, dc.not_available, dc.batch_frames, dc.batch_samples);
    std::printf("triggers: edges %" PRIu64 " accepted %" PRIu64 " glitches %" PRIu64 " backwards %" PRIu64
                " missing %" PRIu64 " readout_mismatches %" PRIu64 " resyncs %" PRIu64 " readout_offset %d\n",
                tc.edges, tc.accepted, tc.glitches, tc.backwards, tc.missing, tc.readout_mismatches, tc.resyncs,
                static_cast<int>(rp.assembler().readout_offset()));
    std::printf("engine: classical %" PRIu64 "/%" PRIu64 " (held nonfinite %" PRIu64 " range %" PRIu64
                ", dropped time %" PRIu64 ", seq gaps %" PRIu64 ", time gaps %" PRIu64 ")\n",
                ec.classical_accepted, ec.classical_received, ec.classical_held_nonfinite, ec.classical_held_range,
                ec.classical_dropped_time, ec.classical_seq_gaps, ec.classical_time_gaps);
    std::printf("engine: triggers %" PRIu64 "/%" PRIu64 " (glitches %" PRIu64 ", dropped time %" PRIu64
                ", overflow %" PRIu64 "); readouts %" PRIu64 "/%" PRIu64 " (no trigger %" PRIu64
                ", duplicate %" PRIu64 ", bad channel %" PRIu64 ", late %" PRIu64 ")\n",
                ec.triggers_accepted, ec.triggers_received, ec.trigger_glitches, ec.triggers_dropped_time,
                ec.triggers_overflow, ec.readouts_matched, ec.readouts_received, ec.readouts_no_trigger,
                ec.readouts_duplicate, ec.readouts_bad_channel, ec.readouts_late);
    std::printf("shots:");
    for (int d = 0; d < static_cast<int>(hal::ShotDecision::kCount); ++d) {
      if (ec.shots[d] != 0) std::printf(" %s %" PRIu64, core::to_string(static_cast<hal::ShotDecision>(d)), ec.shots[d]);
    }
    std::printf(" (total %" PRIu64 ")\n", ec.shots_total());
    std::printf("outputs: fused %" PRIu64 " frames (decimation %d), status %" PRIu64 " sets (%" PRIu64
                " with recorded health)\n",
                decimation.fused_frames(), cfg.output.decimation, rp.status_sets(), rp.health_records_used());
    if (decimation.nav_output().every() > 0) {
      std::printf("navigation: %" PRIu64 " sets (every %u samples), %" PRIu64 " saturations, %" PRIu64
                  " origin resets applied\n",
                  decimation.nav_output().sets(), decimation.nav_output().every(),
                  decimation.nav_output().saturations().total(), rp.engine().nav_resets());
    }
    std::printf("bias %.9g m/s^2, scale factor %.9g\n", rp.engine().filter().bias(), rp.engine().filter().scale_factor());
  }
  if (!csv_path.empty() && !csv.close()) {
    std::fprintf(stderr, "qfusion-replay: write error in %s\n", csv_path.c_str());
    return 2;
  }
  if (!plot_path.empty() && accepted > 0) {
    if (!app::draw_session(csv_path, plot_path, quiet, err)) {
      std::fprintf(stderr, "qfusion-replay: %s\n", err.c_str());
      return 1;
    }
    if (!quiet) std::printf("plot: %s\n", plot_path.c_str());
  }
  if (accepted == 0) return kExitNothingReplayed;
  return status;
}
