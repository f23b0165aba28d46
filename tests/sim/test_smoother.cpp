// The offline smoother (sim/include/qfusion/smoother/): its process model,
// and its estimates on a linear-Gaussian session against a batch solution.
#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "qfusion/smoother/augmented_model.hpp"
#include "qfusion/smoother/rts_smoother.hpp"
#include "qfusion/smoother/session_recorder.hpp"

using namespace qfusion;
using smoother::Mat5;
using smoother::Vec5;

namespace {

double max_rel(const Mat5& a, const Mat5& b) {
  double scale = 0.0, diff = 0.0;
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) {
      scale = std::max(scale, std::fabs(b(i, j)) / std::sqrt(std::fabs(b(i, i) * b(j, j)) + 1e-300));
      const double norm = std::sqrt(std::fabs(b(i, i) * b(j, j)));
      if (norm > 0.0) diff = std::max(diff, std::fabs(a(i, j) - b(i, j)) / norm);
    }
  }
  return diff;
}

}  // namespace

TEST_CASE("smoother model: closed-form inverse and semigroup of the transition", "[smoother]") {
  smoother::AugmentedModel m(3.0, 1e-3);
  smoother::Transition a, b, whole;
  // A constant acceleration: two half steps are one whole step (F and Q).
  m.transition(0.7, 9.8, 9.8, a);
  m.transition(1.4, 9.8, 9.8, whole);
  CHECK((a.F * a.Finv - Mat5::Identity()).cwiseAbs().maxCoeff() < 1e-12);
  const Mat5 F2 = a.F * a.F;
  CHECK((F2 - whole.F).cwiseAbs().maxCoeff() < 1e-12 * whole.F.cwiseAbs().maxCoeff());
  const Mat5 Q2 = a.F * a.Q * a.F.transpose() + a.Q;
  CHECK(max_rel(Q2, whole.Q) < 1e-12);
  // Long steps (beta dt = 20, many quadrature pieces) and short ones (the series).
  m.transition(30.0, 0.0, 0.0, a);
  m.transition(60.0, 0.0, 0.0, whole);
  CHECK(max_rel(a.F * a.Q * a.F.transpose() + a.Q, whole.Q) < 1e-12);
  m.transition(0.0025, 0.0, 0.0, a);
  m.transition(0.005, 0.0, 0.0, whole);
  CHECK(max_rel(a.F * a.Q * a.F.transpose() + a.Q, whole.Q) < 1e-9);
  CHECK(smoother::phi2(0.0999) == Approx((0.0999 + std::expm1(-0.0999)) / (0.0999 * 0.0999)).epsilon(1e-13));
}

namespace {

// A small session: 10 Hz samples over 6 s, a shot every second with the
// scale factor observable (a_ref = a), one re-inflation between shots.
struct Session {
  std::vector<std::int64_t> t;         // every timeline point (samples and steps), in order
  std::vector<int> kind;               // 0 sample, 1 update, 2 reinflate
  std::vector<double> a;               // acceleration at the point
  std::vector<double> z, r, href;      // per update
  Vec5 x0 = Vec5::Zero();
  Mat5 P0 = Mat5::Zero();
  double dx_re[3] = {2e-3, 0.0, 0.0};
  double dP_re[3] = {1e-4, 0.0, 1e-6};
};

double accel_at(double ts) { return 9.8 + 2.0 * std::sin(ts); }

Session make_session() {
  Session s;
  s.P0(0, 0) = 1e-4;
  s.P0(1, 1) = 1e-6;
  s.P0(2, 2) = 1e-6;
  s.x0(0) = 1e-3;
  const std::int64_t ms = 1'000'000;
  std::int64_t next_shot = 550 * ms, reinflate = 3020 * ms;
  for (std::int64_t ts = 0; ts <= 6000 * ms; ts += 100 * ms) {
    while (next_shot < ts) {
      s.t.push_back(next_shot);
      s.kind.push_back(1);
      const double sec = static_cast<double>(next_shot) * 1e-9;
      s.a.push_back(0.0);  // between samples: set below
      s.href.push_back(accel_at(sec));
      s.z.push_back(2e-3 + 1e-4 * std::cos(3.0 * sec) + accel_at(sec) * 5e-4);
      s.r.push_back(1e-8);
      next_shot += 1000 * ms;
    }
    if (reinflate < ts) {
      s.t.push_back(reinflate);
      s.kind.push_back(2);
      s.a.push_back(0.0);
      reinflate = INT64_MAX;
    }
    s.t.push_back(ts);
    s.kind.push_back(0);
    s.a.push_back(accel_at(static_cast<double>(ts) * 1e-9));
  }
  // Between samples the acceleration is the straight line (as the smoother's timeline).
  for (std::size_t i = 0; i < s.t.size(); ++i) {
    if (s.kind[i] == 0) continue;
    std::size_t p = i, n = i;
    while (s.kind[p] != 0) --p;
    while (s.kind[n] != 0) ++n;
    const double f = static_cast<double>(s.t[i] - s.t[p]) / static_cast<double>(s.t[n] - s.t[p]);
    s.a[i] = s.a[p] + f * (s.a[n] - s.a[p]);
  }
  return s;
}

class Collect final : public smoother::SmoothedSink {
 public:
  void on_smoothed(const smoother::SmoothedSample& s) override { out.push_back(s); }
  std::vector<smoother::SmoothedSample> out;
};

}  // namespace

