#include "snake/reflex.hpp"

#include <algorithm>
#include <cmath>

#include "snake/validate.hpp"

namespace snake {

using detail::fail;

namespace {
void check_gain(double a) { detail::require_positive(a, "a"); }

void check_sides(const Eigen::Ref<const RowMatrixXd>& left,
                 const Eigen::Ref<const RowMatrixXd>& right) {
  if (left.cols() != kSensorsPerSide)
    fail("left must have ", kSensorsPerSide, " sensor values per sample, got ", left.cols());
  detail::require_shape(right, left.rows(), left.cols(), "right");
  detail::require_all_finite(left, "left");
  detail::require_all_finite(right, "right");
}

void check_eps(double eps) {
  detail::require_finite(eps, "eps");
  if (eps < 0.0) fail("eps must be >= 0, got ", eps);
}

// Sensor columns of body k in a (B, 6) side: B1 has two (0, 1), Bk one (k + 1).
double body_square_sum(const Eigen::Ref<const RowMatrixXd>& side, Eigen::Index r, int k) {
  if (k == 0) return side(r, 0) * side(r, 0) + side(r, 1) * side(r, 1);
  return side(r, k + 1) * side(r, k + 1);
}

// link_contact_triggered on inputs already checked.
RowMatrixXd link_gate(const Eigen::Ref<const RowMatrixXd>& left,
                      const Eigen::Ref<const RowMatrixXd>& right, double eps) {
  const auto& sets = reflex_sets();
  RowMatrixXd fired = RowMatrixXd::Zero(left.rows(), kNumLinks);
  for (Eigen::Index r = 0; r < left.rows(); ++r) {
    for (int i = 0; i < kNumLinks; ++i) {
      double sq = 0.0;
      for (int k : sets[i]) sq += body_square_sum(left, r, k) + body_square_sum(right, r, k);
      fired(r, i) = std::sqrt(sq) > eps ? 1.0 : 0.0;
    }
  }
  return fired;
}
}  // namespace

double normalize_force(double force, double a) {
  check_gain(a);
  detail::require_finite(force, "force");
  return std::tanh(0.5 * a * std::abs(force));
}

Eigen::ArrayXd normalize_force(const Eigen::Ref<const Eigen::ArrayXd>& force, double a) {
  check_gain(a);
  detail::require_all_finite(force, "force");
  return (0.5 * a * force.abs()).tanh();
}

RowMatrixXd contact_vector(const Eigen::Ref<const RowMatrixXd>& left,
                           const Eigen::Ref<const RowMatrixXd>& right) {
  check_sides(left, right);
  RowMatrixXd n(left.rows(), kNumBodies);
  n.col(0) = left.col(0) + left.col(1) - right.col(0) - right.col(1);
  n.rightCols(kNumBodies - 1) = left.rightCols(kNumBodies - 1) - right.rightCols(kNumBodies - 1);
  return n;
}

const std::array<std::vector<int>, kNumLinks>& reflex_sets() {
  static const std::array<std::vector<int>, kNumLinks> sets{
      std::vector<int>{0}, std::vector<int>{1, 2}, std::vector<int>{2, 3, 4}, std::vector<int>{4}};
  return sets;
}

const std::array<double, kNumBodies>& reflex_markers() {
  static const std::array<double, kNumBodies> markers{-1.0, -1.0, 1.0, 1.0, -1.0};
  return markers;
}

FeedbackPair local_reflex(const Eigen::Ref<const RowMatrixXd>& contact, double delta) {
  if (contact.cols() != kNumBodies)
    fail("contact vector N must have ", kNumBodies, " values per sample, got ", contact.cols());
  detail::require_all_finite(contact, "N");
  detail::require_positive(delta, "delta");
  const auto& sets = reflex_sets();
  const auto& marker = reflex_markers();
  FeedbackPair p{RowMatrixXd::Zero(contact.rows(), kNumLinks),
                 RowMatrixXd::Zero(contact.rows(), kNumLinks)};
  for (Eigen::Index r = 0; r < contact.rows(); ++r) {
    for (int i = 0; i < kNumLinks; ++i) {
      double total = 0.0, to_e = 0.0, to_f = 0.0;
      for (int k : sets[i]) {
        const double nk = contact(r, k);
        const double signed_marker = marker[k] * nk;
        total += std::abs(nk);
        if (signed_marker < 0.0) to_e += std::abs(nk);  // I^e = max(0, -sgn(J N)) = 1
        if (signed_marker > 0.0) to_f += std::abs(nk);  // I^f = max(0,  sgn(J N)) = 1
      }
      p.p_e(r, i) = to_e / (total + delta);
      p.p_f(r, i) = to_f / (total + delta);
    }
  }
  return p;
}

int regulator_action_size(RegulatorAction mapping) {
  return mapping == RegulatorAction::kIndependent ? 2 * kNumLinks : kNumLinks;
}

FeedbackPair decode_regulator_action(const Eigen::Ref<const RowMatrixXd>& actions,
                                     RegulatorAction mapping) {
  const int size = regulator_action_size(mapping);
  if (actions.cols() != size)
    fail("regulator action must have ", size, " values per sample, got ", actions.cols());
  detail::require_all_finite(actions, "action");
  FeedbackPair p;
  if (mapping == RegulatorAction::kIndependent) {
    p.p_e = actions.leftCols(kNumLinks).cwiseMax(0.0).cwiseMin(1.0);
    p.p_f = actions.rightCols(kNumLinks).cwiseMax(0.0).cwiseMin(1.0);
    return p;
  }
  p.p_e = (1.0 + (-actions.array()).exp()).inverse().matrix();
  p.p_f = (1.0 - p.p_e.array()).matrix();
  return p;
}

RowMatrixXd encode_regulator_action(const Eigen::Ref<const RowMatrixXd>& p_e,
                                    const Eigen::Ref<const RowMatrixXd>& p_f,
                                    RegulatorAction mapping, double q_min) {
  if (p_e.cols() != kNumLinks)
    fail("p_e must have ", kNumLinks, " values per sample, got ", p_e.cols());
  detail::require_shape(p_f, p_e.rows(), p_e.cols(), "p_f");
  detail::require_all_finite(p_e, "p_e");
  detail::require_all_finite(p_f, "p_f");
  if ((p_e.array() < 0.0).any() || (p_e.array() > 1.0).any() || (p_f.array() < 0.0).any() ||
      (p_f.array() > 1.0).any())
    fail("p_e and p_f must lie in [0, 1]");
  if (mapping == RegulatorAction::kIndependent) {
    RowMatrixXd a(p_e.rows(), 2 * kNumLinks);
    a << p_e, p_f;
    return a;
  }
  if (!(q_min > 0.0 && q_min < 0.5)) fail("q_min must be in (0, 0.5), got ", q_min);
  RowMatrixXd a = RowMatrixXd::Zero(p_e.rows(), kNumLinks);
  for (Eigen::Index r = 0; r < p_e.rows(); ++r) {
    for (int i = 0; i < kNumLinks; ++i) {
      const double total = p_e(r, i) + p_f(r, i);
      if (total <= 0.0) continue;
      const double q = std::min(std::max(p_e(r, i) / total, q_min), 1.0 - q_min);
      a(r, i) = std::log(q / (1.0 - q));
    }
  }
  return a;
}

std::vector<bool> contact_triggered(const Eigen::Ref<const RowMatrixXd>& force, double eps) {
  check_eps(eps);
  detail::require_all_finite(force, "f");
  std::vector<bool> out(static_cast<size_t>(force.rows()));
  for (Eigen::Index r = 0; r < force.rows(); ++r) out[r] = force.row(r).norm() > eps;
  return out;
}

RowMatrixXd link_contact_triggered(const Eigen::Ref<const RowMatrixXd>& left,
                                   const Eigen::Ref<const RowMatrixXd>& right, double eps) {
  check_sides(left, right);
  check_eps(eps);
  return link_gate(left, right, eps);
}

RowMatrixXd regulator_gate(const Eigen::Ref<const RowMatrixXd>& left,
                           const Eigen::Ref<const RowMatrixXd>& right, double eps,
                           RegulatorTrigger trigger) {
  check_sides(left, right);
  check_eps(eps);
  if (trigger == RegulatorTrigger::kPerLink) return link_gate(left, right, eps);
  RowMatrixXd both(left.rows(), 2 * kSensorsPerSide);
  both << left, right;
  const std::vector<bool> fired = contact_triggered(both, eps);
  RowMatrixXd gate = RowMatrixXd::Zero(left.rows(), kNumLinks);
  for (Eigen::Index r = 0; r < left.rows(); ++r)
    if (fired[static_cast<size_t>(r)]) gate.row(r).setOnes();
  return gate;
}

FeedbackPair regulator_feedback(const Eigen::Ref<const RowMatrixXd>& actions,
                                const Eigen::Ref<const RowMatrixXd>& left,
                                const Eigen::Ref<const RowMatrixXd>& right, double eps,
                                RegulatorTrigger trigger, RegulatorAction mapping) {
  if (actions.rows() != left.rows())
    fail("actions have ", actions.rows(), " samples but the readings ", left.rows());
  const RowMatrixXd gate = regulator_gate(left, right, eps, trigger);
  FeedbackPair p = decode_regulator_action(actions, mapping);
  p.p_e = p.p_e.cwiseProduct(gate);
  p.p_f = p.p_f.cwiseProduct(gate);
  return p;
}

}  // namespace snake
