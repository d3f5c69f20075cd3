// Sensor node: sampling rate, frames out, faults and configuration, on chip models.
#include <gtest/gtest.h>

#include "fakes.hpp"

extern "C" {
#include "sensor_node.h"
}

namespace {

struct Node : ::testing::Test {
  ModelI2c i2c;
  FakeClock clock;
  FakeLink out;
  snk_sensor_node_t node{};

  // Poll every simulated millisecond until `ms` have passed (a re-init's reset
  // delay also advances the fake clock).
  void run_ms(uint32_t ms) {
    const uint32_t end = clock.now + ms;
    while (clock.now < end) {
      snk_sensor_node_poll(&node);
      ++clock.now;
    }
  }
  std::vector<snk_sensor_data_t> sensor_frames() const {
    std::vector<snk_sensor_data_t> v;
    for (auto &f : out.sent) {
      snk_msg_t m;
      if (snk_decode(&f, &m) == SNK_OK && m.type == SNK_MSG_SENSOR_DATA) v.push_back(m.u.sensor);
    }
    return v;
  }
  std::vector<snk_status_t> status_frames() const {
    std::vector<snk_status_t> v;
    for (auto &f : out.sent) {
      snk_msg_t m;
      if (snk_decode(&f, &m) == SNK_OK && m.type == SNK_MSG_STATUS) v.push_back(m.u.status);
    }
    return v;
  }
};

}  // namespace

TEST(SensorIndex, MatchesTheCoreOrder) {
  // per side [B1 s1, B1 s2, B2, B3, B4, B5], left side first
  EXPECT_EQ(snk_sensor_index_of(1, 0), 0);
  EXPECT_EQ(snk_sensor_index_of(1, 1), 1);
  EXPECT_EQ(snk_sensor_index_of(1, 2), 6);
  EXPECT_EQ(snk_sensor_index_of(1, 3), 7);
  EXPECT_EQ(snk_sensor_index_of(2, 0), 2);
  EXPECT_EQ(snk_sensor_index_of(2, 1), 8);
  EXPECT_EQ(snk_sensor_index_of(5, 0), 5);
  EXPECT_EQ(snk_sensor_index_of(5, 1), 11);
  EXPECT_EQ(snk_sensor_index_of(5, 2), -1);
  EXPECT_EQ(snk_sensor_index_of(6, 0), -1);
}

TEST_F(Node, SaturatedAxisIsClippedAndFlaggedInSensorData) {
  ASSERT_EQ(snk_sensor_node_init(&node, 2, &i2c.hal, &clock.hal, &out.hal, 20), 2);
  for (int k = 0; k < 2; ++k) i2c.chip[k].clock = &clock.hal;  // datasheet burst timing
  i2c.chip[0].field[2] = 25000;  // beyond the usable +-22000 of the robot's RES 2
  i2c.chip[1].field[2] = 21000;
  run_ms(100);
  auto frames = sensor_frames();
  ASSERT_EQ(frames.size(), 10u);
  for (const auto &s : frames) {
    if (s.sensor == 2) {
      EXPECT_EQ(s.flags, SNK_SENSOR_FLAG_SATURATED);
      EXPECT_EQ(s.z, 22000);
    } else {
      EXPECT_EQ(s.flags, 0);  // no FAULT either: every 20 ms read found data-ready
      EXPECT_EQ(s.z, 21000);
    }
  }
}

TEST_F(Node, SamplesAtFiftyHertzAndSendsOneFramePerSensor) {
  i2c.chip[0].field[0] = -123;
  i2c.chip[0].field[2] = 4567;
  i2c.chip[1].field[1] = 89;
  ASSERT_EQ(snk_sensor_node_init(&node, 3, &i2c.hal, &clock.hal, &out.hal, 20), 2);
  EXPECT_EQ(i2c.chip[0].burst, 1);
  run_ms(1000);
  auto frames = sensor_frames();
  ASSERT_EQ(frames.size(), 100u);  // 50 samples (t = 0, 20, ..., 980 ms) x 2 sensors
  EXPECT_EQ(node.samples, 50u);
  for (size_t i = 0; i < frames.size(); ++i) {
    const auto &s = frames[i];
    EXPECT_EQ(s.sensor, i % 2 == 0 ? 3 : 9);  // B3 left = pos 3, right = 6 + 3
    EXPECT_EQ(s.seq, (i / 2) % SNK_SENSOR_SEQ_MOD);
    EXPECT_EQ(s.flags, 0);
  }
  EXPECT_EQ(frames[0].x, -123);
  EXPECT_EQ(frames[0].z, 4567);
  EXPECT_EQ(frames[1].y, 89);
  auto st = status_frames();
  ASSERT_EQ(st.size(), 2u);  // samples 0 and 25
  EXPECT_EQ(st[0].body, 3);
  EXPECT_EQ(st[1].seq, 1);
  EXPECT_EQ(st[1].err_count, 0);
}

