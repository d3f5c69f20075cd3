// Matsuoka CPG network with optional sensory feedback (paper: eq. matsuoka,
// matsuokaF = MPF form, matsuokaP = AF form), integrated with fixed-step RK4.
//
// One oscillator per soft link i: extensor neuron e (left chamber) and flexor
// neuron f (right chamber). With z = max(0, x), for q in {e, f} and q' the other:
//   Kf tau_r dx_q = -x_q - a z_q' - b y_q - sum_j W[i,j] y_q[j] + u_q + c (+ b p_q  MPF)
//   Kf tau_a dy_q =  z_q - y_q                                            (- p_q    AF)
// Output of link i: z_i = z_e_i - z_f_i. Actuation: psi_i = a_psi z_i; psi > 0
// inflates the left (extensor) chamber, psi < 0 the right one.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

namespace snake {

using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// Where the sensory feedback p enters the oscillator.
enum class FeedbackForm {
  kNone,  ///< plain Matsuoka oscillator, p ignored
  kAF,    ///< adaptation feedback: -p in the adaptation (y) equation (the paper's form)
  kMPF,   ///< membrane-potential feedback: +b p in the membrane (x) equation
};

/// "none" | "af" | "mpf" (case-insensitive); throws std::invalid_argument otherwise.
FeedbackForm parse_feedback_form(const std::string& name);
/// Lower-case name of a feedback form ("none", "af", "mpf").
std::string feedback_form_name(FeedbackForm form);

/// Constant parameters of the network; defaults are the paper's Table I.
struct MatsuokaParams {
  double a = 4.6062;       ///< mutual inhibition weight a_i between e and f
  double b = 10.0355;      ///< self-inhibition (adaptation) weight
  double tau_r = 0.7696;   ///< discharge time constant [s]
  double tau_a = 1.7728;   ///< adaptation time constant [s]
  double c = 0.5;          ///< free-response tonic input (paper uses 0.2 and 0.5)
  double a_psi = 2.0935;   ///< amplitude ratio: actuation psi_i = a_psi * z_i
  double w_desc = 8.8669;  ///< W[i, i-1]: weight from the head-side neighbour (paper w_ij)
  double w_asc = 0.7844;   ///< W[i, i+1]: weight from the tail-side neighbour (paper w_ji)

  /// Throws std::invalid_argument unless every value is finite and tau_r, tau_a > 0.
  void validate() const;
};

/// Default chain coupling (n_links x n_links): W[i,i-1] = w_desc, W[i,i+1] = w_asc.
Eigen::MatrixXd default_coupling(int n_links, const MatsuokaParams& params);

/// Head-leading chain coupling, the transpose of default_coupling: W[i,i-1] = w_asc,
/// W[i,i+1] = w_desc. The strong weight comes from the tail-side neighbour, so the phase
/// wave travels from the head to the tail (forward serpentine locomotion); the envs and
/// the robot host use it.
Eigen::MatrixXd head_leading_coupling(int n_links, const MatsuokaParams& params);

/// A batch of independent Matsuoka networks sharing parameters and coupling.
///
/// State layout (row-major, batch * 4 rows, n_links columns): rows 4k..4k+3 are
/// x_e, x_f, y_e, y_f of network k. Every public mutator validates all of its
/// inputs first and leaves the state unchanged when it throws.
class MatsuokaBatch {
 public:
  static constexpr int kStateRows = 4;

  MatsuokaBatch(int batch, int n_links, const MatsuokaParams& params = MatsuokaParams{},
                FeedbackForm form = FeedbackForm::kAF,
                const std::optional<Eigen::MatrixXd>& coupling = std::nullopt);

  int batch() const { return batch_; }
  int n_links() const { return n_; }
  FeedbackForm feedback_form() const { return form_; }
  const MatsuokaParams& params() const { return params_; }
  const Eigen::MatrixXd& coupling() const { return coupling_; }

  /// (batch * 4, n_links) state, see the class comment.
  const RowMatrixXd& state() const { return state_; }
  /// Replace the state; throws on wrong shape or non-finite values.
  void set_state(const Eigen::Ref<const RowMatrixXd>& state);
  /// Back to the initial state: x_e = 0.1, everything else 0 (the symmetric
  /// state x_e = x_f would never start to oscillate).
  void reset();

  /// Link outputs z = max(0, x_e) - max(0, x_f) of the current state, (batch, n_links).
  RowMatrixXd output() const;

