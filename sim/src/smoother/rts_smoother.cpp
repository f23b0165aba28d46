#include "qfusion/smoother/rts_smoother.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "qfusion/core/nav1d.hpp"
#include "timeline.hpp"

namespace qfusion::smoother {

namespace {

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

// One accepted shot: the forward filter before (predicted) and after its
// update, and the transition from the previous node.
struct Node {
  std::int64_t t_ns = 0;
  Vec5 xp = Vec5::Zero();
  Mat5 Pp = Mat5::Zero();
  Vec5 xf = Vec5::Zero();
  Mat5 Pf = Mat5::Zero();
  Mat5 Phi = Mat5::Identity();
};
struct Smoothed {
  Vec5 x = Vec5::Zero();
  Mat5 P = Mat5::Zero();
};

bool write_at(std::FILE* f, long index, const void* p, std::size_t size) {
  return std::fseek(f, index * static_cast<long>(size), SEEK_SET) == 0 && std::fwrite(p, size, 1, f) == 1;
}
bool read_at(std::FILE* f, long index, void* p, std::size_t size) {
  return std::fseek(f, index * static_cast<long>(size), SEEK_SET) == 0 && std::fread(p, size, 1, f) == 1;
}

// A^-1 B for a symmetric positive semi-definite A whose variances span many
// decades (bias ~1e-8, position ~1e4): solved on the correlation scale.
// A state with no variance (an unestimated scale factor) gets no correction.
Mat5 solve_psd(const Mat5& A, const Mat5& B) {
  Vec5 d;
  for (int i = 0; i < kStates; ++i) d(i) = A(i, i) > 0.0 ? 1.0 / std::sqrt(A(i, i)) : 0.0;
  Mat5 An = d.asDiagonal() * A * d.asDiagonal();
  for (int i = 0; i < kStates; ++i) {
    if (d(i) == 0.0) An(i, i) = 1.0;
  }
  const Eigen::LDLT<Mat5> ldlt(An);
  const Mat5 Bn = d.asDiagonal() * B;
  return d.asDiagonal() * ldlt.solve(Bn);
}

Vec5 initial_state(const SessionRecorder& rec) {
  Vec5 x = Vec5::Zero();
  x.head<3>() = rec.x0();
  return x;
}
Mat5 initial_cov(const SessionRecorder& rec) {
  Mat5 P = Mat5::Zero();
  P.topLeftCorner<3, 3>() = rec.P0();
  return P;
}

void propagate(const Transition& tr, Vec5& x, Mat5& P) {
  x = tr.F * x;
  P = tr.F * P * tr.F.transpose() + tr.Q;
  P = 0.5 * (P + P.transpose());
}

void reinflate(const StepRecord& s, Vec5& x, Mat5& P) {
  for (int i = 0; i < 3; ++i) {
    x(i) += s.dx[i];
    for (int j = 0; j < 3; ++j) P(i, j) += s.dP[3 * i + j];
  }
}

// The bias filter's update (bias_filter.cpp): Joseph form, on the augmented state.
void update(const StepRecord& s, Vec5& x, Mat5& P) {
  Eigen::Matrix<double, 1, kStates> H = Eigen::Matrix<double, 1, kStates>::Zero();
  for (int i = 0; i < 3; ++i) H(i) = s.H[i];
  const double innovation = s.z - (H * x)(0);
  const Vec5 PHt = P * H.transpose();
  const double S = (H * PHt)(0) + s.r;
  const Vec5 K = PHt / S;
  x += K * innovation;
  const Mat5 A = Mat5::Identity() - K * H;
  P = A * P * A.transpose() + (K * s.r) * K.transpose();
  P = 0.5 * (P + P.transpose());
}

// The white noise's random walk in velocity and position (Nav1D's steps).
struct WhiteWalk {
  double q = 0.0;  // variance per sample
  double vv = 0.0, vp = 0.0, pp = 0.0;
  void step(double dt) {
    const double qv = q * dt * dt;
    pp += 2.0 * dt * vp + dt * dt * vv + 0.25 * qv * dt * dt;
    vp += dt * vv + 0.5 * qv * dt;
    vv += qv;
  }
};

class Passes {
 public:
  Passes(const SessionRecorder& rec, const SmootherConfig& cfg, SmoothedSink& sink,
         const std::function<void(double)>& progress)
      : rec_(rec), cfg_(cfg), sink_(sink), progress_(progress), model_(cfg.gm_tau_s, cfg.gm_sigma) {}

  SmoothResult run() {
    SmoothResult r;
    if (!rec_.ok()) return fail(rec_.error());
    if (rec_.samples() == 0) return fail("empty session: no classical sample to smooth");
    if (rec_.updates() == 0 || !rec_.have_initial()) return fail("no accepted shot: nothing to smooth with");
    nodes_.reset(std::tmpfile());
    smoothed_.reset(std::tmpfile());
    if (!nodes_ || !smoothed_) return fail("cannot create the smoother's temporary files");
    if (!forward()) return result_;
    if (!backward()) return result_;
    if (!interpolate()) return result_;
    result_.ok = true;
    return result_;
  }

