// Contact gate: force threshold with hysteresis on each tactile sensor, applied to the
// force magnitudes before sigma(F) (reflex.hpp).
//
// Why: the local reflex divides by the contact readings (p = sum I |N| / (sum |N| + delta)),
// so it is scale-free -- a sensor's noise or a drifting zero drives p to 1 on one side as
// surely as a real push, and the reflex never releases. A sensor counts as touching once
// its force reaches on_force and until it falls below off_force (< on_force, so noise
// around one threshold does not chatter); otherwise its force reads 0.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace snake {

class ContactGate {
 public:
  /// sensors >= 1; 0 <= off_force <= on_force, finite [N]. Throws std::invalid_argument.
  ContactGate(int sensors, double on_force, double off_force);

  /// Gated forces (sensors,) [N]: |force| while the sensor touches, else 0. Updates the
  /// touching state. force: (sensors,) finite [N] (magnitudes; the sign is dropped).
  Eigen::ArrayXd apply(const Eigen::Ref<const Eigen::ArrayXd>& force);

  /// Every sensor released (a new episode, a re-zeroed front end).
  void reset();

  int sensors() const { return static_cast<int>(touching_.size()); }
  double on_force() const { return on_force_; }
  double off_force() const { return off_force_; }
  /// Touching state per sensor after the last apply().
  const std::vector<bool>& touching() const { return touching_; }

 private:
  double on_force_;
  double off_force_;
  std::vector<bool> touching_;
};

}  // namespace snake
