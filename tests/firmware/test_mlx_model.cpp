// The MLX90393 driver against the datasheet-faithful chip model
// (firmware/sim/mlx90393_model.c): burst timing, data-ready, the EX -> RT
// wait, brown-out recovery and saturation. Each test fails on one of the
// driver bugs of issue 22.
#include <gtest/gtest.h>

#include "fakes.hpp"

extern "C" {
#include "mlx90393_driver.h"
#include "mlx90393_model.h"
}

namespace {

struct ModelBus {
  mlx_model_t chip{};
  snk_i2c_t hal{this, &ModelBus::transfer};
  static int transfer(void *ctx, uint8_t, const uint8_t *w, size_t wn, uint8_t *r, size_t rn) {
    return mlx_model_transfer(&static_cast<ModelBus *>(ctx)->chip, w, wn, r, rn);
  }
};

struct WithModel : ::testing::Test {
  ModelBus bus;
  FakeClock clock;
  mlx_dev_t dev{};
  mlx_config_t cfg{};
  void SetUp() override {
    clock.now = 1000;
    mlx_model_init(&bus.chip);
    bus.chip.clock = &clock.hal;
    mlx_default_config(&cfg);
  }
  // Reads every `period_ms` for `n` samples; returns the failed reads.
  int run(int n, uint32_t period_ms) {
    int failed = 0;
    int16_t xyz[3];
    for (int i = 0; i < n; ++i) {
      clock.now += period_ms;
      if (mlx_read(&dev, xyz) != MLX_OK) ++failed;
    }
    return failed;
  }
};

}  // namespace

TEST_F(WithModel, FirstReadAfterInitHasData) {
  ASSERT_EQ(mlx_init(&dev, &bus.hal, &clock.hal, 0x0C, &cfg), MLX_OK);
  int16_t xyz[3];
  bus.chip.field[2] = 1234;
  EXPECT_EQ(mlx_read(&dev, xyz), MLX_OK);  // no time passes: init waited for the sample
  EXPECT_EQ(xyz[2], 1234);
  EXPECT_EQ(bus.chip.drdy_errors, 0u);
}

TEST_F(WithModel, RobotConfigurationNeverReadsEarlyEvenOnTheSlowestOscillator) {
  // datasheet rev. 011 Table 8: main oscillator +5 % trim +5 % drift, low-power +4 % +5 %
  bus.chip.osc_permille = 100;
  bus.chip.lp_osc_permille = 90;
  ASSERT_EQ(mlx_init(&dev, &bus.hal, &clock.hal, 0x0C, &cfg), MLX_OK);
  int16_t xyz[3];
  EXPECT_EQ(mlx_read(&dev, xyz), MLX_OK);  // at once: the first-sample wait must cover it
  EXPECT_EQ(run(500, 20), 0);
  EXPECT_EQ(bus.chip.drdy_errors, 0u);
}

TEST_F(WithModel, BurstRateOneAt20msMissesSamplesWhichIsWhyTheCheckRejectsIt) {
  cfg.osr = 1;
  cfg.dig_filt = 2;
  cfg.burst_data_rate = 1;  // 20 ms interval + ~3 ms of measurement per cycle
  EXPECT_FALSE(mlx_config_valid(&cfg, 20));
  ASSERT_EQ(mlx_init(&dev, &bus.hal, &clock.hal, 0x0C, &cfg), MLX_OK);  // valid at 1 s
  // RM every 20 ms straight to the chip: one cycle is 20 ms + T_ACTIVE 0.36 + 3 x 0.835
  // + T_CONV_END 0.1 + 0.132 = 23.1 ms (Table 8, nominal), so 1 - 20 / 23.1 = 13 % of
  // the reads find data-ready low and get ERROR (the old check let this through)
  clock.now += 10;
  int errors = 0;
  for (int i = 0; i < 300; ++i) {
    clock.now += 20;
    uint8_t rm = MLX_CMD_RM | MLX_AXES_XYZ, r[7];
    ASSERT_EQ(mlx_model_transfer(&bus.chip, &rm, 1, r, sizeof(r)), 0);
    if (r[0] & MLX_ST_ERROR) ++errors;
  }
  EXPECT_GT(errors, 300 / 10);
  EXPECT_LT(errors, 300 / 5);
}