TEST_CASE("smoother: a linear-Gaussian session matches the batch solution to rounding", "[smoother]") {
  const double tau = 3.0, sigma = 1e-3;
  const Session s = make_session();

  smoother::SessionRecorder rec;
  std::string err;
  REQUIRE(rec.open(err));
  core::FilterStep first;
  first.kind = core::FilterStep::Kind::Predict;
  first.x_before = s.x0.head<3>();
  first.P_before = s.P0.topLeftCorner<3, 3>();
  first.dt_s = 0.1;
  first.t_ns = 1;
  rec.on_filter_step(first);  // only its "before" state counts: the prior
  std::size_t u = 0;
  for (std::size_t i = 0; i < s.t.size(); ++i) {
    if (s.kind[i] == 0) {
      rec.on_sample(s.t[i], s.a[i]);
    } else if (s.kind[i] == 1) {
      core::FilterStep st;
      st.kind = core::FilterStep::Kind::Update;
      st.t_ns = s.t[i];
      st.z = s.z[u];
      st.r = s.r[u];
      st.H << 1.0, 1.0, s.href[u];
      st.applied = true;
      rec.on_filter_step(st);
      ++u;
    } else {
      core::FilterStep st;
      st.kind = core::FilterStep::Kind::Reinflate;
      st.t_ns = s.t[i];
      for (int k = 0; k < 3; ++k) {
        st.x_after(k) = s.dx_re[k];
        st.P_after(k, k) = s.dP_re[k];
      }
      rec.on_filter_step(st);
    }
  }
  REQUIRE(rec.ok());
  smoother::SmootherConfig cfg;
  cfg.gm_tau_s = tau;
  cfg.gm_sigma = sigma;
  cfg.classical_sigma = 0.0;
  Collect c;
  const smoother::SmoothResult res = smoother::smooth_session(rec, cfg, c);
  REQUIRE(res.ok);
  REQUIRE(res.nodes == 6);

  // Batch: the joint prior of the states at every point, x_i = F_i x_{i-1} +
  // w_i (+ the re-inflation's shift and variance), written as X = m + L W
  // with W = [x_0 - x0, w_1 .. w_n] of covariance blkdiag(P0, Q_1 .. Q_n);
  // then the Gaussian conditioning on all updates at once, one dense solve:
  // X_hat = m + S H^T (H S H^T + R)^-1 (z - H m), cov = S - S H^T (..)^-1 H S.
  const int n = static_cast<int>(s.t.size());
  const int N = 5 * n;
  smoother::AugmentedModel model(tau, sigma);
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(N, N);
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(N, N);
  Eigen::VectorXd m = Eigen::VectorXd::Zero(N);
  m.segment<5>(0) = s.x0;
  W.block<5, 5>(0, 0) = s.P0;
  L.block<5, 5>(0, 0).setIdentity();
  for (int i = 1; i < n; ++i) {
    smoother::Transition tr;
    Mat5 F = Mat5::Identity(), Q = Mat5::Zero();
    if (s.t[i] > s.t[i - 1]) {
      model.transition(static_cast<double>(s.t[i] - s.t[i - 1]) * 1e-9, s.a[i - 1], s.a[i], tr);
      F = tr.F;
      Q = tr.Q;
    }
    m.segment<5>(5 * i) = F * m.segment<5>(5 * (i - 1));
    if (s.kind[i] == 2) {
      for (int k = 0; k < 3; ++k) {
        m(5 * i + k) += s.dx_re[k];
        Q(k, k) += s.dP_re[k];
      }
    }
    W.block<5, 5>(5 * i, 5 * i) = Q;
    L.block(5 * i, 0, 5, N) = F * L.block(5 * (i - 1), 0, 5, N);
    L.block<5, 5>(5 * i, 5 * i) += Mat5::Identity();
  }
  const Eigen::MatrixXd S = L * W * L.transpose();
  const int M = static_cast<int>(s.z.size());
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(M, N);
  Eigen::VectorXd z(M), R(M);
  int j = 0;
  for (int i = 0; i < n; ++i) {
    if (s.kind[i] != 1) continue;
    H(j, 5 * i) = 1.0;
    H(j, 5 * i + 1) = 1.0;
    H(j, 5 * i + 2) = s.href[static_cast<std::size_t>(j)];
    z(j) = s.z[static_cast<std::size_t>(j)];
    R(j) = s.r[static_cast<std::size_t>(j)];
    ++j;
  }
  const Eigen::MatrixXd SHt = S * H.transpose();
  Eigen::MatrixXd Sz = H * SHt;
  Sz.diagonal() += R;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(Sz);
  const Eigen::VectorXd X = m + SHt * ldlt.solve(z - H * m);
  // The covariance in Joseph form, (I - K H) S (I - K H)^T + K R K^T: the
  // plain S - K H S cancels where the prior is much wider than the result.
  const Eigen::MatrixXd K = ldlt.solve(SHt.transpose()).transpose();
  const Eigen::MatrixXd IKH = Eigen::MatrixXd::Identity(N, N) - K * H;
  const Eigen::MatrixXd C = IKH * S * IKH.transpose() + K * R.asDiagonal() * K.transpose();

  // Rounding: the two computations take different routes through ~60
  // products of 5x5 matrices whose entries span 1e-8..1e-4 (variances).
  // States: 1e-9 of each one's own sigma (seen: 3e-10). Covariances, as a
  // fraction of sqrt(P_ii P_jj): before the first shot the smoothed Iv, Ip
  // variances are 500x below their prediction from the prior, and the RTS
  // correction C m2 C^T that removes that much goes through the inverse of
  // a predicted covariance whose condition number on the correlation scale
  // is ~1e6: 1e-16 x 1e6 x 500 ~ 5e-8 (seen: 4.9e-8 there, 3e-11 after the
  // first shot), so 1e-6. A modelling error is well above both: a shot
  // variance r off by 0.1 % alone moves the states by 5e-6 sigma and the
  // covariances by 2e-6.
  std::size_t k = 0;
  double worst_x = 0.0, worst_P = 0.0;
  for (int i = 0; i < n; ++i) {
    if (s.kind[i] != 0) continue;
    REQUIRE(k < c.out.size());
    const smoother::SmoothedSample& o = c.out[k++];
    REQUIRE(o.t_ns == s.t[static_cast<std::size_t>(i)]);
    const Mat5 Pb = C.block<5, 5>(5 * i, 5 * i);
    for (int q = 0; q < 5; ++q) {
      const double sd = std::sqrt(Pb(q, q));
      if (sd > 0.0) worst_x = std::max(worst_x, std::fabs(o.x(q) - X(5 * i + q)) / sd);
    }
    worst_P = std::max(worst_P, max_rel(o.P, Pb));
  }
  CHECK(k == c.out.size());
  INFO("worst state difference / sigma " << worst_x << ", covariance " << worst_P);
  CHECK(worst_x < 1e-9);
  CHECK(worst_P < 1e-6);
}

TEST_CASE("smoother: an empty session or one without an accepted shot is refused with a reason", "[smoother]") {
  smoother::SmootherConfig cfg;
  Collect c;
  {
    smoother::SessionRecorder rec;
    std::string err;
    REQUIRE(rec.open(err));
    const smoother::SmoothResult r = smoother::smooth_session(rec, cfg, c);
    CHECK_FALSE(r.ok);
    CHECK(r.error.find("empty session") != std::string::npos);
  }
  {
    smoother::SessionRecorder rec;
    std::string err;
    REQUIRE(rec.open(err));
    rec.on_sample(0, 9.8);
    rec.on_sample(5'000'000, 9.8);
    const smoother::SmoothResult r = smoother::smooth_session(rec, cfg, c);
    CHECK_FALSE(r.ok);
    CHECK(r.error.find("no accepted shot") != std::string::npos);
  }
  {
    smoother::SessionRecorder rec;
    std::string err;
    REQUIRE(rec.open(err));
    rec.on_sample(0, std::nan(""));
    const smoother::SmoothResult r = smoother::smooth_session(rec, cfg, c);
    CHECK_FALSE(r.ok);
    CHECK(r.error.find("non-finite") != std::string::npos);
  }
  CHECK(c.out.empty());
}
