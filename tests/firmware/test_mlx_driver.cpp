// MLX90393 driver against scripted I2C byte exchanges (datasheet §15-16 protocol).
#include <gtest/gtest.h>

#include "fakes.hpp"

extern "C" {
#include "mlx90393_driver.h"
}

namespace {

constexpr uint8_t kAddr = 0x0C;

// Exact bytes of a successful init with the default configuration
// (gain 3, HALLCONF 0xC, RES 2, OSR 2, DIG_FILT 2, burst rate 0).
void script_default_init(ScriptedI2c &i2c) {
  i2c.expect(kAddr, {0x80}, {0x00});                        // EX
  i2c.expect(kAddr, {0xF0}, {0x00});                        // RT
  i2c.expect(kAddr, {0x50, 0x00}, {0x04, 0x00, 0x7C});      // RR reg0 (RS set after reset)
  i2c.expect(kAddr, {0x60, 0x00, 0x3C, 0x00}, {0x00});      // WR reg0 GAIN 3 | HALLCONF C
  i2c.expect(kAddr, {0x50, 0x00}, {0x00, 0x00, 0x3C});      // verify
  i2c.expect(kAddr, {0x50, 0x04}, {0x00, 0x80, 0x00});      // RR reg1 (bit 15 set: kept)
  i2c.expect(kAddr, {0x60, 0x83, 0x80, 0x04}, {0x00});      // WR reg1 BURST_SEL=zyx
  i2c.expect(kAddr, {0x50, 0x04}, {0x00, 0x83, 0x80});
  i2c.expect(kAddr, {0x50, 0x08}, {0x00, 0x00, 0x00});      // RR reg2
  i2c.expect(kAddr, {0x60, 0x05, 0x4A, 0x08}, {0x00});      // WR reg2 OSR 2 | DIG_FILT 2 | RES 2
  i2c.expect(kAddr, {0x50, 0x08}, {0x00, 0x05, 0x4A});
  i2c.expect(kAddr, {0x1E}, {0x80});                        // SB zyx -> BURST_MODE
}

struct Driver : ::testing::Test {
  ScriptedI2c i2c;
  FakeClock clock;
  mlx_dev_t dev{};
  mlx_config_t cfg{};
  void SetUp() override {
    mlx_default_config(&cfg);
    script_default_init(i2c);
    ASSERT_EQ(mlx_init(&dev, &i2c.hal, &clock.hal, kAddr, &cfg), MLX_OK);
    ASSERT_TRUE(i2c.mismatches.empty()) << i2c.mismatches.front();
    ASSERT_TRUE(i2c.script.empty());
  }
};

}  // namespace

TEST_F(Driver, InitProgramsRegistersAndWaitsAfterReset) {
  EXPECT_EQ(dev.ready, 1);
  EXPECT_EQ(clock.delayed, (uint32_t)(MLX_EX_RT_WAIT_MS + MLX_RESET_WAIT_MS));
  EXPECT_EQ(i2c.calls, 12);
  EXPECT_EQ(mlx_error_total(&dev), 0u);
  // the first read waits for the first sample, datasheet rev. 011 Table 8 Max column
  // (T_STBY 264 + T_ACTIVE 432 + 3 T_CONVM 3 x 1603 + T_CONV_END 120 + T_INT_RDY 132
  // = 5757 us) on the slowest main oscillator (+5 % trim +5 % drift): 6333 us -> 7 ms
  EXPECT_EQ(mlx_first_sample_us(&cfg), 6333u);
  clock.now += 2;
  i2c.expect(kAddr, {0x4E}, {0x82, 0x80, 0, 0x80, 0, 0x80, 0});
  int16_t xyz[3];
  ASSERT_EQ(mlx_read(&dev, xyz), MLX_OK);
  EXPECT_EQ(clock.delayed, (uint32_t)(MLX_EX_RT_WAIT_MS + MLX_RESET_WAIT_MS + 7 - 2));
  clock.now += 20;  // later reads do not wait
  i2c.expect(kAddr, {0x4E}, {0x82, 0x80, 0, 0x80, 0, 0x80, 0});
  ASSERT_EQ(mlx_read(&dev, xyz), MLX_OK);
  EXPECT_EQ(clock.delayed, (uint32_t)(MLX_EX_RT_WAIT_MS + MLX_RESET_WAIT_MS + 5));
}

