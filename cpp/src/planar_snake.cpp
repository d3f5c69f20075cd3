#include "snake/planar_snake.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "snake/validate.hpp"

namespace snake {

namespace {
inline double sgn(double v) { return (v > 0.0) - (v < 0.0); }
}  // namespace

PlanarSnakeKernel::PlanarSnakeKernel(PlanarSnakeSpec spec) : spec_(std::move(spec)) {
  const auto& s = spec_;
  const size_t n = s.joint_offset.size();
  if (n < 2 || s.com_offset.size() != n) detail::fail("joint_offset and com_offset need the same length >= 2");
  if (s.body_link.size() != 5) detail::fail("body_link must have 5 entries");
  for (size_t b = 0; b < 5; ++b) {
    if (s.body_link[b] < 0 || s.body_link[b] >= static_cast<int>(n) ||
        (b > 0 && s.body_link[b] <= s.body_link[b - 1]))
      detail::fail("body_link must be increasing revolute indices < ", n);
  }
  if (s.joints_per_link < 1 || (n - 1) % s.joints_per_link != 0)
    detail::fail("joints_per_link must divide the ", n - 1, " sub-joints");
  if (s.normal_force.size() != 5 || s.stick.size() != 5)
    detail::fail("normal_force and stick need 5 entries");
  const size_t f = s.field_body.size();
  if (s.field_x.size() != f || s.field_y.size() != f || s.field_side.size() != f ||
      s.field_sensor.size() != f)
    detail::fail("field arrays must have the same length");
  int n_sensors = 0;
  for (size_t k = 0; k < f; ++k) {
    if (s.field_body[k] < 0 || s.field_body[k] >= 5) detail::fail("field_body must be in 0..4");
    if (s.field_sensor[k] < 0) detail::fail("field_sensor must be >= 0");
    n_sensors = std::max(n_sensors, s.field_sensor[k] + 1);
  }
  detail::require_positive(s.field_radius, "field_radius");
  detail::require_positive(s.obstacle_radius, "obstacle_radius");
  detail::require_positive(s.field_slip, "field_slip");
  if (!(s.bend_limit > 0.0)) detail::fail("bend_limit must be > 0 (infinity = none)");
  for (double v : {s.joint_stiffness, s.joint_damping, s.wheel_mu, s.backward_mu, s.ground_mu,
                   s.field_stiffness, s.limit_stiffness, s.field_mu}) {
    detail::require_finite(v, "coefficient");
    if (v < 0.0) detail::fail("stiffness, damping and friction coefficients must be >= 0");
  }
  readings_.assign(n_sensors, 0.0);
  q_.assign(n + 2, 0.0);
  qd_.assign(n + 2, 0.0);
  jx_.assign(n, 0.0);
  jy_.assign(n, 0.0);
  limit_moment_.assign((n - 1) / s.joints_per_link, 0.0);
  external_.setZero();
  pos_.setZero();
  vel_.setZero();
  fwd_.setZero();
  fwd_.col(0).setOnes();
  std::fill(std::begin(omega_), std::end(omega_), 0.0);
  force_.setZero();
}

void PlanarSnakeKernel::set_obstacles(const double* xy, int m) {
  obstacles_.assign(xy, xy + 2 * static_cast<size_t>(std::max(m, 0)));
}

void PlanarSnakeKernel::set_external(const double* f) {
  if (f == nullptr) {
    external_.setZero();
    return;
  }
  for (int k = 0; k < 10; ++k) external_.data()[k] = f[k];
}

void PlanarSnakeKernel::update(const double* q, const double* qd) {
  const auto& s = spec_;
  const int n = static_cast<int>(s.joint_offset.size());
  std::copy(q, q + n + 2, q_.begin());
  std::copy(qd, qd + n + 2, qd_.begin());
  double rx = q[0], ry = q[1], vx = qd[0], vy = qd[1];
  double phi = q[2], omega = qd[2];
  int next_body = 0;
  for (int r = 0; r < n; ++r) {
    if (r > 0) {
      // joint r on the x axis of link r - 1 (angle phi, rate omega)
      const double c = std::cos(phi), sn = std::sin(phi), d = s.joint_offset[r];
      rx += d * c;
      ry += d * sn;
      vx -= d * omega * sn;
      vy += d * omega * c;
      phi += q[2 + r];
      omega += qd[2 + r];
    }
    jx_[r] = rx;
    jy_[r] = ry;
    if (next_body < 5 && s.body_link[next_body] == r) {
      const double c = std::cos(phi), sn = std::sin(phi), a = s.com_offset[r];
      pos_(next_body, 0) = rx + a * c;
      pos_(next_body, 1) = ry + a * sn;
      vel_(next_body, 0) = vx - a * omega * sn;
      vel_(next_body, 1) = vy + a * omega * c;
      fwd_(next_body, 0) = c;
      fwd_(next_body, 1) = sn;
      omega_[next_body] = omega;
      ++next_body;
    }
  }
}

void PlanarSnakeKernel::tactile(bool apply) {
  const auto& s = spec_;
  std::fill(readings_.begin(), readings_.end(), 0.0);
  const size_t m = obstacles_.size() / 2;
  if (m == 0) return;
  const double reach = s.field_radius + s.obstacle_radius;
  for (size_t k = 0; k < s.field_body.size(); ++k) {
    const int b = s.field_body[k];
    const double fx = fwd_(b, 0), fy = fwd_(b, 1);  // left = (-fy, fx)
    const double cx = pos_(b, 0) + fx * s.field_x[k] - fy * s.field_y[k];
    const double cy = pos_(b, 1) + fy * s.field_x[k] + fx * s.field_y[k];
    const double nx = -fy * s.field_side[k], ny = fx * s.field_side[k];
    double gx = 0.0, gy = 0.0, fric_x = 0.0, fric_y = 0.0;
    for (size_t j = 0; j < m; ++j) {
      const double dx = obstacles_[2 * j] - cx, dy = obstacles_[2 * j + 1] - cy;
      if (std::abs(dx) >= reach || std::abs(dy) >= reach) continue;  // broad phase
      const double dist = std::sqrt(dx * dx + dy * dy);
      const double pen = reach - dist;
      if (pen <= 0.0 || dx * nx + dy * ny <= 0.0) continue;  // outside or behind the hemisphere
      const double g = s.field_stiffness * pen / std::max(dist, 1e-9);
      gx -= g * dx;  // on the robot, away from the cylinder axis
      gy -= g * dy;
      if (apply && s.field_mu > 0.0) {
        // friction of the scale against the can, opposing the field point's sliding
        const double tx = -dy / std::max(dist, 1e-9), ty = dx / std::max(dist, 1e-9);
        const double px = vel_(b, 0) - omega_[b] * (cy - pos_(b, 1));
        const double py = vel_(b, 1) + omega_[b] * (cx - pos_(b, 0));
        const double slide = px * tx + py * ty;
        const double ft = -s.field_mu * s.field_stiffness * pen * std::tanh(slide / s.field_slip);
        fric_x += ft * tx;
        fric_y += ft * ty;
      }
    }
    if (gx == 0.0 && gy == 0.0) continue;
    readings_[s.field_sensor[k]] += std::sqrt(gx * gx + gy * gy);
    if (apply) {
      gx += fric_x;
      gy += fric_y;
      force_(b, 0) += gx;
      force_(b, 1) += gy;
      moment_[b] += cx * gy - cy * gx;
    }
  }
}

void PlanarSnakeKernel::compute_readings() { tactile(false); }

void PlanarSnakeKernel::generalized_forces(const double* link_moment, double* tau) {
  const auto& s = spec_;
  const int n = static_cast<int>(s.joint_offset.size());
  for (int b = 0; b < 5; ++b) {
    const double fx = fwd_(b, 0), fy = fwd_(b, 1);
    const double ux = vel_(b, 0), uy = vel_(b, 1);
    const double vt = ux * fx + uy * fy;  // along the heading
    const double vn = fx * uy - fy * ux;  // along left = (-fy, fx)
    const double mu_t = vt > 0.0 ? s.wheel_mu : s.backward_mu;
    const double ft = -sgn(vt) * std::min(mu_t * s.normal_force[b], s.stick[b] * std::abs(vt));
    const double fn =
        -sgn(vn) * std::min(s.ground_mu * s.normal_force[b], s.stick[b] * std::abs(vn));
    const double gx = ft * fx - fn * fy + s.body_force(b, 0) + external_(b, 0);
    const double gy = ft * fy + fn * fx + s.body_force(b, 1) + external_(b, 1);
    force_(b, 0) = gx;
    force_(b, 1) = gy;
    moment_[b] = pos_(b, 0) * gy - pos_(b, 1) * gx;
  }
  tactile(true);
  const int jpl = s.joints_per_link;
  for (size_t l = 0; l < limit_moment_.size(); ++l) {
    double bend = 0.0;
    for (int j = 0; j < jpl; ++j) bend += q_[3 + static_cast<int>(l) * jpl + j];
    const double over = std::abs(bend) - s.bend_limit;
    limit_moment_[l] = over > 0.0 ? -s.limit_stiffness * over * sgn(bend) : 0.0;
  }
  // sliders: total force; revolute r: moment about joint r of the bodies beyond it
  double sfx = 0.0, sfy = 0.0, sm = 0.0;
  int b = 4;
  for (int r = n - 1; r >= 0; --r) {
    while (b >= 0 && s.body_link[b] >= r) {
      sfx += force_(b, 0);
      sfy += force_(b, 1);
      sm += moment_[b];
      --b;
    }
    double t = sm - (jx_[r] * sfy - jy_[r] * sfx);
    if (r > 0) {
      const int link = (r - 1) / s.joints_per_link;
      t += link_moment[link] + limit_moment_[link] - s.joint_stiffness * q_[2 + r] -
           s.joint_damping * qd_[2 + r];
    }
    tau[2 + r] = t;
  }
  tau[0] = sfx;
  tau[1] = sfy;
}

}  // namespace snake
