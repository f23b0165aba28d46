#include "csv_writer.hpp"

#include <charconv>
#include <initializer_list>
#include <stdexcept>

#include "qfusion/core/counters.hpp"

namespace qfusion::sim::app {

BufferedWriter::BufferedWriter(const std::string& path, std::size_t buffer_bytes)
    : path_(path), buf_(buffer_bytes < 256 ? 256 : buffer_bytes) {
  f_ = std::fopen(path.c_str(), "wb");
  if (f_ == nullptr) throw std::runtime_error("cannot open " + path + " for writing");
}

BufferedWriter::~BufferedWriter() {
  if (f_ != nullptr) {
    drain();
    std::fclose(f_);
  }
}

void BufferedWriter::drain() {
  if (pos_ > 0 && !failed_) {
    if (std::fwrite(buf_.data(), 1, pos_, f_) != pos_) failed_ = true;
  }
  pos_ = 0;
}

void BufferedWriter::flush() {
  drain();
  if (std::fflush(f_) != 0) failed_ = true;
  if (failed_) throw std::runtime_error("write error on " + path_);
}

void BufferedWriter::put(std::string_view s) {
  if (s.size() > buf_.size()) {
    drain();
    if (!failed_ && std::fwrite(s.data(), 1, s.size(), f_) != s.size()) failed_ = true;
    return;
  }
  reserve(s.size());
  s.copy(buf_.data() + pos_, s.size());
  pos_ += s.size();
}

void BufferedWriter::put(double x) {
  reserve(32);
  auto r = std::to_chars(buf_.data() + pos_, buf_.data() + buf_.size(), x);
  pos_ = static_cast<std::size_t>(r.ptr - buf_.data());
}

void BufferedWriter::put(std::int64_t x) {
  reserve(24);
  auto r = std::to_chars(buf_.data() + pos_, buf_.data() + buf_.size(), x);
  pos_ = static_cast<std::size_t>(r.ptr - buf_.data());
}

void BufferedWriter::put(std::uint64_t x) {
  reserve(24);
  auto r = std::to_chars(buf_.data() + pos_, buf_.data() + buf_.size(), x);
  pos_ = static_cast<std::size_t>(r.ptr - buf_.data());
}

CsvObserver::CsvObserver(const std::string& path, std::uint64_t every, int channels, hal::TimeNs t_start)
    : series_(path), shots_(path + ".shots.csv"), every_(every == 0 ? 1 : every), channels_(channels), t_start_(t_start) {
  series_.put(
      "t,truth_a,truth_v,truth_p,classical_a,classical_v,classical_p,fused_a,fused_v,fused_p,"
      "bias_est,bias_true,accel_sigma,flags\n");
  shots_.put(
      "t_trigger,seq,decision,channel_mask,branch,fringe,a_prior,a_prior_sigma,a_quantum,a_quantum_sigma,"
      "p_wrong,margin,innovation,bias,bias_sigma,scale_factor,true_a_eff,true_bias");
  for (int c = 0; c < channels_; ++c) {
    const std::string s = std::to_string(c);
    shots_.put(",signal_" + s + ",true_phase_" + s + ",true_branch_" + s + ",true_fringe_" + s);
  }
  shots_.put(",wrong,slip\n");
}

void CsvObserver::on_sample(const SampleRecord& rec) {
  if (n_++ % every_ != 0) return;
  const ClassicalTruth& t = *rec.truth;
  const hal::FusedOutput& f = *rec.fused;
  auto& w = series_;
  w.put(static_cast<double>(t.t - t_start_) / 1e9);
  w.put(',');
  w.put(t.a);
  w.put(',');
  w.put(t.v);
  w.put(',');
  w.put(t.p);
  w.put(',');
  w.put(t.accel);
  w.put(',');
  w.put(rec.classical_v);
  w.put(',');
  w.put(rec.classical_p);
  w.put(',');
  w.put(f.accel);
  w.put(',');
  w.put(f.velocity);
  w.put(',');
  w.put(f.position);
  w.put(',');
  w.put(f.bias);
  w.put(',');
  w.put(t.bias);
  w.put(',');
  w.put(f.accel_sigma);
  w.put(',');
  w.put(static_cast<unsigned>(f.flags));
  w.put('\n');
}

void CsvObserver::on_shot(const ShotRecord& rec) {
  const hal::ShotStatus& s = *rec.status;
  auto& w = shots_;
  w.put(static_cast<double>(s.t_trigger - t_start_) / 1e9);
  w.put(',');
  w.put(static_cast<unsigned>(s.seq));
  w.put(',');
  w.put(core::to_string(s.decision));
  w.put(',');
  w.put(static_cast<unsigned>(s.channel_mask));
  w.put(',');
  w.put(static_cast<int>(s.branch));
  w.put(',');
  w.put(static_cast<int>(s.fringe));
  for (double x : {s.a_prior, s.a_prior_sigma, s.a_quantum, s.a_quantum_sigma, s.p_wrong, s.margin, s.innovation,
                   s.bias, s.bias_sigma, s.scale_factor}) {
    w.put(',');
    w.put(x);
  }
  const ShotTruth* t = rec.truth;
  w.put(',');
  if (t != nullptr) w.put(t->a_eff);
  w.put(',');
  if (t != nullptr) w.put(t->bias);
  for (int c = 0; c < channels_; ++c) {
    if (t != nullptr && c < t->channels) {
      const ChannelTruth& ct = t->ch[c];
      w.put(',');
      w.put(ct.signal);
      w.put(',');
      w.put(ct.phase);
      w.put(',');
      w.put(static_cast<int>(ct.branch));
      w.put(',');
      w.put(static_cast<int>(ct.n));
    } else {
      w.put(",,,,");
    }
  }
  w.put(',');
  w.put(rec.verdict.wrong ? 1 : 0);
  w.put(',');
  w.put(rec.verdict.slip ? 1 : 0);
  w.put('\n');
}

void CsvObserver::flush() {
  series_.flush();
  shots_.flush();
}

}  // namespace qfusion::sim::app
