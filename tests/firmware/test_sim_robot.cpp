// The firmware simulator (sim_robot.h): the whole robot stays healthy through a sensor
// reconfiguration, as the real nodes do.
#include <gtest/gtest.h>

#include <vector>

extern "C" {
#include "protocol.h"
#include "sim_robot.h"
}

namespace {
std::vector<snk_msg_t> run(snk_sim_t *s, uint32_t &t, uint32_t ms) {
  std::vector<snk_msg_t> got;
  for (uint32_t k = 0; k < ms; ++k) {
    snk_sim_step(s, ++t);
    snk_frame_t f;
    while (snk_sim_pop(s, &f.id, &f.len, f.data)) {
      snk_msg_t m;
      if (snk_decode(&f, &m) == SNK_OK) got.push_back(m);
    }
  }
  return got;
}

int faulted(const std::vector<snk_msg_t> &msgs) {
  int n = 0;
  for (auto &m : msgs)
    if (m.type == SNK_MSG_SENSOR_DATA && (m.u.sensor.flags & SNK_SENSOR_FLAG_FAULT)) ++n;
  return n;
}
}  // namespace

TEST(SimRobot, SensorsStayHealthyAfterASensorConfiguration) {
  snk_sim_t *s = snk_sim_create(1, 0);
  uint32_t t = 0;
  run(s, t, 200);  // boot: every chip configured and sampling
  EXPECT_EQ(faulted(run(s, t, 200)), 0);
  // the robot's boot configuration again (what snake run sends first)
  snk_sensor_config_t c = {SNK_CONFIG_TARGET_ALL, 3, 0xC, 2, 2, 2, 2, 0, 2, 0, 1};
  snk_frame_t f;
  ASSERT_EQ(snk_encode_sensor_config(&c, &f), SNK_OK);
  ASSERT_EQ(snk_sim_push(s, f.id, f.len, f.data), 0);
  run(s, t, 100);  // re-initialisation: EX, 1 ms, RT, 2 ms, registers, SB, first conversion
  auto after = run(s, t, 200);
  int samples = 0;
  for (auto &m : after) samples += m.type == SNK_MSG_SENSOR_DATA;
  EXPECT_GT(samples, 0);
  EXPECT_EQ(faulted(after), 0);
  snk_sim_destroy(s);
}
