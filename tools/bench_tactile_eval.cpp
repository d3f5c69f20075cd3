// C++ timing of one tactile force evaluation (issue target: <= 5 us per sample),
// for the poly and MLS models fitted on 10 k smooth synthetic (B, F) samples.
// Built with the C++ tests (target snake_bench_tactile_eval); run it directly:
//   ./build/ctest/snake_bench_tactile_eval
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "snake/tactile.hpp"

namespace {

using Clock = std::chrono::steady_clock;

// A smooth field->force map standing in for a sensor (timing does not depend on realism).
void make_samples(snake::RowMatrixXd& field, snake::RowMatrixXd& force) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> fz(0.0, 3.0), shear(-1.0, 1.0);
  const int m = 10000;
  field.resize(m, 3);
  force.resize(m, 3);
  for (int k = 0; k < m; ++k) {
    const double f_z = fz(rng), f_x = shear(rng), f_y = shear(rng);
    force.row(k) << f_x, f_y, f_z;
    field.row(k) << 120.0 * f_x, 120.0 * f_y, 400.0 * f_z + 30.0 * f_z * f_z;
  }
}

}  // namespace

int main() {
  snake::RowMatrixXd field, force;
  make_samples(field, force);
  for (const auto method : {snake::TactileMethod::kPoly, snake::TactileMethod::kMls}) {
    snake::TactileFitOptions options;
    options.method = method;
    const auto t0 = Clock::now();
    const auto model = snake::TactileForceModel::fit(field, force, options);
    const double fit_s = std::chrono::duration<double>(Clock::now() - t0).count();
    const int n = 1000000;
    double sink = 0.0;
    const auto t1 = Clock::now();
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector3d b = field.row(k % field.rows()).transpose();
      sink += model.predict_one(b).sum();
    }
    const double per_sample = std::chrono::duration<double>(Clock::now() - t1).count() / n;
    std::printf("%-4s order 3: fit %zu samples %.1f ms; predict_one %.3f us/sample (target 5)  [%g]\n",
                snake::to_string(method).c_str(), static_cast<size_t>(field.rows()), fit_s * 1e3,
                per_sample * 1e6, sink);
  }
  return 0;
}
