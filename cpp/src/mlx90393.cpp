#include "snake/mlx90393.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "snake/validate.hpp"

namespace snake {

using detail::fail;

namespace {

// Sensitivity (uT/LSB) at RES = 0, per GAIN_SEL 0..7, for the XY and Z
// channels. Datasheet rev. 006, sensitivity tables for HALLCONF = 0xC and
// HALLCONF = 0x0; the tables' RES = 1, 2, 3 columns are these values times
// 2, 4, 8 (to the printed 3 decimals).
constexpr std::array<double, 8> kSensXyHallC{0.751, 0.601, 0.451, 0.376, 0.300, 0.250, 0.200, 0.150};
constexpr std::array<double, 8> kSensZHallC{1.210, 0.968, 0.726, 0.605, 0.484, 0.403, 0.323, 0.242};
constexpr std::array<double, 8> kSensXyHall0{0.787, 0.629, 0.472, 0.393, 0.315, 0.262, 0.210, 0.157};
constexpr std::array<double, 8> kSensZHall0{1.267, 1.014, 0.760, 0.634, 0.507, 0.422, 0.338, 0.253};

constexpr double kTempLsbPerDegC = 45.2;  // datasheet: temperature sensor resolution
constexpr double kTempAtTref = 25.0;      // degC at which the chip reads TREF

void check_range(int value, int lo, int hi, const char* name) {
  if (value < lo || value > hi) fail(name, " must be in [", lo, ", ", hi, "], got ", value);
}

// Signed counts of a word at resolution res (0..3).
double word_offset(int res) { return res == 2 ? 32768.0 : (res == 3 ? 16384.0 : 0.0); }

}  // namespace

void Mlx90393Config::validate() const {
  check_range(gain_sel, 0, 7, "gain_sel");
  check_range(res_x, 0, 3, "res_x");
  check_range(res_y, 0, 3, "res_y");
  check_range(res_z, 0, 3, "res_z");
  if (hallconf != 0xC && hallconf != 0x0) fail("hallconf must be 0xC or 0x0, got ", hallconf);
  check_range(osr, 0, 3, "osr");
  check_range(dig_filt, 0, 7, "dig_filt");
  detail::require_positive(tref, "tref");
}

Eigen::Vector3d Mlx90393Config::sensitivity() const {
  validate();
  const auto& xy = hallconf == 0xC ? kSensXyHallC : kSensXyHall0;
  const auto& z = hallconf == 0xC ? kSensZHallC : kSensZHall0;
  return {xy[gain_sel] * std::ldexp(1.0, res_x), xy[gain_sel] * std::ldexp(1.0, res_y),
          z[gain_sel] * std::ldexp(1.0, res_z)};
}

Eigen::Vector3d Mlx90393Config::word_range() const {
  const Eigen::Vector3d s = sensitivity();
  const std::array<int, 3> res{res_x, res_y, res_z};
  Eigen::Vector3d out;
  // RES 0..2 span a signed 16-bit range; RES 3 words hold 16384 + counts, so
  // the symmetric range they represent is +-16383 counts.
  for (int k = 0; k < 3; ++k) out[k] = s[k] * (res[k] == 3 ? 16383.0 : 32767.0);
  return out;
}

double Mlx90393Config::conversion_time_us() const {
  validate();
  return 67.0 + 64.0 * std::ldexp(1.0, osr) * (2.0 + std::ldexp(1.0, dig_filt));
}

RowMatrixXd mlx90393_to_microtesla(const Mlx90393Config& config,
                                   const Eigen::Ref<const RowMatrixXd>& raw) {
  if (raw.cols() != 3) fail("raw words must have 3 columns (x, y, z), got ", raw.cols());
  const Eigen::Vector3d s = config.sensitivity();
  const std::array<int, 3> res{config.res_x, config.res_y, config.res_z};
  RowMatrixXd out(raw.rows(), 3);
  for (Eigen::Index r = 0; r < raw.rows(); ++r) {
    for (int k = 0; k < 3; ++k) {
      const double w = raw(r, k);
      if (!std::isfinite(w) || w != std::floor(w) || w < 0.0 || w > 65535.0)
        fail("raw word at row ", r, ", axis ", "xyz"[k], " must be an integer in [0, 65535], got ",
             w);
      double counts = w - word_offset(res[k]);
      if (res[k] <= 1 && w >= 32768.0) counts = w - 65536.0;  // two's complement
      out(r, k) = counts * s[k];
    }
  }
  return out;
}

RowMatrixXd mlx90393_to_words(const Mlx90393Config& config,
                              const Eigen::Ref<const RowMatrixXd>& field_ut) {
  if (field_ut.cols() != 3) fail("field must have 3 columns (x, y, z), got ", field_ut.cols());
  detail::require_all_finite(field_ut, "field");
  const Eigen::Vector3d s = config.sensitivity();
  const std::array<int, 3> res{config.res_x, config.res_y, config.res_z};
  RowMatrixXd out(field_ut.rows(), 3);
  for (Eigen::Index r = 0; r < field_ut.rows(); ++r) {
    for (int k = 0; k < 3; ++k) {
      const double limit = res[k] == 3 ? 16383.0 : 32767.0;
      const double counts = std::clamp(std::round(field_ut(r, k) / s[k]), -limit - 1.0, limit);
      double w = counts + word_offset(res[k]);
      if (res[k] <= 1 && w < 0.0) w += 65536.0;
      out(r, k) = w;
    }
  }
  return out;
}

Eigen::VectorXd mlx90393_temperature(const Mlx90393Config& config,
                                     const Eigen::Ref<const Eigen::VectorXd>& word) {
  config.validate();
  for (Eigen::Index r = 0; r < word.size(); ++r)
    if (!std::isfinite(word[r]) || word[r] < 0.0 || word[r] > 65535.0)
      fail("temperature word at row ", r, " must be in [0, 65535], got ", word[r]);
  return (kTempAtTref + (word.array() - config.tref) / kTempLsbPerDegC).matrix();
}

}  // namespace snake
