// Body node (B2..B5): sampling over CAN, bus-off recovery, bus flags in STATUS.
#include <gtest/gtest.h>

#include "fakes.hpp"

extern "C" {
#include "body_node.h"
}

namespace {

struct Body : ::testing::Test {
  ModelI2c i2c;
  FakeClock clock;
  FakeTwai twai{&clock};
  snk_body_node_t b{};

  void SetUp() override {
    ASSERT_EQ(snk_body_init(&b, 3, &i2c.hal, &clock.hal, &twai.hal, SNK_NODE_DEFAULT_PERIOD_MS), 2);
  }
  // runs for ms of clock time: a poll may itself advance the clock (the sensor driver waits
  // for a conversion after a (re)configure), so passes are not counted
  unsigned run_ms(uint32_t ms) {
    unsigned ev = 0;
    const auto end = clock.now + ms;
    while (clock.now < end) {
      ev |= snk_body_poll(&b);
      ++clock.now;
    }
    return ev;
  }
  size_t count(snk_msg_type_t type, std::vector<snk_msg_t> *out = nullptr) const {
    size_t n = 0;
    for (auto &f : twai.sent) {
      snk_msg_t m;
      if (snk_decode(&f, &m) == SNK_OK && m.type == type) {
        ++n;
        if (out) out->push_back(m);
      }
    }
    return n;
  }
};

}  // namespace

TEST_F(Body, SamplesAtItsPeriodOnARunningBus) {
  run_ms(100);
  // 20 ms period over 100 ms: 5 samples of 2 sensors
  EXPECT_EQ(count(SNK_MSG_SENSOR_DATA), 10u);
  std::vector<snk_msg_t> st;
  EXPECT_EQ(count(SNK_MSG_STATUS, &st), 1u);
  EXPECT_EQ(st[0].u.status.body, 3);
  EXPECT_FALSE(st[0].u.status.flags & SNK_STATUS_BUS_OFF);
}

TEST_F(Body, RecoversFromBusOffAndSaysSoInItsStatus) {
  run_ms(40);
  size_t before = count(SNK_MSG_SENSOR_DATA);
  twai.bus_off();
  unsigned ev = run_ms(2);
  EXPECT_TRUE(ev & SNK_CAN_EV_WENT_OFF);
  EXPECT_EQ(twai.recover_calls, 1);
  ev = run_ms(20);
  EXPECT_TRUE(ev & SNK_CAN_EV_RECOVERED);
  EXPECT_EQ(twai.start_calls, 1);  // the step the old glue never reached
  EXPECT_EQ(twai.rejected_calls, 0);
  EXPECT_EQ(twai.st, SNK_BUS_ACTIVE);
  // the node kept sampling through the outage and sends again afterwards
  run_ms(600);
  EXPECT_GT(count(SNK_MSG_SENSOR_DATA), before + 50);
  EXPECT_EQ(twai.send_fail, 0);  // nothing was handed to the stopped driver
  EXPECT_GT(b.held_while_down, 0u);
  std::vector<snk_msg_t> st;
  count(SNK_MSG_STATUS, &st);
  ASSERT_GE(st.size(), 2u);
  EXPECT_TRUE(st.back().u.status.flags & SNK_STATUS_BUS_OFF);  // latched since the outage
  EXPECT_EQ(st.back().u.status.body, 3);
}

TEST_F(Body, AppliesSensorConfigReceivedOverTheBus) {
  snk_sensor_config_t c = {3, 5, 0xC, 0, 0, 0, 1, 0, 2, 0, 1};  // gain 5 instead of the default 7
  snk_frame_t f;
  ASSERT_EQ(snk_encode_sensor_config(&c, &f), SNK_OK);
  twai.deliver(f);
  run_ms(1);
  EXPECT_EQ(b.frames_handled, 1u);
  EXPECT_EQ(b.node.cfg.gain_sel, 5);
}

TEST_F(Body, ErrorPassiveIsReportedButTheNodeKeepsSending) {
  run_ms(20);
  size_t before = twai.sent.size();
  twai.st = SNK_BUS_PASSIVE;
  EXPECT_TRUE(run_ms(1) & SNK_CAN_EV_PASSIVE);
  run_ms(40);
  EXPECT_GT(twai.sent.size(), before);
  EXPECT_EQ(b.can.passive_events, 1u);
  // and says so in its heartbeat from then on (latched, as bus-off)
  twai.st = SNK_BUS_ACTIVE;
  run_ms(600);
  std::vector<snk_msg_t> st;
  count(SNK_MSG_STATUS, &st);
  ASSERT_FALSE(st.empty());
  EXPECT_TRUE(st.back().u.status.flags & SNK_STATUS_BUS_PASSIVE);
  EXPECT_FALSE(st.back().u.status.flags & SNK_STATUS_BUS_OFF);
}