TEST_F(Driver, BurstReadDecodesSignedCountsBigEndian) {
  dev.cfg.res_x = dev.cfg.res_y = dev.cfg.res_z = 0;  // two's complement words
  // status 0x82: BURST_MODE | D=2 (6 data bytes); x=-200, y=+300, z=-32768
  i2c.expect(kAddr, {0x4E}, {0x82, 0xFF, 0x38, 0x01, 0x2C, 0x80, 0x00});
  int16_t xyz[3];
  ASSERT_EQ(mlx_read(&dev, xyz), MLX_OK);
  EXPECT_EQ(xyz[0], -200);
  EXPECT_EQ(xyz[1], 300);
  EXPECT_EQ(xyz[2], -32768);
  EXPECT_EQ(dev.saturated, 0x4);  // at RES 0 a word at the rail is all that shows an overflow
  EXPECT_TRUE(i2c.mismatches.empty());
}

TEST_F(Driver, Res2AndRes3RemoveTheUnsignedOffset) {
  dev.cfg.res_x = 2;  // 0x8000 = zero field
  dev.cfg.res_y = 3;  // 0x4000 = zero field
  dev.cfg.res_z = 0;
  i2c.expect(kAddr, {0x4E}, {0x82, 0x80, 0x10, 0x3F, 0xF0, 0x00, 0x05});
  int16_t xyz[3];
  ASSERT_EQ(mlx_read(&dev, xyz), MLX_OK);
  EXPECT_EQ(xyz[0], 16);
  EXPECT_EQ(xyz[1], -16);
  EXPECT_EQ(xyz[2], 5);
  EXPECT_EQ(dev.saturated, 0);
}

TEST_F(Driver, BeyondTheUsableRangeIsClippedAndFlaggedNeverWrapped) {
  dev.cfg.res_z = 3;
  // x = +22000 (edge, fine), y = -22001 (RES 2: beyond +-22000), z = +11001 (RES 3: beyond +-11000)
  const uint16_t wx = 0x8000 + 22000, wy = 0x8000 - 22001, wz = 0x4000 + 11001;
  i2c.expect(kAddr, {0x4E}, {0x82, uint8_t(wx >> 8), uint8_t(wx), uint8_t(wy >> 8), uint8_t(wy),
                             uint8_t(wz >> 8), uint8_t(wz)});
  int16_t xyz[3];
  ASSERT_EQ(mlx_read(&dev, xyz), MLX_OK);
  EXPECT_EQ(xyz[0], 22000);
  EXPECT_EQ(xyz[1], -22000);
  EXPECT_EQ(xyz[2], 11000);
  EXPECT_EQ(dev.saturated, 0x6);
}

TEST_F(Driver, ErrorStatusIsRetriedAndCounted) {
  dev.cfg.res_z = 0;
  i2c.expect(kAddr, {0x4E}, {0x92, 0, 0, 0, 0, 0, 0});  // ERROR bit
  i2c.expect(kAddr, {0x4E}, {0x82, 0x00, 0x01, 0x00, 0x02, 0x00, 0x03});
  int16_t xyz[3];
  ASSERT_EQ(mlx_read(&dev, xyz), MLX_OK);
  EXPECT_EQ(xyz[2], 3);
  EXPECT_EQ(dev.err_status, 1);
  EXPECT_EQ(dev.retries_ok, 1);
}

TEST_F(Driver, WrongByteCountInStatusIsRejected) {
  // D=1 announces 4 bytes while 6 were read: counted, retried
  for (int i = 0; i <= MLX_MAX_RETRIES; ++i) i2c.expect(kAddr, {0x4E}, {0x81, 1, 2, 3, 4, 5, 6});
  int16_t xyz[3];
  EXPECT_EQ(mlx_read(&dev, xyz), MLX_E_COUNT);
  EXPECT_EQ(dev.err_count, MLX_MAX_RETRIES + 1);
}

TEST_F(Driver, SedIsOnlyAWarning) {
  i2c.expect(kAddr, {0x4E}, {0x8A, 0x00, 0x07, 0x00, 0x08, 0x00, 0x09});
  int16_t xyz[3];
  ASSERT_EQ(mlx_read(&dev, xyz), MLX_OK);
  EXPECT_EQ(dev.sed_warnings, 1);
  EXPECT_EQ(mlx_error_total(&dev), 0u);
}

