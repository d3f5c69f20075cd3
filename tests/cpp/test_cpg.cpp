#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "snake/cpg.hpp"
#include "snake/validate.hpp"

namespace {

using snake::FeedbackForm;
using snake::MatsuokaBatch;
using snake::MatsuokaNetwork;
using snake::MatsuokaParams;
using snake::RowMatrixXd;

RowMatrixXd constant_row(int n, double v) { return RowMatrixXd::Constant(1, n, v); }

// The right-hand side written out independently of the kernel, from the paper's
// equations, so a sign or index slip in the kernel shows up here.
RowMatrixXd reference_derivative(const RowMatrixXd& s, const Eigen::MatrixXd& w,
                                 const MatsuokaParams& p, FeedbackForm form, const RowMatrixXd& ue,
                                 const RowMatrixXd& uf, const RowMatrixXd& pe,
                                 const RowMatrixXd& pf, double kf) {
  const int n = static_cast<int>(s.cols());
  RowMatrixXd d(4, n);
  for (int i = 0; i < n; ++i) {
    const double ze = std::max(0.0, s(0, i)), zf = std::max(0.0, s(1, i));
    double ce = 0, cf = 0;
    for (int j = 0; j < n; ++j) ce += w(i, j) * s(2, j), cf += w(i, j) * s(3, j);
    const double mpf = form == FeedbackForm::kMPF ? 1.0 : 0.0;
    const double af = form == FeedbackForm::kAF ? 1.0 : 0.0;
    d(0, i) = (-s(0, i) - p.a * zf - p.b * s(2, i) - ce + ue(0, i) + mpf * p.b * pe(0, i) + p.c) /
              (kf * p.tau_r);
    d(1, i) = (-s(1, i) - p.a * ze - p.b * s(3, i) - cf + uf(0, i) + mpf * p.b * pf(0, i) + p.c) /
              (kf * p.tau_r);
    d(2, i) = (ze - s(2, i) - af * pe(0, i)) / (kf * p.tau_a);
    d(3, i) = (zf - s(3, i) - af * pf(0, i)) / (kf * p.tau_a);
  }
  return d;
}

TEST(FeedbackForm, ParsesKnownNamesAndRejectsOthers) {
  EXPECT_EQ(snake::parse_feedback_form("AF"), FeedbackForm::kAF);
  EXPECT_EQ(snake::parse_feedback_form("mpf"), FeedbackForm::kMPF);
  EXPECT_EQ(snake::parse_feedback_form("none"), FeedbackForm::kNone);
  EXPECT_THROW(snake::parse_feedback_form("afx"), std::invalid_argument);
}

TEST(Coupling, DefaultIsTheChainOfTableI) {
  const Eigen::MatrixXd w = snake::default_coupling(4, MatsuokaParams{});
  EXPECT_DOUBLE_EQ(w(1, 0), 8.8669);
  EXPECT_DOUBLE_EQ(w(0, 1), 0.7844);
  EXPECT_DOUBLE_EQ(w(3, 2), 8.8669);
  EXPECT_DOUBLE_EQ(w(2, 3), 0.7844);
  EXPECT_DOUBLE_EQ(w.diagonal().norm(), 0.0);
  EXPECT_DOUBLE_EQ(w(0, 2), 0.0);
  EXPECT_DOUBLE_EQ(w(3, 0), 0.0);
}

TEST(Coupling, HeadLeadingIsTheTranspose) {
  MatsuokaParams p;
  p.w_desc = 3.0;
  p.w_asc = 0.25;
  const Eigen::MatrixXd w = snake::head_leading_coupling(5, p);
  EXPECT_TRUE(w.isApprox(snake::default_coupling(5, p).transpose(), 0.0));
  EXPECT_DOUBLE_EQ(w(0, 1), 3.0);  // strong weight from the tail-side neighbour
  EXPECT_DOUBLE_EQ(w(1, 0), 0.25);
}

// A tiny step is an Euler step to O(dt^2): (s1 - s0) / dt must match the
// reference right-hand side to ~dt * |f'| (1e-7 here, tolerance 1e-5).
class Equations : public ::testing::TestWithParam<FeedbackForm> {};

TEST_P(Equations, StepMatchesThePaperRightHandSide) {
  const FeedbackForm form = GetParam();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  MatsuokaParams p;
  Eigen::MatrixXd w(4, 4);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) w(i, j) = uni(rng);  // dense, asymmetric: catches W vs W^T
  MatsuokaNetwork net(4, p, form, w);
  RowMatrixXd s(4, 4);
  for (int k = 0; k < 16; ++k) s.data()[k] = uni(rng);
  net.set_state(s);
  RowMatrixXd ue(1, 4), uf(1, 4), pe(1, 4), pf(1, 4);
  for (int i = 0; i < 4; ++i) ue(0, i) = uni(rng), uf(0, i) = uni(rng), pe(0, i) = 0.5 + 0.5 * uni(rng),
                             pf(0, i) = 0.5 + 0.5 * uni(rng);
  const double kf = 1.3, dt = 1e-7;
  net.step(dt, ue.row(0).transpose(), uf.row(0).transpose(), pe.row(0).transpose(),
           pf.row(0).transpose(), kf);
  const RowMatrixXd numeric = (net.state() - s) / dt;
  const RowMatrixXd expected = reference_derivative(s, w, p, form, ue, uf, pe, pf, kf);
  EXPECT_LT((numeric - expected).cwiseAbs().maxCoeff(), 1e-5);
}

