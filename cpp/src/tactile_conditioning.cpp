#include "snake/tactile_conditioning.hpp"

#include <cmath>

#include "snake/validate.hpp"

namespace snake {

using detail::fail;

namespace {

void check_inputs(const Eigen::Ref<const RowMatrixXd>& field,
                  const Eigen::Ref<const Eigen::VectorXd>& temperature) {
  if (field.cols() != 3) fail("field must have 3 columns (x, y, z), got ", field.cols());
  detail::require_all_finite(field, "field");
  if (temperature.size() != 0 && temperature.size() != field.rows())
    fail("temperature has ", temperature.size(), " values for ", field.rows(), " field samples");
  detail::require_all_finite(temperature, "temperature");
}

}  // namespace

TactileConditioning TactileConditioning::from_no_contact(
    const Eigen::Ref<const RowMatrixXd>& field, const Eigen::Ref<const Eigen::VectorXd>& temperature,
    double alpha, double min_span) {
  check_inputs(field, temperature);
  detail::require_finite(alpha, "alpha");
  if (field.rows() < 1) fail("baseline needs at least one no-contact sample");
  TactileConditioning c;
  c.alpha = alpha;
  const Eigen::RowVector3d mean = field.colwise().mean();
  c.baseline = mean.transpose();
  if (temperature.size() == 0) return c;
  if (field.rows() < 3) fail("temperature compensation needs at least 3 no-contact samples");
  c.use_temperature = true;
  c.t_ref = temperature.mean();
  const Eigen::VectorXd dt = temperature.array() - c.t_ref;
  const double var = dt.squaredNorm();
  if (temperature.maxCoeff() - temperature.minCoeff() >= min_span && var > 0.0) {
    // Least squares of each axis on (1, T - t0): slope = cov / var, intercept = mean.
    c.drift = ((field.rowwise() - mean).transpose() * dt) / var;
  }
  return c;
}

void TactileConditioning::rezero(const Eigen::Ref<const RowMatrixXd>& field,
                                 const Eigen::Ref<const Eigen::VectorXd>& temperature) {
  check_inputs(field, temperature);
  if (field.rows() < 1) fail("re-zeroing needs at least one no-contact sample");
  if (use_temperature && temperature.size() == 0)
    fail("this sensor is temperature compensated: re-zeroing needs temperatures");
  RowMatrixXd f = field;
  if (use_temperature) f -= (temperature.array() - t_ref).matrix() * drift.transpose();
  baseline = f.colwise().mean().transpose();
}

RowMatrixXd TactileConditioning::apply(const Eigen::Ref<const RowMatrixXd>& field,
                                       const Eigen::Ref<const Eigen::VectorXd>& temperature) const {
  check_inputs(field, temperature);
  RowMatrixXd out = field.rowwise() - baseline.transpose();
  if (!use_temperature) {
    if (temperature.size() != 0)
      fail("this sensor has no temperature compensation; pass no temperature");
    return out;
  }
  if (temperature.size() != field.rows())
    fail("this sensor is temperature compensated: temperature must have ", field.rows(),
         " values, got ", temperature.size());
  const Eigen::ArrayXd dt = temperature.array() - t_ref;
  out -= dt.matrix() * drift.transpose();
  const Eigen::ArrayXd gain = 1.0 + alpha * dt;
  if ((gain <= 0.0).any()) fail("temperature out of the compensated range (1 + alpha dT <= 0)");
  out.array().colwise() /= gain;
  return out;
}

}  // namespace snake
