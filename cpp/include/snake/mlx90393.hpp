// Melexis MLX90393 3-axis Hall sensor: register settings and the conversion of
// raw output words to microtesla and degrees Celsius.
//
// Every number here comes from the MLX90393 datasheet (Melexis, rev. 006,
// 2020): the two sensitivity tables "for given gain and resolution selection"
// (one for HALLCONF = 0xC, one for HALLCONF = 0x0), the output-format notes of
// the RES_XYZ field (RES 2 and 3 are unsigned with an offset), the temperature
// sensor characteristics (45.2 LSB/degC, typical TREF = 46244 at 25 degC) and
// the conversion-time formula T_CONVM of the OSR / DIG_FILT section.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "snake/cpg.hpp"

namespace snake {

/// Measurement settings of one MLX90393 (registers 0x00 and 0x02).
struct Mlx90393Config {
  int gain_sel = 7;     ///< GAIN_SEL, 0 (largest LSB, widest range) .. 7 (smallest LSB)
  int res_x = 0;        ///< RES_X, 0..3: each step doubles the LSB size (and the range)
  int res_y = 0;        ///< RES_Y, 0..3
  int res_z = 0;        ///< RES_Z, 0..3
  int hallconf = 0xC;   ///< HALLCONF, 0xC (default spinning) or 0x0
  int osr = 0;          ///< OSR, 0..3: magnetic oversampling 2^OSR
  int dig_filt = 0;     ///< DIG_FILT, 0..7: digital filter 2^DIG_FILT
  double tref = 46244;  ///< temperature word at 25 degC (typical; per chip in register 0x24)

  /// Throws std::invalid_argument naming the first field out of range.
  void validate() const;
  /// Sensitivity (uT/LSB) of the x, y, z channels.
  Eigen::Vector3d sensitivity() const;
  /// Largest |B| (uT) each channel can represent in its 16-bit output word.
  Eigen::Vector3d word_range() const;
  /// Conversion time of one magnetic axis, T_CONVM = 67 + 64 * 2^OSR * (2 + 2^DIG_FILT) us.
  double conversion_time_us() const;
};

/// Raw 16-bit output words (unsigned, 0..65535, as read MSB << 8 | LSB) to uT.
/// raw: (m, 3) columns x, y, z. RES 0/1 words are two's complement; RES 2 words
/// carry an offset of 32768 and RES 3 words an offset of 16384 (datasheet,
/// RES_XYZ note). Throws on non-integer or out-of-range words.
RowMatrixXd mlx90393_to_microtesla(const Mlx90393Config& config,
                                   const Eigen::Ref<const RowMatrixXd>& raw);

/// Inverse of mlx90393_to_microtesla: quantize fields (m, 3) in uT to output
/// words, saturating at the ends of the word range (as the chip clips).
RowMatrixXd mlx90393_to_words(const Mlx90393Config& config,
                              const Eigen::Ref<const RowMatrixXd>& field_ut);

/// Temperature word (unsigned 16-bit) to degC: 25 + (word - tref) / 45.2.
Eigen::VectorXd mlx90393_temperature(const Mlx90393Config& config,
                                     const Eigen::Ref<const Eigen::VectorXd>& word);

}  // namespace snake