INSTANTIATE_TEST_SUITE_P(AllForms, Equations,
                         ::testing::Values(FeedbackForm::kNone, FeedbackForm::kAF,
                                           FeedbackForm::kMPF));

// RK4 is 4th order: halving dt divides the error at a fixed time by ~16. Run
// 0.05 s from a state where no x crosses the kink of max(0, x) (a crossing
// drops the local order, so the test keeps clear of it).
TEST(Integration, IsFourthOrder) {
  RowMatrixXd s0(4, 4);
  s0 << 2.0, 1.8, 2.2, 1.9, -2.0, -1.5, -1.7, -1.4, 0.3, 0.2, 0.25, 0.35, 0.1, 0.05, 0.15, 0.1;
  auto run = [&](double dt) {
    MatsuokaNetwork net(4, MatsuokaParams{}, FeedbackForm::kAF);
    net.set_state(s0);
    const int steps = static_cast<int>(std::lround(0.05 / dt));
    for (int t = 0; t < steps; ++t)
      net.step(dt, Eigen::VectorXd::Constant(4, 0.3), Eigen::VectorXd::Constant(4, 0.1),
               Eigen::VectorXd::Constant(4, 0.2), Eigen::VectorXd::Zero(4), 1.0);
    return RowMatrixXd(net.state());
  };
  const RowMatrixXd ref = run(0.05 / 4096);
  const double e1 = (run(0.05 / 8) - ref).norm();
  const double e2 = (run(0.05 / 16) - ref).norm();
  EXPECT_GT(e1 / e2, 14.0);  // measured 15.97; 14..18 allows for round-off only
  EXPECT_LT(e1 / e2, 18.0);
}

// With constant symmetric tonic input the network must keep oscillating:
// each link changes sign regularly over 30 s and the period is a few seconds
// (tau_a = 1.77 s, so the natural period is of order 2 pi sqrt(tau_r tau_a) ~ 7 s).
TEST(Dynamics, FreeOscillationIsSustained) {
  MatsuokaNetwork net(4, MatsuokaParams{}, FeedbackForm::kNone);
  const double dt = 0.01;
  const RowMatrixXd z = net.rollout(dt, 3000, constant_row(4, 0.5), constant_row(4, 0.5),
                                    constant_row(4, 0.0), constant_row(4, 0.0),
                                    Eigen::VectorXd::Constant(1, 1.0));
  for (int i = 0; i < 4; ++i) {
    int crossings = 0;
    for (int t = 1500; t < 3000; ++t) crossings += (z(t - 1, i) < 0) != (z(t, i) < 0);
    EXPECT_GE(crossings, 4) << "link " << i;  // >= 2 periods in the last 15 s
    EXPECT_GT(z.col(i).tail(1500).cwiseAbs().maxCoeff(), 0.05) << "link " << i;
  }
}

