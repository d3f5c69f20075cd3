#include <gtest/gtest.h>

#include <cmath>

#include "snake/contact_gate.hpp"
#include "snake/reflex.hpp"

namespace {

using snake::RowMatrixXd;

RowMatrixXd row(std::initializer_list<double> values) {
  RowMatrixXd m(1, static_cast<Eigen::Index>(values.size()));
  Eigen::Index k = 0;
  for (double v : values) m(0, k++) = v;
  return m;
}

TEST(NormalizeForce, IsZeroAtRestAndSaturates) {
  EXPECT_DOUBLE_EQ(snake::normalize_force(0.0, 2.0), 0.0);
  EXPECT_NEAR(snake::normalize_force(1.0, 2.0), 2.0 / (1.0 + std::exp(-2.0)) - 1.0, 1e-15);
  EXPECT_DOUBLE_EQ(snake::normalize_force(-1.0, 2.0), snake::normalize_force(1.0, 2.0));
  EXPECT_NEAR(snake::normalize_force(50.0, 2.0), 1.0, 1e-12);
  EXPECT_LT(snake::normalize_force(0.5, 2.0), snake::normalize_force(0.6, 2.0));
  EXPECT_THROW(snake::normalize_force(1.0, 0.0), std::invalid_argument);
  EXPECT_THROW(snake::normalize_force(NAN, 1.0), std::invalid_argument);
}

TEST(ContactVector, HeadSumsTwoPairs) {
  const RowMatrixXd n = snake::contact_vector(row({0.1, 0.2, 0.3, 0.0, 0.5, 0.0}),
                                              row({0.05, 0.0, 0.0, 0.4, 0.5, 0.9}));
  EXPECT_NEAR(n(0, 0), 0.25, 1e-15);
  EXPECT_NEAR(n(0, 1), 0.3, 1e-15);
  EXPECT_NEAR(n(0, 2), -0.4, 1e-15);
  EXPECT_NEAR(n(0, 3), 0.0, 1e-15);
  EXPECT_NEAR(n(0, 4), -0.9, 1e-15);
  EXPECT_THROW(snake::contact_vector(RowMatrixXd::Zero(1, 5), RowMatrixXd::Zero(1, 5)),
               std::invalid_argument);
}

TEST(LocalReflex, NoContactNoFeedback) {
  const auto p = snake::local_reflex(RowMatrixXd::Zero(1, 5));
  EXPECT_EQ(p.p_e.norm(), 0.0);
  EXPECT_EQ(p.p_f.norm(), 0.0);
}

// Left contact on the head (N1 > 0) activates L1's extensor (same side), so the
// left chamber inflates and the head bends away to the right (Case I).
TEST(LocalReflex, HeadContactFeedsTheSameSide) {
  const auto p = snake::local_reflex(row({0.7, 0, 0, 0, 0}));
  EXPECT_NEAR(p.p_e(0, 0), 1.0, 1e-5);
  EXPECT_EQ(p.p_f(0, 0), 0.0);
  EXPECT_EQ(p.p_e.rightCols(3).norm() + p.p_f.rightCols(3).norm(), 0.0);
}

TEST(LocalReflex, TailContactReachesL3AndL4) {
  const auto p = snake::local_reflex(row({0, 0, 0, 0, -0.6}));  // right contact on B5
  EXPECT_NEAR(p.p_f(0, 3), 1.0, 1e-5);  // L4 same side
  EXPECT_NEAR(p.p_f(0, 2), 1.0, 1e-5);  // L3 same side for B5
  EXPECT_EQ(p.p_e(0, 2) + p.p_e(0, 3), 0.0);
}

TEST(LocalReflex, NormalizesByTotalContact) {
  // L2 sees B2 left (0.6 -> same side, e) and B3 left (0.2 -> opposite, f): Case II.
  const auto p = snake::local_reflex(row({0, 0.6, 0.2, 0, 0}), 1e-6);
  EXPECT_NEAR(p.p_e(0, 1), 0.75, 1e-5);
  EXPECT_NEAR(p.p_f(0, 1), 0.25, 1e-5);
  EXPECT_THROW(snake::local_reflex(row({0, 0, 0, 0, 0}), 0.0), std::invalid_argument);
}

TEST(Decoder, IsALogisticPair) {
  const auto p = snake::decode_regulator_action(row({0.0, 2.0, -2.0, 800.0}));
  EXPECT_DOUBLE_EQ(p.p_e(0, 0), 0.5);
  EXPECT_NEAR(p.p_e(0, 1), 1.0 / (1.0 + std::exp(-2.0)), 1e-15);
  EXPECT_NEAR(p.p_e(0, 2) + p.p_e(0, 1), 1.0, 1e-15);
  EXPECT_DOUBLE_EQ(p.p_e(0, 3), 1.0);
  EXPECT_NEAR((p.p_e + p.p_f).array().maxCoeff(), 1.0, 1e-15);
}

// The independent mapping's range holds "no feedback", the local reflex exactly and graded
// bends: the three things the paper's p_e + p_f = 1 cannot all give.
TEST(Decoder, IndependentHoldsNoFeedbackTheReflexAndGradedBends) {
  using snake::RegulatorAction;
  EXPECT_EQ(snake::regulator_action_size(RegulatorAction::kPaper), 4);
  EXPECT_EQ(snake::regulator_action_size(RegulatorAction::kIndependent), 8);
  const auto none = snake::decode_regulator_action(RowMatrixXd::Constant(1, 8, -0.3),
                                                   RegulatorAction::kIndependent);
  EXPECT_EQ(none.p_e.norm() + none.p_f.norm(), 0.0);
  const auto graded = snake::decode_regulator_action(row({0.25, 1.0, 7.0, 0.0, 0.0, 0.5, -1.0, 0.1}),
                                                     RegulatorAction::kIndependent);
  EXPECT_EQ(graded.p_e, row({0.25, 1.0, 1.0, 0.0}));
  EXPECT_EQ(graded.p_f, row({0.0, 0.5, 0.0, 0.1}));
  // the reflex of a mixed contact on L2 (Case II) and of a tail contact, encoded then decoded
  const auto reflex = snake::local_reflex(row({0.7, 0.6, 0.2, 0, -0.6}));
  const RowMatrixXd a =
      snake::encode_regulator_action(reflex.p_e, reflex.p_f, RegulatorAction::kIndependent);
  const auto back = snake::decode_regulator_action(a, RegulatorAction::kIndependent);
  EXPECT_EQ(back.p_e, reflex.p_e);
  EXPECT_EQ(back.p_f, reflex.p_f);
  EXPECT_THROW(snake::decode_regulator_action(row({0, 0, 0, 0}), RegulatorAction::kIndependent),
               std::invalid_argument);
  EXPECT_THROW(snake::decode_regulator_action(RowMatrixXd::Zero(1, 8), RegulatorAction::kPaper),
               std::invalid_argument);
}

TEST(Decoder, PaperEncodingKeepsTheReflexShare) {
  using snake::RegulatorAction;
  const RowMatrixXd p_e = row({0.75, 1.0, 0.0, 0.0}), p_f = row({0.25, 0.0, 1.0, 0.0});
  const RowMatrixXd a = snake::encode_regulator_action(p_e, p_f, RegulatorAction::kPaper, 0.02);
  EXPECT_NEAR(a(0, 0), std::log(3.0), 1e-12);
  EXPECT_NEAR(a(0, 1), std::log(0.98 / 0.02), 1e-12);  // one-sided: clipped share
  EXPECT_NEAR(a(0, 2), -std::log(0.98 / 0.02), 1e-12);
  EXPECT_EQ(a(0, 3), 0.0);  // no reflex: the neutral action
  EXPECT_NEAR(snake::decode_regulator_action(a).p_e(0, 0), 0.75, 1e-12);
  EXPECT_THROW(snake::encode_regulator_action(row({1.5, 0, 0, 0}), p_f, RegulatorAction::kPaper),
               std::invalid_argument);
  EXPECT_THROW(snake::encode_regulator_action(p_e, p_f, RegulatorAction::kPaper, 0.5),
               std::invalid_argument);
}

TEST(Trigger, ComparesTheNorm) {
  RowMatrixXd f(2, 2);
  f << 0.3, 0.4, 0.1, 0.1;
  const auto hit = snake::contact_triggered(f, 0.45);
  EXPECT_TRUE(hit[0]);  // norm 0.5
  EXPECT_FALSE(hit[1]);
  EXPECT_THROW(snake::contact_triggered(f, -1.0), std::invalid_argument);
}

TEST(Trigger, PerLinkUsesTheReflexSets) {
  // Only B3's left sensor (column 3) touches: it belongs to D2 = {B2, B3} and D3 = {B3, B4, B5}.
  RowMatrixXd left = RowMatrixXd::Zero(2, 6), right = RowMatrixXd::Zero(2, 6);
  left(0, 3) = 0.3;
  right(1, 1) = 0.04;  // B1's second right sensor, below eps = 0.05 on its own
  right(1, 0) = 0.04;  // with the first: norm 0.057 > eps -> L1 fires
  const RowMatrixXd fired = snake::link_contact_triggered(left, right, 0.05);
  EXPECT_EQ(fired.row(0), row({0, 1, 1, 0}));
  EXPECT_EQ(fired.row(1), row({1, 0, 0, 0}));
  EXPECT_THROW(snake::link_contact_triggered(left, right, -0.1), std::invalid_argument);
}

TEST(RegulatorFeedback, GatesTheDecoderByTheTrigger) {
  RowMatrixXd left = RowMatrixXd::Zero(1, 6), right = RowMatrixXd::Zero(1, 6);
  left(0, 3) = 0.3;
  const RowMatrixXd a = row({2.0, -2.0, 0.0, 1.0});
  const auto decoded = snake::decode_regulator_action(a);
  const auto global =
      snake::regulator_feedback(a, left, right, 0.05, snake::RegulatorTrigger::kGlobal);
  EXPECT_EQ(global.p_e, decoded.p_e);  // any contact: the paper's rule, all links
  EXPECT_EQ(global.p_f, decoded.p_f);
  const auto local =
      snake::regulator_feedback(a, left, right, 0.05, snake::RegulatorTrigger::kPerLink);
  EXPECT_EQ(local.p_e, row({0.0, decoded.p_e(0, 1), decoded.p_e(0, 2), 0.0}));
  EXPECT_EQ(local.p_f, row({0.0, decoded.p_f(0, 1), decoded.p_f(0, 2), 0.0}));
  const auto quiet = snake::regulator_feedback(a, RowMatrixXd::Zero(1, 6), RowMatrixXd::Zero(1, 6),
                                               0.05, snake::RegulatorTrigger::kGlobal);
  EXPECT_EQ(quiet.p_e.cwiseAbs().maxCoeff() + quiet.p_f.cwiseAbs().maxCoeff(), 0.0);
  // the independent mapping through the same gate: p = 0 is a choice on a triggered link
  const RowMatrixXd b = row({0.0, 0.4, 0.9, 0.2, 0.0, 0.0, 0.3, 0.0});
  const auto chosen = snake::regulator_feedback(b, left, right, 0.05,
                                                snake::RegulatorTrigger::kPerLink,
                                                snake::RegulatorAction::kIndependent);
  EXPECT_EQ(chosen.p_e, row({0.0, 0.4, 0.9, 0.0}));
  EXPECT_EQ(chosen.p_f, row({0.0, 0.0, 0.3, 0.0}));
  EXPECT_EQ(snake::regulator_gate(left, right, 0.05, snake::RegulatorTrigger::kPerLink),
            row({0, 1, 1, 0}));
  EXPECT_EQ(snake::regulator_gate(left, right, 0.05, snake::RegulatorTrigger::kGlobal),
            row({1, 1, 1, 1}));
  EXPECT_THROW(snake::regulator_feedback(row({0, 0, 0, 0}), RowMatrixXd::Zero(2, 6),
                                         RowMatrixXd::Zero(2, 6), 0.05,
                                         snake::RegulatorTrigger::kGlobal),
               std::invalid_argument);
}

}  // namespace