TEST_F(WithModel, DelayedReadWaitsForTheNextSampleInsteadOfFaulting) {
  ASSERT_EQ(mlx_init(&dev, &bus.hal, &clock.hal, 0x0C, &cfg), MLX_OK);
  int16_t xyz[3];
  ASSERT_EQ(mlx_read(&dev, xyz), MLX_OK);
  clock.now += 2;  // less than one burst period (5.04 ms nominal) later
  const uint32_t before = clock.delayed;
  EXPECT_EQ(mlx_read(&dev, xyz), MLX_OK);
  EXPECT_LE(clock.delayed - before, 4u);  // waited for the next conversion only
  EXPECT_EQ(bus.chip.drdy_errors, 0u);
}

TEST_F(WithModel, ModelRejectsRtSoonerThan1msAfterEx) {
  // the driver waits; the model's rule itself is checked by skipping the wait
  ASSERT_EQ(mlx_init(&dev, &bus.hal, &clock.hal, 0x0C, &cfg), MLX_OK);
  uint8_t st[1];
  uint8_t ex = MLX_CMD_EX, rt = MLX_CMD_RT;
  ASSERT_EQ(mlx_model_transfer(&bus.chip, &ex, 1, st, 1), 0);
  ASSERT_EQ(mlx_model_transfer(&bus.chip, &rt, 1, st, 1), 0);
  EXPECT_TRUE(st[0] & MLX_ST_ERROR);
  clock.now += 1;
  ASSERT_EQ(mlx_model_transfer(&bus.chip, &rt, 1, st, 1), 0);
  EXPECT_FALSE(st[0] & MLX_ST_ERROR);
}

TEST_F(WithModel, BrownOutCostsOneSample) {
  ASSERT_EQ(mlx_init(&dev, &bus.hal, &clock.hal, 0x0C, &cfg), MLX_OK);
  ASSERT_EQ(run(5, 20), 0);
  mlx_model_brown_out(&bus.chip);
  EXPECT_EQ(run(10, 20), 1);
  EXPECT_EQ(dev.reinits, 1);
}

TEST_F(WithModel, BrownOutWithoutResetBitAlsoCostsOneSample) {
  // the datasheet documents RS after RT only: a chip silent about its power-on reset
  ASSERT_EQ(mlx_init(&dev, &bus.hal, &clock.hal, 0x0C, &cfg), MLX_OK);
  ASSERT_EQ(run(5, 20), 0);
  mlx_model_brown_out(&bus.chip);
  bus.chip.reset_flag = 0;
  EXPECT_EQ(run(10, 20), 1);
  EXPECT_EQ(dev.reinits, 1);
}

TEST_F(WithModel, SlowChipAtBurstRateOneNeverReadsEarlyAtItsValidPeriod) {
  // the slowest-oscillator bound is what makes the period check safe at BURST_DATA_RATE > 0
  bus.chip.osc_permille = 100;
  bus.chip.lp_osc_permille = 90;
  cfg.osr = 1;
  cfg.dig_filt = 2;
  cfg.burst_data_rate = 1;
  uint32_t period = 20;
  while (!mlx_config_valid(&cfg, period)) ++period;  // the shortest period the check allows
  EXPECT_EQ(period, 26u);  // 25.3 ms worst case (test_mlx_driver.cpp)
  ASSERT_EQ(mlx_init(&dev, &bus.hal, &clock.hal, 0x0C, &cfg), MLX_OK);
  EXPECT_EQ(run(200, period), 0);
  EXPECT_EQ(bus.chip.drdy_errors, 0u);
}

TEST_F(WithModel, SaturationIsFlaggedAtRes2AndWrapsUnseenAtRes0) {
  ASSERT_EQ(mlx_init(&dev, &bus.hal, &clock.hal, 0x0C, &cfg), MLX_OK);
  int16_t xyz[3];
  bus.chip.field[0] = 100;
  bus.chip.field[2] = 30000;  // beyond RES 2's usable +-22000
  clock.now += 20;
  ASSERT_EQ(mlx_read(&dev, xyz), MLX_OK);
  EXPECT_EQ(xyz[0], 100);
  EXPECT_EQ(xyz[2], 22000);
  EXPECT_EQ(dev.saturated, 0x4);
  // the same overflow at RES 0 wraps into a plausible negative value
  mlx_config_t res0 = cfg;
  res0.res_x = res0.res_y = res0.res_z = 0;
  ASSERT_EQ(mlx_init(&dev, &bus.hal, &clock.hal, 0x0C, &res0), MLX_OK);
  bus.chip.field[2] = 40000;
  clock.now += 20;
  ASSERT_EQ(mlx_read(&dev, xyz), MLX_OK);
  EXPECT_EQ(xyz[2], 40000 - 65536);
  EXPECT_EQ(dev.saturated, 0);
}
