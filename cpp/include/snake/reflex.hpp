// Tactile signal conditioning and contact reflexes (paper: eq. sigmaf, contact,
// localreflexiverule, decoder, and the event trigger of R2).
//
// Sides: "left" sensors feed the extensor (e) side, "right" the flexor (f) side,
// left/right taken along the robot's heading. Every batched function takes one
// sample per row, so a (1, k) matrix is the single-sample case.
#pragma once

#include <Eigen/Core>
#include <array>
#include <utility>
#include <vector>

#include "snake/cpg.hpp"

namespace snake {

constexpr int kNumBodies = 5;      ///< rigid bodies B1 (head) .. B5 (tail)
constexpr int kNumLinks = 4;       ///< soft links L1 .. L4
constexpr int kSensorsPerSide = 6; ///< [B1 sensor 1, B1 sensor 2, B2, B3, B4, B5]

/// Normalized contact signal sigma(F) = 2 / (1 + exp(-a |F|)) - 1 = tanh(a |F| / 2).
/// The paper prints 1 / (1 - exp(-a|F|)), which is infinite at F = 0; this
/// logistic reading is 0 without contact and tends to 1 for large forces.
/// F in newton, a > 0 in 1/N. Throws on non-finite F or a <= 0.
double normalize_force(double force, double a);
Eigen::ArrayXd normalize_force(const Eigen::Ref<const Eigen::ArrayXd>& force, double a);

/// Per-body contact vector N (B, 5) from normalized left/right sensors (B, 6):
/// N_1 = l1 + l2 - r1 - r2 (head, two pairs), N_k = l_k - r_k for B2..B5.
RowMatrixXd contact_vector(const Eigen::Ref<const RowMatrixXd>& left,
                           const Eigen::Ref<const RowMatrixXd>& right);

/// Which bodies' contacts reach CPG node i (0-based here; the paper's D_i are
/// 1-based: D1 = {1}, D2 = {2, 3}, D3 = {3, 4, 5}, D4 = {5}).
const std::array<std::vector<int>, kNumLinks>& reflex_sets();
/// Connection markers J (paper: [-1, -1, 1, 1, -1]): -1 feeds a body's contact to
/// the same side of the CPG node, +1 to the opposite side.
const std::array<double, kNumBodies>& reflex_markers();

/// Sensory feedback pair p_e, p_f, each (B, 4).
struct FeedbackPair {
  RowMatrixXd p_e;
  RowMatrixXd p_f;
};

/// Local reflex rule: p_i^{e,f} = sum_{k in D_i} I^{e,f}(N_k) |N_k| / (sum_{k in D_i} |N_k| + delta)
/// with I^e(N) = max(0, -sgn(J N)), I^f(N) = max(0, sgn(J N)). N: (B, 5); delta > 0.
FeedbackPair local_reflex(const Eigen::Ref<const RowMatrixXd>& contact, double delta = 1e-6);

/// How R2's (already scaled) action becomes the feedback pair.
enum class RegulatorAction {
  /// The paper: 4 values, p_e = 1 / (1 + exp(-a)), p_f = 1 - p_e. Every triggered link gets
  /// p_e + p_f = 1: no choice of "no feedback".
  kPaper,
  /// 8 values [a_e (4), a_f (4)]: p_e = clip(a_e, 0, 1), p_f = clip(a_f, 0, 1) per link.
  /// The range holds no feedback (p = 0), the local reflex exactly (its p_e, p_f in [0, 1])
  /// and every graded bend between.
  kIndependent,
};

/// Number of action values per sample of a mapping (4 or 8).
int regulator_action_size(RegulatorAction mapping);

/// R2's action decoder (see RegulatorAction). actions: (B, regulator_action_size(mapping)).
/// Returns p_e, p_f, each (B, 4).
FeedbackPair decode_regulator_action(const Eigen::Ref<const RowMatrixXd>& actions,
                                     RegulatorAction mapping = RegulatorAction::kPaper);

/// The action (B, regulator_action_size(mapping)), before the action scale, whose decoding
/// is the pair (p_e, p_f) (each (B, 4), in [0, 1]) -- exactly for kIndependent; for kPaper,
/// whose p_e + p_f = 1, the pair's share q = p_e / (p_e + p_f) clipped to [q_min, 1 - q_min]
/// as logit(q) (0 where p_e + p_f = 0). A teacher's feedback as an R2 action.
RowMatrixXd encode_regulator_action(const Eigen::Ref<const RowMatrixXd>& p_e,
                                    const Eigen::Ref<const RowMatrixXd>& p_f,
                                    RegulatorAction mapping, double q_min = 0.02);

/// Event trigger of R2 per row: ||f||_2 > eps. f: (B, k); eps >= 0.
std::vector<bool> contact_triggered(const Eigen::Ref<const RowMatrixXd>& force, double eps);

/// Per-link event trigger (B, 4), 1.0 or 0.0: link i fires when the norm of the
/// normalized readings (left and right) of the bodies in its reflex set D_i exceeds
/// eps -- the sensors the local reflex would feed to node i. left, right: (B, 6).
RowMatrixXd link_contact_triggered(const Eigen::Ref<const RowMatrixXd>& left,
                                   const Eigen::Ref<const RowMatrixXd>& right, double eps);

/// Which trigger gates R2's feedback.
enum class RegulatorTrigger {
  kGlobal,   ///< the paper: every link while ||[left, right]|| > eps
  kPerLink,  ///< link i only while its own sensors fire (link_contact_triggered)
};

/// Where R2's feedback reaches the CPG: (B, 4), 1.0 on the links the trigger fires for,
/// else 0.0. left, right: (B, 6) normalized readings; eps >= 0.
RowMatrixXd regulator_gate(const Eigen::Ref<const RowMatrixXd>& left,
                           const Eigen::Ref<const RowMatrixXd>& right, double eps,
                           RegulatorTrigger trigger);

/// R2's sensory feedback: decode_regulator_action(actions, mapping), zeroed where the trigger
/// does not fire (regulator_gate). actions: (B, regulator_action_size(mapping)), already
/// scaled; left, right: (B, 6) normalized readings.
FeedbackPair regulator_feedback(const Eigen::Ref<const RowMatrixXd>& actions,
                                const Eigen::Ref<const RowMatrixXd>& left,
                                const Eigen::Ref<const RowMatrixXd>& right, double eps,
                                RegulatorTrigger trigger,
                                RegulatorAction mapping = RegulatorAction::kPaper);

}  // namespace snake