TEST_F(Node, HeadBodyHasFourSensors) {
  ASSERT_EQ(snk_sensor_node_init(&node, 1, &i2c.hal, &clock.hal, &out.hal, 20), 4);
  run_ms(1);
  auto frames = sensor_frames();
  ASSERT_EQ(frames.size(), 4u);
  EXPECT_EQ(frames[0].sensor, 0);
  EXPECT_EQ(frames[1].sensor, 1);
  EXPECT_EQ(frames[2].sensor, 6);
  EXPECT_EQ(frames[3].sensor, 7);
}

TEST_F(Node, I2cFailuresGiveFaultFramesAndRecover) {
  ASSERT_EQ(snk_sensor_node_init(&node, 2, &i2c.hal, &clock.hal, &out.hal, 20), 2);
  i2c.chip[1].field[2] = 77;
  // 3 reads x 3 attempts fail -> 3 fault samples, then re-init and recovery
  i2c.chip[1].fail_next = MLX_REINIT_AFTER_FAILURES * (MLX_MAX_RETRIES + 1);
  run_ms(200);  // 10 samples
  auto frames = sensor_frames();
  ASSERT_EQ(frames.size(), 20u);
  int faults = 0;
  for (auto &s : frames) {
    if (s.sensor != 8) {
      EXPECT_EQ(s.flags, 0);
      continue;
    }
    if (s.flags & SNK_SENSOR_FLAG_FAULT) {
      ++faults;
      EXPECT_EQ(s.z, 0);
    } else {
      EXPECT_EQ(s.z, 77);
    }
  }
  EXPECT_EQ(faults, MLX_REINIT_AFTER_FAILURES);
  EXPECT_EQ(node.dev[1].err_i2c, MLX_REINIT_AFTER_FAILURES * (MLX_MAX_RETRIES + 1));
  EXPECT_EQ(node.dev[1].reinits, 1);
  EXPECT_EQ(snk_sensor_node_errors(&node), (uint32_t)MLX_REINIT_AFTER_FAILURES * (MLX_MAX_RETRIES + 1));
  auto st = status_frames();
  ASSERT_FALSE(st.empty());
  EXPECT_TRUE(st[0].flags & SNK_STATUS_SENSOR_FAULT);  // sample 0 had faulted
}

TEST_F(Node, ConfigFramesAreAppliedOrRejected) {
  ASSERT_EQ(snk_sensor_node_init(&node, 4, &i2c.hal, &clock.hal, &out.hal, 20), 2);
  snk_frame_t f;
  snk_sensor_config_t bad = {4, 5, 0xC, 0, 0, 0, /*osr*/ 0, 0, /*dig_filt*/ 1, 0, 1};
  snk_encode_sensor_config(&bad, &f);
  snk_sensor_node_handle(&node, &f);
  EXPECT_EQ(node.config_rejected, 1);
  EXPECT_EQ(node.cfg.gain_sel, SNK_MLX_GAIN_SEL);  // unchanged
  snk_sensor_config_t other = {2, 5, 0xC, 1, 1, 1, 2, 0, 3, 0, 2};  // for body 2 only
  snk_encode_sensor_config(&other, &f);
  snk_sensor_node_handle(&node, &f);
  EXPECT_EQ(node.cfg.gain_sel, SNK_MLX_GAIN_SEL);
  snk_sensor_config_t good = {SNK_CONFIG_TARGET_ALL, 5, 0xC, 2, 2, 3, 2, 0, 3, 0, 3};
  snk_encode_sensor_config(&good, &f);
  snk_sensor_node_handle(&node, &f);
  EXPECT_EQ(node.config_rejected, 0);
  i2c.chip[0].field[2] = -300;
  run_ms(1);
  uint16_t reg2 = i2c.chip[0].reg[MLX_REG2];
  EXPECT_EQ((reg2 >> MLX_REG2_RES_Z_SHIFT) & 3u, 3u);
  EXPECT_EQ((reg2 >> MLX_REG2_OSR_SHIFT) & 3u, 2u);
  EXPECT_EQ((reg2 >> MLX_REG2_DIG_FILT_SHIFT) & 7u, 3u);
  EXPECT_EQ((i2c.chip[0].reg[MLX_REG0] >> MLX_REG0_GAIN_SHIFT) & 7u, 5u);
  auto frames = sensor_frames();
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].z, -300);  // RES 3 offset applied by the chip and removed by the driver
  f.data[2] ^= 0x01;              // corrupted frame: counted, ignored
  snk_sensor_node_handle(&node, &f);
  EXPECT_EQ(node.bad_frames, 1);
}