TEST_F(Driver, PersistentNackTriggersReinitAfterThreeFailedReads) {
  int16_t xyz[3];
  for (int r = 0; r < MLX_REINIT_AFTER_FAILURES; ++r) {
    for (int i = 0; i <= MLX_MAX_RETRIES; ++i) i2c.expect(kAddr, {0x4E}, {}, -1);
    EXPECT_EQ(mlx_read(&dev, xyz), MLX_E_I2C);
  }
  EXPECT_EQ(dev.err_i2c, MLX_REINIT_AFTER_FAILURES * (MLX_MAX_RETRIES + 1));
  EXPECT_EQ(dev.ready, 0);
  script_default_init(i2c);
  i2c.expect(kAddr, {0x4E}, {0x82, 0, 1, 0, 1, 0, 1});
  EXPECT_EQ(mlx_read(&dev, xyz), MLX_OK);
  EXPECT_EQ(dev.reinits, 1);
  EXPECT_TRUE(i2c.script.empty());
  EXPECT_TRUE(i2c.mismatches.empty());
}

TEST_F(Driver, ResetBitDuringBurstForcesReconfiguration) {
  // a brown-out reset: RS set and BURST_MODE gone
  i2c.expect(kAddr, {0x4E}, {0x06, 0, 0, 0, 0, 0, 0});
  int16_t xyz[3];
  EXPECT_EQ(mlx_read(&dev, xyz), MLX_E_MODE);
  EXPECT_EQ(dev.ready, 0);
  EXPECT_EQ(dev.err_mode, 1);
  script_default_init(i2c);
  i2c.expect(kAddr, {0x4E}, {0x82, 0x80, 4, 0x80, 5, 0x80, 6});
  ASSERT_EQ(mlx_read(&dev, xyz), MLX_OK);
  EXPECT_EQ(xyz[0], 4);
}

TEST_F(Driver, IdleStatusWithoutResetBitAlsoReinitsAtOnce) {
  // The datasheet documents RS for the RT command only (rev. 011 §15.2, §15.4.1.2),
  // so a chip back from a power-on reset may answer RM with ERROR alone: BURST_MODE
  // is gone, which is enough to re-initialise without retries.
  i2c.expect(kAddr, {0x4E}, {0x10, 0, 0, 0, 0, 0, 0});
  int16_t xyz[3];
  EXPECT_EQ(mlx_read(&dev, xyz), MLX_E_MODE);
  EXPECT_EQ(dev.ready, 0);
  EXPECT_EQ(dev.err_status, 0);
  EXPECT_EQ(i2c.calls, 13);  // 12 of init + 1
}

TEST_F(Driver, ResetBitWithErrorIsNotRetriedAndReinitsAtOnce) {
  // After a brown-out the idle chip answers RM with ERROR | RS: one failed read, no retries.
  i2c.expect(kAddr, {0x4E}, {0x16, 0, 0, 0, 0, 0, 0});
  int16_t xyz[3];
  EXPECT_EQ(mlx_read(&dev, xyz), MLX_E_MODE);
  EXPECT_EQ(dev.ready, 0);
  EXPECT_EQ(i2c.calls, 13);  // 12 of init + 1
  EXPECT_TRUE(i2c.script.empty());
}

TEST(DriverConfig, ReadBackMismatchFailsInit) {
  ScriptedI2c i2c;
  FakeClock clock;
  mlx_config_t cfg;
  mlx_default_config(&cfg);
  i2c.expect(kAddr, {0x80}, {0x00});
  i2c.expect(kAddr, {0xF0}, {0x00});
  i2c.expect(kAddr, {0x50, 0x00}, {0x00, 0x00, 0x00});
  i2c.expect(kAddr, {0x60, 0x00, 0x3C, 0x00}, {0x00});
  i2c.expect(kAddr, {0x50, 0x00}, {0x00, 0x00, 0x30});  // HALLCONF did not stick
  mlx_dev_t dev;
  EXPECT_EQ(mlx_init(&dev, &i2c.hal, &clock.hal, kAddr, &cfg), MLX_E_VERIFY);
  EXPECT_EQ(dev.ready, 0);
}

TEST(DriverConfig, ForbiddenOsrDigFiltPairsAreRejected) {
  mlx_config_t c;
  mlx_default_config(&c);
  int allowed = 0;
  for (uint8_t osr = 0; osr < 4; ++osr) {
    for (uint8_t df = 0; df < 8; ++df) {
      c.osr = osr;
      c.dig_filt = df;
      bool forbidden = (osr == 0 && df <= 1) || (osr == 1 && df == 0);
      if (forbidden) EXPECT_FALSE(mlx_config_valid(&c, 1000)) << int(osr) << "," << int(df);
      allowed += mlx_config_valid(&c, 1000);
    }
  }
  // 32 pairs - 3 forbidden - those too slow for 1 s: OSR 3 / DIG_FILT 7 takes
  // 3 * 66.6 ms = 200 ms so every remaining pair fits in 1 s.
  EXPECT_EQ(allowed, 29);
}