  /// One RK4 step of length dt [s] with inputs held constant over the step.
  /// u_e, u_f, p_e, p_f: (batch, n_links); kf: (1,) shared or (batch,). Every input
  /// must be finite with |value| <= detail::kInputLimit (1e6), else invalid_argument.
  /// Returns the link outputs after the step, (batch, n_links).
  const RowMatrixXd& step(double dt, const Eigen::Ref<const RowMatrixXd>& u_e,
                          const Eigen::Ref<const RowMatrixXd>& u_f,
                          const Eigen::Ref<const RowMatrixXd>& p_e,
                          const Eigen::Ref<const RowMatrixXd>& p_f,
                          const Eigen::Ref<const Eigen::VectorXd>& kf);

  /// Same, without sensory feedback (p = 0).
  const RowMatrixXd& step(double dt, const Eigen::Ref<const RowMatrixXd>& u_e,
                          const Eigen::Ref<const RowMatrixXd>& u_f,
                          const Eigen::Ref<const Eigen::VectorXd>& kf);

 private:
  // p_e / p_f may be null (no feedback); every check happens before any mutation.
  void check_inputs(double dt, const Eigen::Ref<const RowMatrixXd>& u_e,
                    const Eigen::Ref<const RowMatrixXd>& u_f, const Eigen::Ref<const RowMatrixXd>* p_e,
                    const Eigen::Ref<const RowMatrixXd>* p_f,
                    const Eigen::Ref<const Eigen::VectorXd>& kf) const;
  const RowMatrixXd& advance(double dt, const double* u_e, const double* u_f, const double* p_e,
                             const double* p_f, const Eigen::Ref<const Eigen::VectorXd>& kf);

  int batch_;
  int n_;
  MatsuokaParams params_;
  FeedbackForm form_;
  Eigen::MatrixXd coupling_;
  RowMatrixXd coupling_rm_;  // row-major copy for the kernel
  RowMatrixXd state_;
  RowMatrixXd next_;         // scratch: the step is committed only if it is finite
  RowMatrixXd output_;
  std::vector<double> work_;  // per-network RK4 scratch
};

/// A single network: a MatsuokaBatch of one, plus multi-step rollouts.
class MatsuokaNetwork {
 public:
  explicit MatsuokaNetwork(int n_links = 4, const MatsuokaParams& params = MatsuokaParams{},
                           FeedbackForm form = FeedbackForm::kAF,
                           const std::optional<Eigen::MatrixXd>& coupling = std::nullopt);

  int n_links() const { return batch_.n_links(); }
  FeedbackForm feedback_form() const { return batch_.feedback_form(); }
  const MatsuokaParams& params() const { return batch_.params(); }
  const Eigen::MatrixXd& coupling() const { return batch_.coupling(); }

  /// (4, n_links): rows x_e, x_f, y_e, y_f.
  const RowMatrixXd& state() const { return batch_.state(); }
  void set_state(const Eigen::Ref<const RowMatrixXd>& state) { batch_.set_state(state); }
  void reset() { batch_.reset(); }
  Eigen::VectorXd output() const;

  /// One RK4 step; inputs (n_links,), bounded as for MatsuokaBatch::step. Returns z (n_links,).
  Eigen::VectorXd step(double dt, const Eigen::Ref<const Eigen::VectorXd>& u_e,
                       const Eigen::Ref<const Eigen::VectorXd>& u_f,
                       const Eigen::Ref<const Eigen::VectorXd>& p_e,
                       const Eigen::Ref<const Eigen::VectorXd>& p_f, double kf);

  /// n_steps RK4 steps. Each input is (1, n_links) (held for the whole rollout)
  /// or (n_steps, n_links) (row t used at step t); kf is (1,) or (n_steps,).
  /// Returns z after every step, (n_steps, n_links). All-or-nothing: on error
  /// the state is as before the call.
  RowMatrixXd rollout(double dt, int n_steps, const Eigen::Ref<const RowMatrixXd>& u_e,
                      const Eigen::Ref<const RowMatrixXd>& u_f,
                      const Eigen::Ref<const RowMatrixXd>& p_e,
                      const Eigen::Ref<const RowMatrixXd>& p_f,
                      const Eigen::Ref<const Eigen::VectorXd>& kf);

 private:
  MatsuokaBatch batch_;
};

}  // namespace snake