// ---- ContactGate: threshold with hysteresis before sigma(F) ----

TEST(ContactGate, NoiseBelowTheOnForceReadsZero) {
  // 0.03 / 0.015 N: the project's thresholds (ControllerSettings); 0.0026 N is the largest
  // at-rest reading of the default dipole sensor through its force model (docs/controllers.md).
  snake::ContactGate gate(2, 0.03, 0.015);
  Eigen::ArrayXd f(2);
  f << 0.0026, -0.0026;
  EXPECT_TRUE((gate.apply(f) == 0.0).all());
  EXPECT_FALSE(gate.touching()[0]);
}

TEST(ContactGate, TouchesFromOnForceUntilBelowOffForce) {
  snake::ContactGate gate(1, 0.03, 0.015);
  Eigen::ArrayXd f(1);
  const double sequence[] = {0.02, 0.03, 0.02, 0.015, 0.0149, 0.02};
  const double expected[] = {0.0, 0.03, 0.02, 0.015, 0.0, 0.0};
  for (int k = 0; k < 6; ++k) {
    f[0] = sequence[k];
    EXPECT_DOUBLE_EQ(gate.apply(f)[0], expected[k]) << "step " << k;
  }
}

TEST(ContactGate, SignIsDroppedAndResetReleases) {
  snake::ContactGate gate(1, 0.03, 0.015);
  Eigen::ArrayXd f(1);
  f[0] = -0.5;
  EXPECT_DOUBLE_EQ(gate.apply(f)[0], 0.5);
  gate.reset();
  f[0] = 0.02;  // in the hysteresis band: stays released after the reset
  EXPECT_DOUBLE_EQ(gate.apply(f)[0], 0.0);
}

TEST(ContactGate, RejectsBadArguments) {
  EXPECT_THROW(snake::ContactGate(0, 0.03, 0.015), std::invalid_argument);
  EXPECT_THROW(snake::ContactGate(1, 0.01, 0.02), std::invalid_argument);
  EXPECT_THROW(snake::ContactGate(1, 0.03, -0.1), std::invalid_argument);
  snake::ContactGate gate(2, 0.03, 0.015);
  Eigen::ArrayXd wrong(3);
  wrong.setZero();
  EXPECT_THROW(gate.apply(wrong), std::invalid_argument);
  Eigen::ArrayXd nan(2);
  nan << 0.1, std::nan("");
  EXPECT_THROW(gate.apply(nan), std::invalid_argument);
}