TEST(Dynamics, FrequencyRatioSlowsTheOscillation) {
  auto crossings = [](double kf) {
    MatsuokaNetwork net(4, MatsuokaParams{}, FeedbackForm::kNone);
    const RowMatrixXd z = net.rollout(0.01, 6000, constant_row(4, 0.5), constant_row(4, 0.5),
                                      constant_row(4, 0.0), constant_row(4, 0.0),
                                      Eigen::VectorXd::Constant(1, kf));
    int c = 0;
    for (int t = 2001; t < 6000; ++t) c += (z(t - 1, 0) < 0) != (z(t, 0) < 0);
    return c;
  };
  // Kf scales every time constant, so the period scales with Kf: 2x Kf -> half the
  // crossings (+-2 for where the window cuts the cycle).
  const int fast = crossings(1.0), slow = crossings(2.0);
  EXPECT_NEAR(fast, 2 * slow, 2);
}

TEST(Dynamics, AfAndMpfEqualNoneWithoutFeedback) {
  const auto zero = constant_row(4, 0.0);
  RowMatrixXd ref;
  for (FeedbackForm form : {FeedbackForm::kNone, FeedbackForm::kAF, FeedbackForm::kMPF}) {
    MatsuokaNetwork net(4, MatsuokaParams{}, form);
    const RowMatrixXd z = net.rollout(0.02, 500, constant_row(4, 0.4), constant_row(4, 0.6), zero,
                                      zero, Eigen::VectorXd::Constant(1, 1.0));
    if (ref.size() == 0) ref = z;
    EXPECT_EQ((z - ref).cwiseAbs().maxCoeff(), 0.0);
  }
}

// Case I of the paper: feedback on the extensor side only pushes the output to
// the extensor side (positive mean z) in both feedback forms.
TEST(Dynamics, OneSidedFeedbackBiasesTowardsThatSide) {
  for (FeedbackForm form : {FeedbackForm::kAF, FeedbackForm::kMPF}) {
    MatsuokaNetwork net(4, MatsuokaParams{}, form);
    const RowMatrixXd z =
        net.rollout(0.02, 1000, constant_row(4, 0.5), constant_row(4, 0.5), constant_row(4, 1.0),
                    constant_row(4, 0.0), Eigen::VectorXd::Constant(1, 1.0));
    EXPECT_GT(z.bottomRows(500).mean(), 0.3) << snake::feedback_form_name(form);
  }
}

TEST(Validation, BadInputLeavesStateUnchanged) {
  MatsuokaNetwork net;
  const RowMatrixXd before = net.state();
  const Eigen::VectorXd ok = Eigen::VectorXd::Constant(4, 0.5);
  Eigen::VectorXd nan = ok;
  nan[2] = std::nan("");
  EXPECT_THROW(net.step(0.01, nan, ok, ok, ok, 1.0), std::invalid_argument);
  EXPECT_THROW(net.step(0.01, ok, ok, ok, ok * INFINITY, 1.0), std::invalid_argument);
  EXPECT_THROW(net.step(0.0, ok, ok, ok, ok, 1.0), std::invalid_argument);
  EXPECT_THROW(net.step(-0.1, ok, ok, ok, ok, 1.0), std::invalid_argument);
  EXPECT_THROW(net.step(0.01, ok, ok, ok, ok, 0.0), std::invalid_argument);
  EXPECT_THROW(net.step(0.01, Eigen::VectorXd::Zero(3), ok, ok, ok, 1.0), std::invalid_argument);
  // A step so large it diverges is rejected after integrating, before committing.
  EXPECT_THROW(net.step(1e200, ok, ok, ok, ok, 1.0), std::invalid_argument);
  EXPECT_EQ((net.state() - before).norm(), 0.0);
  EXPECT_THROW(net.rollout(0.01, 10, RowMatrixXd::Zero(5, 4), constant_row(4, 0), constant_row(4, 0),
                           constant_row(4, 0), Eigen::VectorXd::Constant(1, 1.0)),
               std::invalid_argument);
  EXPECT_EQ((net.state() - before).norm(), 0.0);
  MatsuokaParams bad;
  bad.tau_a = 0.0;
  EXPECT_THROW(MatsuokaNetwork(4, bad), std::invalid_argument);
  EXPECT_THROW(MatsuokaNetwork(4, MatsuokaParams{}, FeedbackForm::kAF, Eigen::MatrixXd::Zero(3, 3)),
               std::invalid_argument);
}