TEST(DriverConfig, ConversionTimeFollowsTheDatasheetFormula) {
  mlx_config_t c;
  mlx_default_config(&c);
  c.osr = 1;
  c.dig_filt = 2;
  // Datasheet rev. 011 Table 8: T_CONVM = 67 + 64 2^OSR (2 + 2^DIG_FILT), T_CONVT = 67 + 192 2^OSR2
  EXPECT_EQ(mlx_conversion_time_us(&c, 1, 0), 67u + 64u * 2u * 6u);
  EXPECT_EQ(mlx_conversion_time_us(&c, 3, 1), 3u * 835u + 67u + 192u);
  // BURST_DATA_RATE > 0: T_INTERVAL + T_CONV_BURST_DLY (T_ACTIVE 360 + 3 T_CONVM + T_CONV_END
  // 100, Nom column) + T_INT_RDY 132; slowest: T_INTERVAL on the low-power oscillator +9 %,
  // the rest at the Max column (432, 120) on the main oscillator +10 %
  c.burst_data_rate = 1;
  EXPECT_EQ(mlx_burst_period_us(&c, 0), 20000u + 360u + 3u * 835u + 100u + 132u);
  EXPECT_EQ(mlx_burst_period_us(&c, 1), 21800u + (1100u * (432u + 3u * 835u + 120u + 132u) + 999u) / 1000u);
  // so BURST_DATA_RATE 1 cannot serve a 20 ms sample period (the interval alone fits)
  EXPECT_FALSE(mlx_config_valid(&c, 20));
  EXPECT_TRUE(mlx_config_valid(&c, 26));
  // BURST_DATA_RATE 0: T_CONV_BURST_NDLY = 3 T_CONVM + T_CONV_END, no T_ACTIVE
  c.burst_data_rate = 0;
  EXPECT_EQ(mlx_burst_period_us(&c, 0), 3u * 835u + 100u + 132u);
  c.osr = 3;
  c.dig_filt = 7;
  EXPECT_EQ(mlx_conversion_time_us(&c, 3, 0), 3u * (67u + 64u * 8u * 130u));
  EXPECT_FALSE(mlx_config_valid(&c, 20));  // 200 ms > the 20 ms sample period
  mlx_default_config(&c);
  EXPECT_TRUE(mlx_config_valid(&c, 20));
  // the robot's configuration: 3 x 1603 + 100 + 132 = 5041 us nominal (Table 19: 5.30 ms
  // for TXYZ, which adds T_CONVT 259 us), 1.10 x (3 x 1603 + 120 + 132) = 5567.1 us at worst
  EXPECT_EQ(mlx_burst_period_us(&c, 0), 5041u);
  EXPECT_EQ(mlx_burst_period_us(&c, 1), 5568u);
  c.gain_sel = 8;
  EXPECT_FALSE(mlx_config_valid(&c, 20));
}

// Datasheet rev. 011 Table 19, typical T_CONV(TXYZ) in ms at OSR2 = 0, typed as printed
// (rows DIG_FILT 0..7, columns OSR 0..3). Every cell is the Table 8 sum T_CONVT +
// 3 T_CONVM + T_CONV_END (Nom 100 us) plus 0.128..0.136 ms: 0.13 ms (the driver's
// T_INT_RDY term) and the table's rounding to 0.01 ms (+-5 us).
TEST(DriverConfig, MeasurementTimeMatchesTable19) {
  const double table19[8][4] = {{1.27, 1.84, 3.00, 5.30},       {1.46, 2.23, 3.76, 6.84},
                                {1.84, 3.00, 5.30, 9.91},       {2.61, 4.53, 8.37, 16.05},
                                {4.15, 7.60, 14.52, 28.34},     {7.22, 13.75, 26.80, 52.92},
                                {13.36, 26.04, 51.38, 102.07}, {25.65, 50.61, 100.53, 200.37}};
  mlx_config_t c;
  mlx_default_config(&c);
  for (uint8_t df = 0; df < 8; ++df) {
    for (uint8_t osr = 0; osr < 4; ++osr) {
      c.osr = osr;
      c.dig_filt = df;
      c.osr2 = 0;
      const double ours_us = mlx_conversion_time_us(&c, 3, 1) + MLX_T_CONV_END_US + MLX_T_INT_RDY_US;
      EXPECT_NEAR(ours_us, table19[df][osr] * 1000.0, 5.0 + 1e-9) << int(osr) << "," << int(df);
    }
  }
}