TEST_F(Node, StatusReportsTheFingerprintOfTheActiveConfiguration) {
  ASSERT_EQ(snk_sensor_node_init(&node, 3, &i2c.hal, &clock.hal, &out.hal, 20), 2);
  snk_sensor_config_t boot = {3, SNK_MLX_GAIN_SEL, SNK_MLX_HALLCONF, SNK_MLX_RES_XYZ,
                              SNK_MLX_RES_XYZ, SNK_MLX_RES_XYZ, SNK_MLX_OSR, SNK_MLX_OSR2,
                              SNK_MLX_DIG_FILT, SNK_MLX_BURST_DATA_RATE, 0};
  run_ms(1);
  auto st = status_frames();
  ASSERT_EQ(st.size(), 1u);
  EXPECT_EQ(st[0].last_cmd_seq, snk_sensor_config_fingerprint(&boot));
  // the fingerprint is the CRC-8 of SENSOR_CONFIG bytes b1..b4
  snk_frame_t f;
  ASSERT_EQ(snk_encode_sensor_config(&boot, &f), SNK_OK);
  EXPECT_EQ(snk_sensor_config_fingerprint(&boot), snk_crc8(&f.data[1], 4));
  snk_sensor_config_t other = boot;
  other.gain_sel = 2;
  snk_encode_sensor_config(&other, &f);
  snk_sensor_node_handle(&node, &f);
  out.sent.clear();
  run_ms(SNK_NODE_STATUS_EVERY * 20);
  st = status_frames();
  ASSERT_EQ(st.size(), 1u);
  EXPECT_EQ(st[0].last_cmd_seq, snk_sensor_config_fingerprint(&other));
  EXPECT_NE(snk_sensor_config_fingerprint(&other), snk_sensor_config_fingerprint(&boot));
}

TEST_F(Node, SensorConfigCostsNoFaultFrameAndOneSharedFirstSampleWait) {
  ASSERT_EQ(snk_sensor_node_init(&node, 1, &i2c.hal, &clock.hal, &out.hal, 20), 4);
  for (int k = 0; k < 4; ++k) i2c.chip[k].clock = &clock.hal;  // datasheet burst timing
  run_ms(100);
  snk_sensor_config_t cfg = {SNK_CONFIG_TARGET_ALL, 2, 0xC, 2, 2, 2, 2, 0, 2, 0, 5};
  snk_frame_t f;
  snk_encode_sensor_config(&cfg, &f);
  snk_sensor_node_handle(&node, &f);
  out.sent.clear();
  const uint32_t delayed = clock.delayed;
  run_ms(200);
  for (const auto &s : sensor_frames()) EXPECT_EQ(s.flags, 0) << int(s.sensor);
  // 4 x (EX -> RT 1 ms + reset 2 ms); the first conversions overlap (one wait of at
  // most 7 ms, not 4 x 7 ms), and the next sample, read less than a period after the
  // delayed ones, is waited for once more (<= 6 ms): 25 ms against 40 sequentially
  EXPECT_LE(clock.delayed - delayed, 4u * (MLX_EX_RT_WAIT_MS + MLX_RESET_WAIT_MS) +
                                         (mlx_first_sample_us(&node.cfg) + 999u) / 1000u +
                                         (mlx_burst_period_us(&node.cfg, 1) + 999u) / 1000u);
  EXPECT_EQ(node.dev[3].cfg.gain_sel, 2);
  EXPECT_EQ(node.dev[0].reinits, 1);
}
