// Input checks shared by the core: each throws std::invalid_argument with a
// message naming the argument, so Python sees a ValueError it can act on.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace snake::detail {

template <typename... Parts>
[[noreturn]] void fail(const Parts&... parts) {
  std::ostringstream out;
  (out << ... << parts);
  throw std::invalid_argument(out.str());
}

inline void require_finite(double value, const char* name) {
  if (!std::isfinite(value)) fail(name, " must be finite, got ", value);
}

inline void require_positive(double value, const char* name) {
  require_finite(value, name);
  if (!(value > 0.0)) fail(name, " must be > 0, got ", value);
}

template <typename Derived>
void require_all_finite(const Eigen::DenseBase<Derived>& m, const char* name) {
  if (!m.allFinite()) fail(name, " contains NaN or inf");
}

/// Largest |value| the core accepts as a network input (tonic drive u, feedback p,
/// time-scale kf). Physical inputs are O(1)..O(100); a bound keeps every RK4 state
/// of a finite input finite and of the input's order instead of letting 1e300 drive
/// the state to 1e298. Stated in the step/rollout docs of cpg.hpp and the bindings.
inline constexpr double kInputLimit = 1e6;

/// Finite and |value| <= limit everywhere.
template <typename Derived>
void require_bounded(const Eigen::DenseBase<Derived>& m, const char* name,
                     double limit = kInputLimit) {
  require_all_finite(m, name);
  if (m.size() > 0) {
    const double worst = m.derived().cwiseAbs().maxCoeff();
    if (worst > limit) fail(name, " has |value| ", worst, " above the input bound ", limit);
  }
}

template <typename Derived>
void require_shape(const Eigen::DenseBase<Derived>& m, Eigen::Index rows, Eigen::Index cols,
                   const char* name) {
  if (m.rows() != rows || m.cols() != cols)
    fail(name, " has shape (", m.rows(), ", ", m.cols(), "), expected (", rows, ", ", cols, ")");
}

}  // namespace snake::detail
