// Force model of the magnetic tactile sensor (paper, section "Design of a
// Tactile Sensor"; Wang et al. 2016, eqs. 12-14):
//
//   F_z = sum_{k=0..n} sum_{i=0..k} C_zj Bz^i Br^(k-i),   Br = sqrt(Bx^2 + By^2)
//   F_r = sum_{k=0..n} sum_{i=0..k} C_rj Bz^i Br^(k-i)
//   F_x = Bx / Br F_r,   F_y = By / Br F_r
//
// The basis has (n + 1)(n + 2) / 2 terms per component (the paper's count
// (n + 1) n / 2 drops the last degree). Fields are the conditioned fields of
// tactile_conditioning.hpp (baseline removed), in uT; forces in N.
//
// F_r is signed: it is fitted to the projection (F_x Bx + F_y By) / Br of the
// reference shear force on the field's shear direction, so a sensor whose
// shear field points against the shear force still gets the right direction.
// Where Br -> 0 the division uses max(Br, br_epsilon), so F_x, F_y -> 0
// smoothly instead of NaN.
//
// Two fitting methods share this basis:
//  * kPoly: one global (weighted) least-squares fit, coefficients C_z, C_r.
//  * kMls: moving least squares. Around a point q of the normalized (Bz, Br)
//    plane the same polynomial space is fitted with weights w(|x_s - q| / h)
//    (Wendland C2 with support h, or a Gaussian of width h cut at 3 h). For fast
//    evaluation the local fits are precomputed at the nodes of a regular grid
//    over the training range; a query blends the four surrounding nodes' local
//    polynomials bilinearly (a partition of unity of local MLS approximants),
//    a fixed cost of four basis evaluations. Outside the calibrated (Bz, Br)
//    box the model continues linearly from the box edge (no high-order
//    extrapolation). A node with too little data in its
//    support (effective sample count < min_support * coefficients, data only on
//    one side -- weighted centroid more than h / 2 away --, or an
//    ill-conditioned local system) doubles its radius until the local fit is
//    well posed; beyond the whole data set it degenerates to the global fit.
#pragma once

#include <Eigen/Core>
#include <string>
#include <utility>

#include "snake/cpg.hpp"

namespace snake {

constexpr int kTactileMaxOrder = 8;

/// Number of basis terms (n + 1)(n + 2) / 2 of order n in [0, kTactileMaxOrder].
int tactile_basis_size(int order);

/// The paper's basis at (z, r) = (Bz, Br) in the paper's order: for k = 0..n,
/// for i = 0..k, z^i r^(k-i). Returns (p,).
Eigen::VectorXd tactile_basis(double z, double r, int order);

enum class TactileMethod { kPoly, kMls };
enum class MlsWeight { kWendland, kGaussian };

TactileMethod parse_tactile_method(const std::string& name);  ///< "poly" | "mls"
MlsWeight parse_mls_weight(const std::string& name);          ///< "wendland" | "gaussian"
std::string to_string(TactileMethod method);
std::string to_string(MlsWeight weight);

struct TactileFitOptions {
  TactileMethod method = TactileMethod::kMls;
  int order = 3;                                ///< polynomial order n
  double h = 0.25;                              ///< MLS radius, normalized (Bz, Br) units
  MlsWeight weight = MlsWeight::kWendland;      ///< MLS weight function
  int grid = 0;                                 ///< MLS nodes per axis; 0: ceil(3 / h) + 1 in [8, 64]
  double min_support = 3.0;                     ///< MLS: effective samples per coefficient
  Eigen::VectorXd sample_weights;               ///< (m,) >= 0, or empty for uniform
};

struct TactileFitStats {
  Eigen::Index samples = 0;
  int coefficients = 0;          ///< basis terms per force component (per node for MLS)
  Eigen::Vector3d rmse = Eigen::Vector3d::Zero();  ///< training RMSE of F_x, F_y, F_z, N
  double rmse_magnitude = 0.0;   ///< training RMSE of |F|, N
  double condition = 0.0;        ///< poly: cond. estimate of the design; MLS: worst node
  int grown_nodes = 0;           ///< MLS: nodes whose radius had to grow
};

class TactileForceModel {
 public:
  /// Everything the model needs to evaluate; what save/load round-trips.
  struct State {
    TactileMethod method = TactileMethod::kPoly;
    int order = 0;
    MlsWeight weight = MlsWeight::kWendland;
    double h = 0.0;                         ///< MLS radius (0 for poly)
    Eigen::Vector2d offset = Eigen::Vector2d::Zero();  ///< (Bz, Br) of normalized 0, uT
    Eigen::Vector2d scale = Eigen::Vector2d::Ones();   ///< (Bz, Br) per normalized unit, uT
    double br_epsilon = 1e-9;               ///< uT, floor of Br in F_x,y = B_x,y / Br F_r
    int grid_z = 1, grid_r = 1;             ///< MLS nodes along Bz and Br (1, 1 for poly)
    Eigen::VectorXd node_radius;            ///< (grid_z * grid_r,) local-coordinate scale
    RowMatrixXd coef_z, coef_r;             ///< (nodes, p): node k = iz * grid_r + ir
  };

  /// Build from a state; throws std::invalid_argument if it is inconsistent.
  explicit TactileForceModel(State state);

  /// Fit on conditioned fields B (m, 3) uT and reference forces F (m, 3) N.
  /// Throws on NaN/inf, wrong shapes, m < coefficients, degenerate (Bz, Br)
  /// ranges, negative weights, or a rank-deficient least-squares system.
  static TactileForceModel fit(const Eigen::Ref<const RowMatrixXd>& field,
                               const Eigen::Ref<const RowMatrixXd>& force,
                               const TactileFitOptions& options,
                               TactileFitStats* stats = nullptr);

  const State& state() const { return state_; }
  int coefficients() const { return tactile_basis_size(state_.order); }

  /// (F_z, F_r) at one (Bz, Br), N. No input checks (hot path).
  Eigen::Vector2d evaluate_zr(double bz, double br) const;
  /// (F_x, F_y, F_z) of one conditioned field sample, N. No input checks.
  Eigen::Vector3d predict_one(const Eigen::Vector3d& field) const;
  /// Batched: fields (m, 3) uT -> forces (m, 3) N. Throws on bad shape / NaN.
  RowMatrixXd predict(const Eigen::Ref<const RowMatrixXd>& field) const;
  /// |F| = sqrt(F_x^2 + F_y^2 + F_z^2), (m,) N.
  Eigen::VectorXd magnitude(const Eigen::Ref<const RowMatrixXd>& field) const;

  /// Poly only: (C_z, C_r) in the paper's raw basis, C_j in N / uT^k.
  std::pair<Eigen::VectorXd, Eigen::VectorXd> paper_coefficients() const;

 private:
  /// MLS: bilinear blend of the four nodes' local fits at normalized (u, v) in [0, 1]^2.
  Eigen::Vector2d blend_nodes(double u, double v) const;

  State state_;
};

}  // namespace snake
