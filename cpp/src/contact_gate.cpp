#include "snake/contact_gate.hpp"

#include <cmath>

#include "snake/validate.hpp"

namespace snake {

using detail::fail;

ContactGate::ContactGate(int sensors, double on_force, double off_force)
    : on_force_(on_force), off_force_(off_force) {
  if (sensors < 1) fail("a contact gate needs at least one sensor, got ", sensors);
  detail::require_finite(on_force, "on_force");
  detail::require_finite(off_force, "off_force");
  if (off_force < 0.0) fail("off_force must be >= 0, got ", off_force);
  if (on_force < off_force)
    fail("on_force (", on_force, ") must be >= off_force (", off_force, ")");
  touching_.assign(static_cast<size_t>(sensors), false);
}

Eigen::ArrayXd ContactGate::apply(const Eigen::Ref<const Eigen::ArrayXd>& force) {
  if (force.size() != sensors())
    fail("contact gate of ", sensors(), " sensors got ", force.size(), " forces");
  detail::require_all_finite(force, "force");
  Eigen::ArrayXd out = Eigen::ArrayXd::Zero(force.size());
  for (Eigen::Index i = 0; i < force.size(); ++i) {
    const double f = std::abs(force[i]);
    const auto k = static_cast<size_t>(i);
    if (f >= on_force_) {
      touching_[k] = true;
    } else if (f < off_force_) {
      touching_[k] = false;
    }
    if (touching_[k]) out[i] = f;
  }
  return out;
}

void ContactGate::reset() { touching_.assign(touching_.size(), false); }

}  // namespace snake