 private:
  SmoothResult fail(const std::string& e) {
    result_.ok = false;
    result_.error = e;
    return result_;
  }

  void report(int pass, std::uint64_t done, std::uint64_t total) {
    if (progress_ && (done & 0xFFFFu) == 0) progress_((pass + static_cast<double>(done) / static_cast<double>(total)) / 3.0);
  }

  // Steps x, P (and the transition products) from the current time to item's.
  template <typename Fn>
  void advance(const Timeline::Item& item, Fn&& on_transition) {
    if (item.t_ns > t_) {
      model_.transition(static_cast<double>(item.t_ns - t_) * 1e-9, a_, item.a, tr_);
      on_transition(tr_);
    }
    t_ = item.t_ns;
    a_ = item.a;
  }

  bool forward() {
    Timeline tl(rec_);
    Timeline::Item item;
    Node node;
    bool started = false;
    std::uint64_t done = 0;
    long index = 0;
    Vec5 x;
    Mat5 P, Phi = Mat5::Identity();
    while (tl.next(item)) {
      if (!started) {
        started = true;
        t_ = item.t_ns;
        a_ = item.a;
        x = initial_state(rec_);
        P = initial_cov(rec_);
        node.t_ns = t_;
        node.xp = node.xf = x;
        node.Pp = node.Pf = P;
        if (!write_at(nodes_.get(), index++, &node, sizeof node)) return io_fail();
      }
      advance(item, [&](const Transition& tr) {
        propagate(tr, x, P);
        Phi = tr.F * Phi;
      });
      if (item.kind == Timeline::Kind::Sample) {
        report(0, ++done, rec_.samples());
      } else if (item.step.kind == StepRecord::kReinflate) {
        reinflate(item.step, x, P);
      } else {
        node.t_ns = item.t_ns;
        node.xp = x;
        node.Pp = P;
        node.Phi = Phi;
        update(item.step, x, P);
        node.xf = x;
        node.Pf = P;
        if (!x.allFinite() || !P.allFinite()) return fail_at("non-finite forward estimate", item.t_ns);
        if (!write_at(nodes_.get(), index++, &node, sizeof node)) return io_fail();
        sink_.on_forward_node(item.t_ns, x, P);
        Phi.setIdentity();
      }
    }
    if (tl.read_error()) return fail_bool("the smoother's temporary file is truncated");
    node_count_ = index;
    result_.nodes = static_cast<std::uint64_t>(index - 1);
    return true;
  }

  bool backward() {
    Node next, cur;
    Smoothed s;
    if (!read_at(nodes_.get(), node_count_ - 1, &next, sizeof next)) return io_fail();
    s.x = next.xf;
    s.P = next.Pf;
    if (!write_at(smoothed_.get(), node_count_ - 1, &s, sizeof s)) return io_fail();
    for (long k = node_count_ - 2; k >= 0; --k) {
      if (!read_at(nodes_.get(), k, &cur, sizeof cur)) return io_fail();
      const Mat5 C = cur.Pf * next.Phi.transpose();  // cov(x_k, x_k+1 | shots to k)
      const Mat5 Ppi = solve_psd(next.Pp, Mat5::Identity());
      const Vec5 m1 = Ppi * (s.x - next.xp);
      const Mat5 m2 = Ppi * (s.P - next.Pp) * Ppi.transpose();
      s.x = cur.xf + C * m1;
      s.P = cur.Pf + C * m2 * C.transpose();
      s.P = 0.5 * (s.P + s.P.transpose());
      if (!s.x.allFinite() || !s.P.allFinite()) return fail_at("non-finite smoothed estimate", cur.t_ns);
      if (!write_at(smoothed_.get(), k, &s, sizeof s)) return io_fail();
      next = cur;
    }
    return true;
  }

  // The correction that node k+1's smoothed estimate brings to the interval
  // (k, k+1]: x_s(t) = x(t|k) + C(t) m1, P_s(t) = P(t|k) + C(t) m2 C(t)^T,
  // C(t) = P(t|k) Psi(t)^T, Psi(t) the transition from t to node k+1.
  struct Interval {
    Vec5 x;
    Mat5 P, Psi;
    Vec5 m1 = Vec5::Zero();
    Mat5 m2 = Mat5::Zero();
    bool last = false;
  };
  bool load_interval(long k, Interval& iv) {
    Node cur, next;
    if (!read_at(nodes_.get(), k, &cur, sizeof cur)) return io_fail();
    iv.x = cur.xf;
    iv.P = cur.Pf;
    iv.last = k + 1 >= node_count_;
    if (iv.last) return true;
    Smoothed s;
    if (!read_at(nodes_.get(), k + 1, &next, sizeof next) || !read_at(smoothed_.get(), k + 1, &s, sizeof s)) {
      return io_fail();
    }
    const Mat5 Ppi = solve_psd(next.Pp, Mat5::Identity());
    iv.Psi = next.Phi;
    iv.m1 = Ppi * (s.x - next.xp);
    iv.m2 = Ppi * (s.P - next.Pp) * Ppi.transpose();
    return true;
  }

