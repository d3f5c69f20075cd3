// Per-physics-step mechanics of the planar snake multibody of the PyBullet
// simulation (python/snake/sim): forward kinematics of the chain from its
// generalized coordinates, the one-way wheel friction, the tactile hemisphere
// force fields against vertical cylinders, and the mapping of all these world
// forces plus the links' pneumatic, stiffness and damping moments onto one
// generalized-force vector (one PyBullet motor call per physics step).
//
// Generalized coordinates, PyBullet joint order: [x, y, q_0, q_1 .. q_{n-1}]:
// the head COM position (x, y) [m] (two prismatic sliders along world x and y),
// the head yaw q_0 [rad] and the n - 1 revolute sub-joints towards the tail
// [rad]. Revolute joint r sits joint_offset[r] [m] along the x axis of link
// r - 1 from joint r - 1; link r's COM is com_offset[r] along its own x axis.
// Planar: z is up, angles are counter-clockwise. Units m, s, N, N m, rad.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <vector>

namespace snake {

/// Constants of one episode's robot (see python/snake/sim/ and docs/sim.md).
struct PlanarSnakeSpec {
  // ---- chain ----
  std::vector<double> joint_offset;  ///< (n,) [m]; joint_offset[0] is ignored (head joint at (x, y))
  std::vector<double> com_offset;    ///< (n,) [m]
  std::vector<int> body_link;        ///< (5,) revolute index of B1..B5 (body_link[0] = 0)
  int joints_per_link = 4;           ///< sub-joints of each soft link (revolute 1.. in order)
  double joint_stiffness = 0.0;      ///< [N m/rad] per sub-joint
  double joint_damping = 0.0;        ///< [N m s/rad] per sub-joint
  /// Bend limit of a soft link [rad] (sum of its sub-joint angles; the chamber walls' strain
  /// limit). Past it, -limit_stiffness * (|bend| - bend_limit) acts on every sub-joint of
  /// the link: a link-level spring, so the sub-joints' fast zig-zag mode stays untouched
  /// (stable with the explicit step). infinity = no limit.
  double bend_limit = std::numeric_limits<double>::infinity();
  double limit_stiffness = 0.0;      ///< [N m/rad] of the link bend past bend_limit
  // ---- wheels (per rigid body) ----
  std::vector<double> normal_force;  ///< (5,) normal load N_b [N]
  std::vector<double> stick;         ///< (5,) stick cap gain [N s/m]: |f| <= stick |v|
  double wheel_mu = 0.075;           ///< forward rolling coefficient
  double backward_mu = 0.8;          ///< locked wheels sliding backwards
  double ground_mu = 0.8;            ///< lateral sliding
  Eigen::Matrix<double, 5, 2, Eigen::RowMajor> body_force =
      Eigen::Matrix<double, 5, 2, Eigen::RowMajor>::Zero();  ///< constant COM forces [N] (tilted gravity)
  // ---- tactile fields ----
  std::vector<int> field_body;       ///< (F,) body 0..4 carrying each field
  std::vector<double> field_x;       ///< (F,) centre along the body x axis from its COM [m]
  std::vector<double> field_y;       ///< (F,) centre along the body left axis [m]
  std::vector<double> field_side;    ///< (F,) +1: outward normal = left, -1: right
  std::vector<int> field_sensor;     ///< (F,) sensor index 0..11 (row-major [left 6, right 6])
  double field_radius = 0.012;       ///< hemisphere radius [m]
  double field_stiffness = 150.0;    ///< [N/m]
  double obstacle_radius = 0.05;     ///< cylinder radius [m]
  /// Coulomb friction of the scales on a cylinder [-]: a tangential force up to field_mu
  /// times the field's normal force, against the sliding of the field point,
  /// regularised as tanh(v / field_slip) [field_slip in m/s].
  double field_mu = 0.0;
  double field_slip = 0.05;
};

/// Kinematic state and force assembly; no dynamics of its own (PyBullet integrates).
class PlanarSnakeKernel {
 public:
  explicit PlanarSnakeKernel(PlanarSnakeSpec spec);

  int num_dofs() const { return static_cast<int>(spec_.joint_offset.size()) + 2; }
  int num_sensors() const { return static_cast<int>(readings_.size()); }
  const PlanarSnakeSpec& spec() const { return spec_; }

  /// Candidate cylinder centres (M, 2) [m], row-major; replaces the previous set.
  void set_obstacles(const double* xy, int m);
  int num_obstacles() const { return static_cast<int>(obstacles_.size() / 2); }
  /// Extra COM forces (5, 2) row-major [N] held until changed (nullptr clears them).
  void set_external(const double* f);

  /// Forward kinematics from positions and rates (num_dofs() each).
  void update(const double* q, const double* qd);

  /// Generalized forces (num_dofs()) for the state of the last update(): wheels,
  /// constant and external forces, tactile fields (readings updated) and, on the
  /// sub-joints, link_moment[link] - k q - c qd. link_moment: (n_links,) [N m].
  void generalized_forces(const double* link_moment, double* tau);

  /// Tactile readings only (no forces), for the current state.
  void compute_readings();

  // state of the last update(), row-major (5, 2)
  const Eigen::Matrix<double, 5, 2, Eigen::RowMajor>& body_pos() const { return pos_; }
  const Eigen::Matrix<double, 5, 2, Eigen::RowMajor>& body_vel() const { return vel_; }
  const Eigen::Matrix<double, 5, 2, Eigen::RowMajor>& body_fwd() const { return fwd_; }
  const std::vector<double>& q() const { return q_; }
  const std::vector<double>& qd() const { return qd_; }
  /// Sensor readings [N] (sum of the field magnitudes of each sensor).
  const std::vector<double>& readings() const { return readings_; }

 private:
  // accumulates the tactile forces into force_/moment_ (if apply) and readings_
  void tactile(bool apply);

  PlanarSnakeSpec spec_;
  std::vector<double> obstacles_;
  Eigen::Matrix<double, 5, 2, Eigen::RowMajor> external_;
  std::vector<double> q_, qd_;
  std::vector<double> jx_, jy_;  // revolute joint origins [m]
  std::vector<double> limit_moment_;  // (n_links,) bend-limit moment of each link [N m]
  Eigen::Matrix<double, 5, 2, Eigen::RowMajor> pos_, vel_, fwd_;
  double omega_[5];  // yaw rates of B1..B5 [rad/s]
  Eigen::Matrix<double, 5, 2, Eigen::RowMajor> force_;
  double moment_[5];  // z moment about the world origin [N m]
  std::vector<double> readings_;
};

}  // namespace snake