TEST(Validation, InputMagnitudeIsBounded) {
  // snake::detail::kInputLimit: |u|, |p|, kf above 1e6 are refused before integrating, so a
  // finite but absurd input (1e300) can no longer drive the state to 1e298.
  MatsuokaNetwork net;
  const RowMatrixXd before = net.state();
  const Eigen::VectorXd ok = Eigen::VectorXd::Constant(4, 0.5);
  const Eigen::VectorXd huge = Eigen::VectorXd::Constant(4, 1e300);
  Eigen::VectorXd over = ok;
  over[1] = -1.000001e6;
  EXPECT_THROW(net.step(0.01, huge, ok, ok, ok, 1.0), std::invalid_argument);
  EXPECT_THROW(net.step(0.01, ok, over, ok, ok, 1.0), std::invalid_argument);
  EXPECT_THROW(net.step(0.01, ok, ok, huge, ok, 1.0), std::invalid_argument);
  EXPECT_THROW(net.step(0.01, ok, ok, ok, ok, 2e6), std::invalid_argument);
  EXPECT_THROW(net.rollout(0.01, 3, constant_row(4, 1e300), constant_row(4, 0), constant_row(4, 0),
                           constant_row(4, 0), Eigen::VectorXd::Constant(1, 1.0)),
               std::invalid_argument);
  EXPECT_EQ((net.state() - before).norm(), 0.0);
  // The bound itself is accepted, and the state stays of the input's order: x -> u at rest.
  const Eigen::VectorXd limit = Eigen::VectorXd::Constant(4, snake::detail::kInputLimit);
  for (int k = 0; k < 200; ++k) net.step(0.01, limit, ok, ok, ok, 1.0);
  EXPECT_TRUE(net.state().allFinite());
  EXPECT_LE(net.state().cwiseAbs().maxCoeff(), 2.0 * snake::detail::kInputLimit);
}

TEST(Batch, MatchesIndependentNetworks) {
  const int batch = 3;
  MatsuokaBatch many(batch, 4, MatsuokaParams{}, FeedbackForm::kMPF);
  std::vector<MatsuokaNetwork> single(batch, MatsuokaNetwork(4, MatsuokaParams{}, FeedbackForm::kMPF));
  RowMatrixXd ue(batch, 4), uf(batch, 4), pe(batch, 4), pf(batch, 4);
  Eigen::VectorXd kf(batch);
  for (int k = 0; k < batch; ++k) {
    ue.row(k).setConstant(0.2 * k);
    uf.row(k).setConstant(0.5 - 0.1 * k);
    pe.row(k).setConstant(k == 1 ? 0.8 : 0.0);
    pf.row(k).setConstant(k == 2 ? 0.6 : 0.0);
    kf[k] = 0.8 + 0.3 * k;
  }
  for (int t = 0; t < 200; ++t) {
    const RowMatrixXd z = many.step(0.02, ue, uf, pe, pf, kf);
    for (int k = 0; k < batch; ++k) {
      const Eigen::VectorXd zk = single[k].step(0.02, ue.row(k).transpose(), uf.row(k).transpose(),
                                                pe.row(k).transpose(), pf.row(k).transpose(), kf[k]);
      ASSERT_EQ((z.row(k).transpose() - zk).cwiseAbs().maxCoeff(), 0.0);
    }
  }
}

}  // namespace
