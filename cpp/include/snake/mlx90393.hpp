// Melexis MLX90393 3-axis Hall sensor: register settings and the conversion of
// raw output words to microtesla and degrees Celsius.
//
// Numbers are from the MLX90393 datasheet (Melexis 3901090393, rev. 011, 24 Sep
// 2024; docs/tactile.md "Sources"): Table 17, sensitivity for HALLCONF 0xC at 25 degC
// (Table 18, the same at 35 degC, is not used), and its footnote 11, HALLCONF 0x0 =
// 98/75 of it; Table 21, the RES_XYZ output formats at TCMP_EN = 0 (RES 0/1 two's
// complement over +-2^15; RES 2 unsigned with 0x8000 = 0 field, usable +-22000 LSB;
// RES 3 unsigned with 0x4000 = 0 field, usable +-11000 LSB); Table 7, the temperature
// sensor (45.2 LSB/degC, 46244 LSB at 25 degC); Table 8, T_CONVM. The temperature
// formula 35 + (T - TREF) / 45.2 with TREF from register 0x24 is Melexis' application
// note on temperature compensation, as used by the RIOT and mjd_mlx90393 drivers.
// The robot's one configuration is firmware/common/sensor_config.h: a
// default-constructed Mlx90393Config is that configuration.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "sensor_config.h"
#include "snake/cpg.hpp"

namespace snake {

/// Measurement settings of one MLX90393 (registers 0x00..0x02).
struct Mlx90393Config {
  int gain_sel = SNK_MLX_GAIN_SEL;   ///< GAIN_SEL, 0 (largest LSB, widest range) .. 7
  int res_x = SNK_MLX_RES_XYZ;       ///< RES_X, 0..3: each step doubles the LSB size
  int res_y = SNK_MLX_RES_XYZ;       ///< RES_Y, 0..3
  int res_z = SNK_MLX_RES_XYZ;       ///< RES_Z, 0..3
  int hallconf = SNK_MLX_HALLCONF;   ///< HALLCONF, 0xC (default spinning) or 0x0
  int osr = SNK_MLX_OSR;             ///< OSR, 0..3: magnetic oversampling 2^OSR
  int dig_filt = SNK_MLX_DIG_FILT;   ///< DIG_FILT, 0..7: digital filter 2^DIG_FILT
  double tref = 46696;               ///< temperature word at 35 degC (register 0x24); default
                                     ///< 46244 + 10 x 45.2 from Table 7 (derived)
  int osr2 = SNK_MLX_OSR2;           ///< OSR2, 0..3: temperature oversampling
  int burst_data_rate = SNK_MLX_BURST_DATA_RATE;  ///< BURST_DATA_RATE, 0..63 (x 20 ms)

  /// Throws std::invalid_argument naming the first field out of range, or the
  /// forbidden (OSR, DIG_FILT) pairs (0, 0), (0, 1), (1, 0).
  void validate() const;
  /// Sensitivity (uT/LSB) of the x, y, z channels.
  Eigen::Vector3d sensitivity() const;
  /// Usable range (uT) of each channel: +-2^15 LSB at RES 0/1, +-22000 at RES 2,
  /// +-11000 at RES 3, times the sensitivity.
  Eigen::Vector3d word_range() const;
  /// Conversion time of one magnetic axis, T_CONVM = 67 + 64 * 2^OSR * (2 + 2^DIG_FILT) us.
  double conversion_time_us() const;
};

/// Usable counts of an axis at resolution res: 32767 (RES 0/1), 22000, 11000.
double mlx90393_usable_counts(int res);

/// Raw 16-bit output words (unsigned, 0..65535, as read MSB << 8 | LSB) to uT.
/// raw: (m, 3) columns x, y, z. RES 0/1 words are two's complement; RES 2 words
/// carry an offset of 32768 and RES 3 words an offset of 16384. Throws on
/// non-integer or out-of-range words.
RowMatrixXd mlx90393_to_microtesla(const Mlx90393Config& config,
                                   const Eigen::Ref<const RowMatrixXd>& raw);

/// What the chip outputs for fields (m, 3) in uT: RES 0/1 words wrap around
/// (two's complement overflow), RES 2/3 words clip at the ends of the 16-bit word.
RowMatrixXd mlx90393_to_words(const Mlx90393Config& config,
                              const Eigen::Ref<const RowMatrixXd>& field_ut);

/// Per sample (m,): true when any axis of the raw words (m, 3) is outside the
/// usable range (RES 2/3) or at the end of the word (RES 0/1, where an
/// overflow wraps and cannot be told from a valid reading).
Eigen::Matrix<bool, Eigen::Dynamic, 1> mlx90393_saturated(
    const Mlx90393Config& config, const Eigen::Ref<const RowMatrixXd>& raw);

/// Temperature word (unsigned 16-bit) to degC: 35 + (word - tref) / 45.2.
Eigen::VectorXd mlx90393_temperature(const Mlx90393Config& config,
                                     const Eigen::Ref<const Eigen::VectorXd>& word);

}  // namespace snake
