#include "snake/mlx90393.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "snake/validate.hpp"

namespace snake {

using detail::fail;

namespace {

// Sensitivity (uT/LSB) at RES = 0, per GAIN_SEL 0..7, for the XY and Z
// channels at HALLCONF = 0xC (datasheet rev. 011 Table 17, 25 degC); the
// table's RES = 1, 2, 3 columns are these values times 2, 4, 8 (to the printed
// 3 decimals, except the misprinted 4.840 at GAIN_SEL 1, RES 3, XY: 4.808). For
// HALLCONF = 0x0 the footnote 11 factor 98/75 applies (0.150 -> 0.196 at GAIN_SEL 7).
constexpr std::array<double, 8> kSensXyHallC{0.751, 0.601, 0.451, 0.376, 0.300, 0.250, 0.200, 0.150};
constexpr std::array<double, 8> kSensZHallC{1.210, 0.968, 0.726, 0.605, 0.484, 0.403, 0.323, 0.242};
constexpr double kHall0Factor = 98.0 / 75.0;

constexpr double kTempLsbPerDegC = 45.2;  // datasheet Table 7: temperature sensor resolution
constexpr double kTempAtTref = 35.0;      // degC at which the chip reads TREF (register 0x24;
                                          // Melexis temperature compensation application note)

void check_range(int value, int lo, int hi, const char* name) {
  if (value < lo || value > hi) fail(name, " must be in [", lo, ", ", hi, "], got ", value);
}

// Word that encodes zero field at resolution res (0..3).
double word_offset(int res) { return res == 2 ? 32768.0 : (res == 3 ? 16384.0 : 0.0); }

// Signed counts of word w at resolution res.
double word_counts(double w, int res) {
  if (res <= 1) return w >= 32768.0 ? w - 65536.0 : w;  // two's complement
  return w - word_offset(res);
}

}  // namespace

double mlx90393_usable_counts(int res) {
  check_range(res, 0, 3, "res");
  return res == 2 ? SNK_MLX_USABLE_RES2 : (res == 3 ? SNK_MLX_USABLE_RES3 : 32767.0);
}

void Mlx90393Config::validate() const {
  check_range(gain_sel, 0, 7, "gain_sel");
  check_range(res_x, 0, 3, "res_x");
  check_range(res_y, 0, 3, "res_y");
  check_range(res_z, 0, 3, "res_z");
  if (hallconf != 0xC && hallconf != 0x0) fail("hallconf must be 0xC or 0x0, got ", hallconf);
  check_range(osr, 0, 3, "osr");
  check_range(dig_filt, 0, 7, "dig_filt");
  if ((osr == 0 && dig_filt <= 1) || (osr == 1 && dig_filt == 0))
    fail("(osr, dig_filt) = (", osr, ", ", dig_filt,
         ") is not permitted (datasheet: (0, 0), (0, 1), (1, 0) are forbidden)");
  check_range(osr2, 0, 3, "osr2");
  check_range(burst_data_rate, 0, 63, "burst_data_rate");
  detail::require_positive(tref, "tref");
}

Eigen::Vector3d Mlx90393Config::sensitivity() const {
  validate();
  const double f = hallconf == 0xC ? 1.0 : kHall0Factor;
  const double xy = f * kSensXyHallC[gain_sel], z = f * kSensZHallC[gain_sel];
  return {xy * std::ldexp(1.0, res_x), xy * std::ldexp(1.0, res_y), z * std::ldexp(1.0, res_z)};
}

Eigen::Vector3d Mlx90393Config::word_range() const {
  const Eigen::Vector3d s = sensitivity();
  const std::array<int, 3> res{res_x, res_y, res_z};
  Eigen::Vector3d out;
  for (int k = 0; k < 3; ++k) out[k] = s[k] * mlx90393_usable_counts(res[k]);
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
      out(r, k) = word_counts(w, res[k]) * s[k];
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
      const double counts = std::round(field_ut(r, k) / s[k]);
      if (res[k] <= 1) {
        // two's complement: an overflow wraps (the ADC result modulo 2^16)
        out(r, k) = std::fmod(std::fmod(counts, 65536.0) + 65536.0, 65536.0);
      } else {
        out(r, k) = std::clamp(counts + word_offset(res[k]), 0.0, 65535.0);
      }
    }
  }
  return out;
}

Eigen::Matrix<bool, Eigen::Dynamic, 1> mlx90393_saturated(
    const Mlx90393Config& config, const Eigen::Ref<const RowMatrixXd>& raw) {
  // validates the words (and the configuration) the same way as the conversion
  mlx90393_to_microtesla(config, raw);
  const std::array<int, 3> res{config.res_x, config.res_y, config.res_z};
  Eigen::Matrix<bool, Eigen::Dynamic, 1> out(raw.rows());
  for (Eigen::Index r = 0; r < raw.rows(); ++r) {
    bool sat = false;
    for (int k = 0; k < 3; ++k) {
      const double c = word_counts(raw(r, k), res[k]);
      const double lim = mlx90393_usable_counts(res[k]);
      // RES 0/1: the rails themselves are the only visible sign of an overflow
      sat = sat || (res[k] <= 1 ? (c >= lim || c <= -lim - 1.0) : std::abs(c) > lim);
    }
    out[r] = sat;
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