  bool interpolate() {
    Timeline tl(rec_);
    Timeline::Item item;
    Interval iv;
    long k = 0;
    if (!load_interval(k, iv)) return false;
    bool started = false;
    std::uint64_t done = 0;
    core::Nav1D nav;
    nav.reset();
    WhiteWalk white;
    white.q = cfg_.classical_sigma * cfg_.classical_sigma;
    std::int64_t last_sample_t = 0;
    SmoothedSample out;
    while (tl.next(item)) {
      if (!started) {
        started = true;
        t_ = item.t_ns;
        a_ = item.a;
      }
      advance(item, [&](const Transition& tr) {
        propagate(tr, iv.x, iv.P);
        iv.Psi = iv.Psi * tr.Finv;
      });
      if (item.kind == Timeline::Kind::Step) {
        if (item.step.kind == StepRecord::kReinflate) {
          reinflate(item.step, iv.x, iv.P);
        } else if (!load_interval(++k, iv)) {
          return false;
        }
        continue;
      }
      out.x = iv.x;
      out.P = iv.P;
      if (!iv.last) {
        const Mat5 C = iv.P * iv.Psi.transpose();
        out.x += C * iv.m1;
        out.P += C * iv.m2 * C.transpose();
      }
      if (done > 0) white.step(static_cast<double>(item.t_ns - last_sample_t) * 1e-9);
      last_sample_t = item.t_ns;
      fill(item, white, nav, out);
      if (!finite(out)) return fail_at("non-finite smoothed value", item.t_ns);
      sink_.on_smoothed(out);
      ++result_.samples;
      report(2, ++done, rec_.samples());
    }
    if (progress_) progress_(1.0);
    return true;
  }

  void fill(const Timeline::Item& item, const WhiteWalk& white, core::Nav1D& nav, SmoothedSample& o) const {
    const Vec5& x = o.x;
    const Mat5& P = o.P;
    o.t_ns = item.t_ns;
    o.a_c = item.sample.a_c;
    for (int i = 0; i < kMaxExtra; ++i) o.extra[i] = item.sample.extra[i];
    const double var_b = P(kConst, kConst) + 2.0 * P(kConst, kGm) + P(kGm, kGm);
    const double cov_bs = P(kConst, kScale) + P(kGm, kScale);
    o.bias = x(kConst) + x(kGm);
    o.bias_sigma = std::sqrt(std::max(var_b, 0.0));
    o.scale_factor = x(kScale);
    o.scale_factor_sigma = std::sqrt(std::max(P(kScale, kScale), 0.0));
    const double inv_gain = 1.0 / (1.0 + o.scale_factor);
    const double a = o.a_c;
    o.accel = (a - o.bias) * inv_gain;
    const double var_a = var_b + 2.0 * a * cov_bs + a * a * P(kScale, kScale) + white.q;
    o.accel_sigma = std::sqrt(std::max(var_a, 0.0)) * inv_gain;
    nav.step(o.t_ns, o.accel);
    o.velocity = nav.velocity();
    o.position = nav.position();
    o.velocity_sigma = std::sqrt(std::max(P(kIv, kIv), 0.0) * inv_gain * inv_gain + white.vv);
    o.position_sigma = std::sqrt(std::max(P(kIp, kIp), 0.0) * inv_gain * inv_gain + white.pp);
  }

  static bool finite(const SmoothedSample& o) {
    const double v[] = {o.bias, o.bias_sigma, o.scale_factor, o.scale_factor_sigma, o.accel, o.accel_sigma,
                        o.velocity, o.velocity_sigma, o.position, o.position_sigma};
    for (double d : v) {
      if (!std::isfinite(d)) return false;
    }
    return true;
  }

  bool io_fail() { return fail_bool("cannot read or write the smoother's temporary files"); }
  bool fail_bool(const std::string& e) {
    fail(e);
    return false;
  }
  bool fail_at(const char* what, std::int64_t t) {
    return fail_bool(std::string(what) + " at t = " + std::to_string(t) + " ns");
  }

  const SessionRecorder& rec_;
  const SmootherConfig& cfg_;
  SmoothedSink& sink_;
  const std::function<void(double)>& progress_;
  AugmentedModel model_;
  Transition tr_;
  File nodes_, smoothed_;
  long node_count_ = 0;
  std::int64_t t_ = 0;
  double a_ = 0.0;
  SmoothResult result_;
};

}  // namespace

SmootherConfig smoother_config(const core::EngineConfig& cfg) {
  SmootherConfig s;
  s.gm_tau_s = cfg.filter.gm_tau_s;
  s.gm_sigma = cfg.filter.gm_sigma;
  s.classical_sigma = cfg.classical.white_sigma;
  return s;
}

SmoothResult smooth_session(const SessionRecorder& rec, const SmootherConfig& cfg, SmoothedSink& sink,
                            const std::function<void(double)>& progress) {
  Passes p(rec, cfg, sink, progress);
  return p.run();
}

}  // namespace qfusion::smoother
