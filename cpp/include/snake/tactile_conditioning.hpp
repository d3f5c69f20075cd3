// Signal conditioning of one tactile sensor before the force model: removal of
// the no-contact baseline field and optional temperature compensation.
//
//   B_c = (B - b0 - d (T - t0)) / (1 + alpha (T - t0))
//
// b0 (uT) is the no-contact field at the reference temperature t0 (degC), d
// (uT/degC) the drift of that baseline with temperature (Hall offset drift plus
// the magnet's field scaling), alpha (1/degC) the relative change of the
// contact-induced field with temperature (the magnet's remanence coefficient;
// NdFeB is about -0.0012/degC). Without a temperature the model is B_c = B - b0.
#pragma once

#include <Eigen/Core>

#include "snake/cpg.hpp"

namespace snake {

struct TactileConditioning {
  Eigen::Vector3d baseline = Eigen::Vector3d::Zero();  ///< b0, uT
  Eigen::Vector3d drift = Eigen::Vector3d::Zero();     ///< d, uT/degC
  double t_ref = 25.0;                                 ///< t0, degC
  double alpha = 0.0;                                  ///< 1/degC
  bool use_temperature = false;  ///< whether apply() needs (and uses) temperatures

  /// Estimate b0 (and, when temperatures are given and span at least
  /// min_span degC, the drift d and t0 = mean temperature) from no-contact
  /// fields (k, 3) uT. temperature: empty or (k,) degC. Throws on k < 1, NaN,
  /// or mismatched lengths; with temperature, needs k >= 3 for the drift fit.
  static TactileConditioning from_no_contact(const Eigen::Ref<const RowMatrixXd>& field,
                                             const Eigen::Ref<const Eigen::VectorXd>& temperature,
                                             double alpha = 0.0, double min_span = 1.0);

  /// Re-zero: keep d, t0 and alpha, re-estimate b0 from fresh no-contact fields.
  void rezero(const Eigen::Ref<const RowMatrixXd>& field,
              const Eigen::Ref<const Eigen::VectorXd>& temperature);

  /// Conditioned fields (m, 3) uT. temperature must be (m,) when
  /// use_temperature, else empty.
  RowMatrixXd apply(const Eigen::Ref<const RowMatrixXd>& field,
                    const Eigen::Ref<const Eigen::VectorXd>& temperature) const;
};

}  // namespace snake
