// Head node: command acceptance, duty clamps, watchdog timing, bus-off, e-stop, aggregation.
#include <gtest/gtest.h>

#include "fakes.hpp"

extern "C" {
#include "head_node.h"
#include "udp_link.h"
}

namespace {

struct Head : ::testing::Test {
  ModelI2c i2c;
  FakeClock clock;
  FakeLink bus, uplink;
  FakePwm pwm;
  snk_head_node_t h{};
  snk_head_config_t cfg{};
  uint8_t seq = 0;

  void SetUp() override {
    snk_head_default_config(&cfg);
    cfg.duty_clamp[2] = 600;
    snk_head_init(&h, &cfg, &i2c.hal, &clock.hal, &bus.hal, &uplink.hal, &pwm.hal);
  }
  void send_cmd(int16_t a, int16_t b, int16_t c, int16_t d, uint8_t s) {
    snk_valve_t v = {{a, b, c, d}, s};
    snk_frame_t f;
    snk_encode_valve_cmd(&v, &f);
    uplink.inbox.push_back(f);
  }
  void cmd(int16_t a, int16_t b, int16_t c, int16_t d) { send_cmd(a, b, c, d, seq++); }
  void run_ms(uint32_t ms) {
    for (uint32_t t = 0; t < ms; ++t) {
      snk_head_poll(&h);
      ++clock.now;
    }
  }
  std::vector<snk_msg_t> sent_of(snk_msg_type_t type) const {
    std::vector<snk_msg_t> v;
    for (auto &f : uplink.sent) {
      snk_msg_t m;
      if (snk_decode(&f, &m) == SNK_OK && m.type == type) v.push_back(m);
    }
    return v;
  }
};

}  // namespace

TEST_F(Head, StartsVentedAndNeedsASyncCommandFirst) {
  run_ms(5);
  EXPECT_TRUE(pwm.all_vented());
  EXPECT_EQ(h.safe, 1);
  cmd(500, 0, 0, 0);  // first command only synchronises the sequence counter
  run_ms(1);
  EXPECT_TRUE(pwm.all_vented());
  EXPECT_EQ(h.synced, 1);
  cmd(500, -400, 900, 0);
  run_ms(1);
  EXPECT_EQ(h.safe, 0);
  EXPECT_EQ(pwm.duty[0], 500);  // L1 left
  EXPECT_EQ(pwm.duty[1], 0);
  EXPECT_EQ(pwm.duty[2], 0);    // L2 left
  EXPECT_EQ(pwm.duty[3], 400);  // L2 right
  EXPECT_EQ(pwm.duty[4], 600);  // L3 clamped from 900 to its 600 limit
  EXPECT_EQ(h.applied[2], 600);
  auto vs = sent_of(SNK_MSG_VALVE_STATE);
  ASSERT_FALSE(vs.empty());
  EXPECT_EQ(vs.back().u.valve.duty[2], 600);
  EXPECT_EQ(vs.back().u.valve.seq, 1);  // echo of the command it answers
}

TEST_F(Head, WatchdogVentsExactlyAfterOneHundredMilliseconds) {
  cmd(0, 0, 0, 0);
  run_ms(1);
  // 30 Hz commands keep it alive for 1 s
  for (int i = 0; i < 30; ++i) {
    cmd(300, 300, 300, 300);
    run_ms(33);
    ASSERT_EQ(h.safe, 0) << "tripped while commands were flowing, i=" << i;
  }
  EXPECT_EQ(h.wdt_trips, 0u);
  // host stops at t_last (last accepted command); trip when now - t_last > 100 ms
  uint32_t t_last = h.last_cmd_ms;
  while (!h.safe && clock.now < t_last + 500) run_ms(1);
  EXPECT_EQ(clock.now - 1 - t_last, SNK_WATCHDOG_MS + 1u);  // the poll at t_last + 101 ms tripped
  EXPECT_TRUE(pwm.all_vented());
  EXPECT_EQ(h.wdt_trips, 1u);
  auto st = sent_of(SNK_MSG_STATUS);
  ASSERT_FALSE(st.empty());
  EXPECT_TRUE(st.back().u.status.flags & SNK_STATUS_WDT_TRIPPED);
  EXPECT_TRUE(st.back().u.status.flags & SNK_STATUS_SAFE);
  // resuming needs a re-sync then an advancing command
  cmd(200, 0, 0, 0);
  run_ms(1);
  EXPECT_TRUE(pwm.all_vented());
  cmd(200, 0, 0, 0);
  run_ms(1);
  EXPECT_EQ(pwm.duty[0], 200);
  EXPECT_EQ(h.wdt_tripped, 0);
}

TEST_F(Head, FramesThatFailCrcOrDoNotAdvanceDoNotFeedTheWatchdog) {
  cmd(0, 0, 0, 0);
  cmd(100, 0, 0, 0);
  run_ms(1);
  ASSERT_EQ(h.safe, 0);
  uint8_t repeated = (uint8_t)(seq - 1);
  for (int i = 0; i < 20; ++i) {
    send_cmd(100, 0, 0, 0, repeated);  // replay: same seq
    snk_valve_t v = {{100, 0, 0, 0}, seq};
    snk_frame_t f;
    snk_encode_valve_cmd(&v, &f);
    f.data[3] ^= 0x10;  // corrupted
    uplink.inbox.push_back(f);
    run_ms(10);
  }
  EXPECT_EQ(h.safe, 1);
  EXPECT_EQ(h.wdt_trips, 1u);
  // 20 replays, but the first one after the trip (at ~100 ms) only re-synchronises
  // the counter (and actuates nothing), so 19 are counted as sequence rejects.
  EXPECT_EQ(h.seq_rejects, 19u);
  EXPECT_EQ(h.bad_frames, 20u);
}

TEST_F(Head, BusOffGoesSafeAtOnceAndRequestsRecovery) {
  cmd(0, 0, 0, 0);
  cmd(700, 700, 0, 0);
  run_ms(1);
  ASSERT_EQ(pwm.duty[0], 700);
  bus.bus = SNK_BUS_OFF;
  run_ms(1);
  EXPECT_TRUE(pwm.all_vented());
  EXPECT_EQ(h.bus_off_seen, 1);
  EXPECT_GE(bus.recover_calls, 1);
  bus.bus = SNK_BUS_ACTIVE;
  cmd(700, 0, 0, 0);  // re-sync
  cmd(700, 0, 0, 0);
  run_ms(1);
  EXPECT_EQ(pwm.duty[0], 700);
  auto st = sent_of(SNK_MSG_STATUS);
  EXPECT_TRUE(st.back().u.status.flags & SNK_STATUS_BUS_OFF);
}

TEST_F(Head, EstopLatchesUntilReleased) {
  cmd(0, 0, 0, 0);
  cmd(400, 0, 0, 0);
  run_ms(1);
  snk_estop_t e = {1, 0};
  snk_frame_t f;
  snk_encode_estop(&e, &f);
  uplink.inbox.push_back(f);
  run_ms(1);
  EXPECT_TRUE(pwm.all_vented());
  for (int i = 0; i < 5; ++i) {
    cmd(400, 0, 0, 0);
    run_ms(20);
    EXPECT_TRUE(pwm.all_vented());
  }
  e = {0, 1};
  snk_encode_estop(&e, &f);
  uplink.inbox.push_back(f);
  cmd(400, 0, 0, 0);
  cmd(400, 0, 0, 0);
  run_ms(1);
  EXPECT_EQ(pwm.duty[0], 400);
}

namespace {
void push_estop(FakeLink &l, uint8_t engage, uint8_t seq) {
  snk_estop_t e = {engage, seq};
  snk_frame_t f;
  snk_encode_estop(&e, &f);
  l.inbox.push_back(f);
}
}  // namespace

TEST_F(Head, EstopReleaseMustBeNewerThanTheEngage) {
  cmd(0, 0, 0, 0);
  cmd(400, 0, 0, 0);
  run_ms(1);
  ASSERT_EQ(pwm.duty[0], 400);
  push_estop(uplink, 0, 9);  // a release while not latched: nothing to do
  push_estop(uplink, 1, 10);  // engage with seq 10
  run_ms(1);
  ASSERT_TRUE(pwm.all_vented());
  // reordered: a release sent before the engage (seq 9) arrives after it
  push_estop(uplink, 0, 9);
  // duplicate: the engage's own seq
  push_estop(uplink, 0, 10);
  // replayed from an older cycle, 100 back (mod 256 "behind")
  push_estop(uplink, 0, (uint8_t)(10 - 100));
  cmd(400, 0, 0, 0);
  cmd(400, 0, 0, 0);
  run_ms(20);
  EXPECT_TRUE(pwm.all_vented());
  EXPECT_EQ(h.estop, 1);
  EXPECT_EQ(h.estop_rejects, 3u);
  // a repeated engage re-latches with its own (newer) seq: a release must pass that one
  push_estop(uplink, 1, 12);
  push_estop(uplink, 0, 11);
  run_ms(1);
  EXPECT_EQ(h.estop, 1);
  push_estop(uplink, 0, 13);  // fresh release
  cmd(400, 0, 0, 0);  // re-sync
  cmd(500, 0, 0, 0);
  run_ms(1);
  EXPECT_EQ(h.estop, 0);
  EXPECT_EQ(pwm.duty[0], 500);
  // bad frames include the refused releases (STATUS b2..3)
  auto st = sent_of(SNK_MSG_STATUS);
  EXPECT_GE(st.back().u.status.bad_frames, 4u);
}

TEST_F(Head, TheEstopLatchSurvivesARebootUntilAReleaseAfterIt) {
  FakeStore nv;
  EXPECT_EQ(snk_head_attach_estop_store(&h, &nv.hal), SNK_STORE_EMPTY);
  EXPECT_EQ(h.estop, 0);
  push_estop(uplink, 1, 40);
  push_estop(uplink, 1, 41);  // engaged again: no second flash write
  run_ms(1);
  EXPECT_EQ(nv.value, 1);
  EXPECT_EQ(nv.stores, 1);
  // reboot: a new head, the same store
  snk_head_init(&h, &cfg, &i2c.hal, &clock.hal, &bus.hal, &uplink.hal, &pwm.hal);
  EXPECT_EQ(h.estop, 0);
  EXPECT_EQ(snk_head_attach_estop_store(&h, &nv.hal), SNK_OK);
  EXPECT_EQ(h.estop, 1);
  cmd(0, 0, 0, 0);
  cmd(700, 0, 0, 0);
  run_ms(1);
  EXPECT_TRUE(pwm.all_vented());
  auto st = sent_of(SNK_MSG_STATUS);
  ASSERT_FALSE(st.empty());
  EXPECT_TRUE(st.back().u.status.flags & SNK_STATUS_ESTOP);
  // the engage's seq is gone with the reboot: the first release after it ends the latch
  push_estop(uplink, 0, 3);
  cmd(0, 0, 0, 0);
  cmd(700, 0, 0, 0);
  run_ms(1);
  EXPECT_EQ(h.estop, 0);
  EXPECT_EQ(nv.value, 0);
  EXPECT_EQ(pwm.duty[0], 700);
}

TEST_F(Head, AnUnreadableOrUnwritableLatchKeepsTheStop) {
  FakeStore nv;
  nv.fail_load = true;
  EXPECT_NE(snk_head_attach_estop_store(&h, &nv.hal), SNK_OK);
  EXPECT_EQ(h.estop, 1);  // unknown: fail safe
  EXPECT_EQ(h.store_errors, 1u);
  nv.fail_store = true;
  push_estop(uplink, 0, 1);  // would come back at the next boot: refused now too
  run_ms(1);
  EXPECT_EQ(h.estop, 1);
  nv.fail_store = false;
  push_estop(uplink, 0, 2);
  run_ms(1);
  EXPECT_EQ(h.estop, 0);
  EXPECT_EQ(nv.value, 0);
}

TEST_F(Head, ForwardsAllTwelveSensorsWithStaleFlags) {
  // body nodes' frames arrive on the bus; the head's own 4 come from I2C
  for (uint8_t i : {2, 3, 4, 5, 8, 9, 10, 11}) {
    snk_sensor_data_t s = {i, (int16_t)(i * 10), 0, (int16_t)-i, 1, 0};
    snk_frame_t f;
    snk_encode_sensor_data(&s, &f);
    bus.inbox.push_back(f);
  }
  i2c.chip[0].field[0] = 42;
  cmd(0, 0, 0, 0);
  run_ms(1);
  auto batch = sent_of(SNK_MSG_SENSOR_DATA);
  ASSERT_EQ(batch.size(), 12u);
  bool seen[12] = {};
  for (auto &m : batch) {
    seen[m.u.sensor.sensor] = true;
    EXPECT_EQ(m.u.sensor.flags & SNK_SENSOR_FLAG_STALE, 0);
    if (m.u.sensor.sensor == 0) EXPECT_EQ(m.u.sensor.x, 42);
    if (m.u.sensor.sensor == 9) EXPECT_EQ(m.u.sensor.x, 90);
  }
  for (bool s : seen) EXPECT_TRUE(s);
  uplink.sent.clear();
  cmd(0, 0, 0, 0);
  run_ms(1);  // no new body frames, no new local sample (20 ms period)
  batch = sent_of(SNK_MSG_SENSOR_DATA);
  ASSERT_EQ(batch.size(), 12u);
  for (auto &m : batch) EXPECT_TRUE(m.u.sensor.flags & SNK_SENSOR_FLAG_STALE);
  EXPECT_EQ(h.bad_frames, 0u);
}

TEST_F(Head, ReportsPeriodicallyWithoutCommands) {
  run_ms(1000);
  auto st = sent_of(SNK_MSG_STATUS);
  // one report per SNK_IDLE_REPORT_MS: 10 in 1 s (first at t = 100 ms ... 1000 excluded)
  EXPECT_GE(st.size(), 9u);
  EXPECT_LE(st.size(), 10u);
  for (auto &m : st) EXPECT_TRUE(m.u.status.flags & SNK_STATUS_SAFE);
}

// ---- the head on a TWAI-like bus, with the fail-safe timer and the UDP link ----

namespace {

struct FailingPwm {
  FakePwm inner;
  unsigned bad_channel = 3;
  bool failing = false;
  snk_pwm_t hal{this, &FailingPwm::set};
  static int set(void *ctx, unsigned ch, uint16_t permille) {
    auto *p = static_cast<FailingPwm *>(ctx);
    if (p->failing && ch == p->bad_channel) return -1;
    return FakePwm::set(&p->inner, ch, permille);
  }
};

struct HeadRig : ::testing::Test {
  ModelI2c i2c;
  FakeClock clock;
  FakeTwai twai{&clock};
  FakeDgram sock;
  snk_udp_link_t udp{};
  FakeOneshot timer{&clock};
  FailingPwm pwm;
  snk_failsafe_t fs{};
  snk_head_node_t h{};
  uint8_t seq = 0;
  uint64_t fresh = 1000;
  uint8_t key[SNK_AUTH_KEY_LEN] = {0xA5, 1, 2, 3};  // the rest zero: any fixed key will do
  FakeRng rng;
  static constexpr uint64_t kEpoch = 0xE90C, kSession = 0x5E55;

  void SetUp() override {
    snk_head_config_t cfg;
    snk_head_default_config(&cfg);
    snk_udp_link_init(&udp, &sock.hal, key, &clock.hal, cfg.watchdog_ms);  // as on the ESP32
    rng.words = {kEpoch};
    ASSERT_EQ(snk_udp_link_begin(&udp, &rng.hal), 0);
    for (auto &d : pwm.inner.duty) d = 999;  // garbage before boot
    ASSERT_EQ(snk_failsafe_init(&fs, &pwm.hal, &timer.hal, cfg.watchdog_ms), 0u);
    EXPECT_TRUE(pwm.inner.all_vented());  // vented on boot, before anything else
    timer.on_expire = [this] { snk_failsafe_expire(&fs); };
    snk_head_init(&h, &cfg, &i2c.hal, &clock.hal, &twai.hal, &udp.link, &pwm.hal);
    snk_head_attach_failsafe(&h, &fs);
    // the host's HELLO: its answer gives the robot freshness the commands echo
    snk_auth_hdr_t hello = {SNK_SENDER_HOST, SNK_AUTH_FLAG_HELLO, 0, kSession, ++fresh, 0};
    std::vector<uint8_t> buf(SNK_AUTH_MAX_LEN);
    buf.resize(size_t(snk_auth_pack(key, &hello, nullptr, 0, buf.data(), buf.size())));
    sock.queued.push_back(buf);
    snk_head_poll(&h);
    ASSERT_EQ(sock.replied.size(), 1u);
  }
  snk_auth_hdr_t hdr() { return {SNK_SENDER_HOST, 0, kEpoch, kSession, ++fresh, udp.tx_freshness}; }
  snk_frame_t valve(int16_t d0, uint8_t s) {
    snk_valve_t v = {{d0, d0, d0, d0}, s};
    snk_frame_t f;
    snk_encode_valve_cmd(&v, &f);
    return f;
  }
  void cmd(int16_t d0) {
    snk_frame_t f = valve(d0, seq++);
    std::vector<uint8_t> buf(SNK_AUTH_MAX_LEN);
    snk_auth_hdr_t hh = hdr();
    int n = snk_auth_pack(key, &hh, &f, 1, buf.data(), buf.size());
    buf.resize(size_t(n));
    sock.queued.push_back(buf);
  }
  // one millisecond: the control pass, then the timer task gets to run
  void run_ms(uint32_t ms) {
    for (uint32_t t = 0; t < ms; ++t) {
      snk_head_poll(&h);
      ++clock.now;
      timer.fire_due();
    }
  }
  void stall_ms(uint32_t ms) {  // the control task is stuck: only the timer runs
    for (uint32_t t = 0; t < ms; ++t) {
      ++clock.now;
      timer.fire_due();
    }
  }
  std::vector<snk_msg_t> status_sent() const {
    std::vector<snk_msg_t> v;
    for (auto &g : sock.sent) {
      snk_frame_t fr[SNK_UDP_MAX_FRAMES];
      snk_auth_hdr_t rh{};
      int n = snk_auth_unpack(key, SNK_SENDER_ROBOT, g.data(), g.size(), fr, SNK_UDP_MAX_FRAMES, &rh);
      for (int i = 0; i < n; ++i) {
        snk_msg_t m;
        if (snk_decode(&fr[i], &m) == SNK_OK && m.type == SNK_MSG_STATUS) v.push_back(m);
      }
    }
    return v;
  }
};

}  // namespace

TEST_F(HeadRig, AStalledLoopIsVentedByTheIndependentTimer) {
  cmd(0);
  run_ms(1);
  for (int i = 0; i < 10; ++i) {
    cmd(800);
    run_ms(33);
  }
  ASSERT_EQ(pwm.inner.duty[0], 800);
  uint32_t t_last = h.last_cmd_ms;
  // the loop blocks (an I2C or Wi-Fi call that does not return); commands pile up unread
  uint32_t stalled_at = clock.now;
  cmd(800);
  while (!pwm.inner.all_vented() && clock.now < stalled_at + 500) stall_ms(1);
  EXPECT_TRUE(pwm.inner.all_vented());
  EXPECT_EQ(clock.now - t_last, SNK_WATCHDOG_MS);  // the timer was armed by the last command
  EXPECT_EQ(timer.fires, 1);
  EXPECT_EQ(h.safe, 0);  // the loop has not run: only the timer acted
  // when the loop comes back it reports the trip and needs a re-sync
  run_ms(1);
  EXPECT_EQ(h.safe, 1);
  EXPECT_EQ(h.wdt_tripped, 1);
  EXPECT_EQ(h.failsafe_trips, 1u);
  EXPECT_EQ(h.wdt_trips, 1u);
  EXPECT_TRUE(pwm.inner.all_vented());  // the queued command only re-synchronised
  auto st = status_sent();
  ASSERT_FALSE(st.empty());
  EXPECT_TRUE(st.back().u.status.flags & SNK_STATUS_WDT_TRIPPED);
  cmd(300);
  run_ms(1);
  EXPECT_EQ(pwm.inner.duty[0], 300);
}

TEST_F(HeadRig, ACommandThatCannotArmTheTimerActuatesNothing) {
  cmd(0);
  run_ms(1);
  timer.fail_arm = 1;
  cmd(500);
  run_ms(1);
  EXPECT_TRUE(pwm.inner.all_vented());
  EXPECT_EQ(h.safe, 1);
  EXPECT_EQ(fs.arm_errors, 1u);
  cmd(500);
  run_ms(1);
  EXPECT_EQ(pwm.inner.duty[0], 500);
}

TEST_F(HeadRig, AFailedValveWriteVentsEveryChamber) {
  cmd(0);
  cmd(600);
  run_ms(1);
  ASSERT_EQ(pwm.inner.duty[2], 600);
  pwm.failing = true;  // L2's right valve driver stops answering
  cmd(-600);
  run_ms(1);
  EXPECT_EQ(h.safe, 1);
  for (unsigned ch = 0; ch < SNK_PWM_CHANNELS; ++ch)
    if (ch != pwm.bad_channel) EXPECT_EQ(pwm.inner.duty[ch], 0) << ch;
  EXPECT_GT(h.pwm_errors, 0u);
}

TEST_F(HeadRig, BusOffVentsRecoversTheControllerAndResumes) {
  cmd(0);
  cmd(700);
  run_ms(1);
  ASSERT_EQ(pwm.inner.duty[0], 700);
  twai.bus_off();
  run_ms(1);
  EXPECT_TRUE(pwm.inner.all_vented());
  EXPECT_EQ(h.bus_off_events, 1u);
  // commands during the outage actuate nothing
  cmd(700);
  cmd(700);
  run_ms(2);
  EXPECT_TRUE(pwm.inner.all_vented());
  run_ms(10);  // recovery (3 ms) then start()
  EXPECT_EQ(twai.st, SNK_BUS_ACTIVE);
  EXPECT_EQ(twai.recover_calls, 1);
  EXPECT_EQ(twai.start_calls, 1);
  cmd(650);
  run_ms(1);
  EXPECT_EQ(pwm.inner.duty[0], 650);
  EXPECT_EQ(h.bus_off_events, 1u);  // one event per outage, not one per pass
  auto st = status_sent();
  EXPECT_TRUE(st.back().u.status.flags & SNK_STATUS_BUS_OFF);
}

TEST_F(HeadRig, AFullBusAtTheLoopPeriodLosesNothingAndAnOverflowIsReported) {
  // 500 kbit/s carries at most ~4 classic 8-byte frames per ms; at the 1 ms loop
  // period the 32-frame queue never fills
  cmd(0);  // the PC says hello: the head now knows where to report
  snk_sensor_data_t s = {5, 1, 2, 3, 0, 0};
  for (int ms = 0; ms < 200; ++ms) {
    for (int k = 0; k < 4; ++k) {
      snk_frame_t f;
      s.seq = uint8_t((s.seq + 1) % SNK_SENSOR_SEQ_MOD);
      snk_encode_sensor_data(&s, &f);
      twai.deliver(f);
    }
    run_ms(1);
  }
  EXPECT_EQ(twai.rx_missed, 0u);
  EXPECT_EQ(h.can.rx_lost, 0u);
  // a 40-frame burst while the loop is away overflows the queue: counted and reported
  for (int k = 0; k < 40; ++k) {
    snk_frame_t f;
    snk_encode_sensor_data(&s, &f);
    twai.deliver(f);
  }
  EXPECT_EQ(twai.rx_missed, 8u);
  run_ms(1);
  EXPECT_EQ(h.can.rx_lost, 8u);
  sock.sent.clear();
  run_ms(SNK_IDLE_REPORT_MS);
  auto st = status_sent();
  ASSERT_FALSE(st.empty());
  EXPECT_EQ(st.back().u.status.bad_frames, 8u);
}

TEST_F(HeadRig, JunkDatagramsDoNotStarveCommandsInTheSamePass) {
  cmd(0);
  run_ms(1);
  sock.queued.push_back({});                    // empty
  sock.queued.push_back({0x53, 0x4B, 1, 200});  // count beyond the limit
  sock.queued.push_back({0x01, 0x02});          // too short for a header
  cmd(450);
  sock.queued.push_back({});
  run_ms(1);  // one pass
  EXPECT_EQ(pwm.inner.duty[0], 450);
  EXPECT_EQ(udp.empty, 2u);
  EXPECT_EQ(udp.malformed, 2u);
  EXPECT_TRUE(sock.queued.empty());
}

TEST_F(HeadRig, ForgedAndReplayedCommandDatagramsNeverDrive) {
  cmd(0);
  cmd(100);
  run_ms(1);
  ASSERT_EQ(pwm.inner.duty[0], 100);
  std::vector<uint8_t> captured = sock.queued.empty() ? std::vector<uint8_t>{} : sock.queued.back();
  cmd(200);  // the one an attacker records
  captured = sock.queued.back();
  run_ms(1);
  // 200 more commands: the recorded one's 8-bit seq now looks "advancing" again
  for (int i = 0; i < 200; ++i) {
    cmd(300);
    run_ms(1);
  }
  ASSERT_EQ(pwm.inner.duty[0], 300);
  uint32_t accepted = h.cmds_accepted;
  sock.queued.push_back(captured);  // replay
  // forged: right layout, wrong key
  uint8_t wrong[SNK_AUTH_KEY_LEN] = {0x5A};
  snk_frame_t f = valve(900, seq);
  std::vector<uint8_t> buf(SNK_AUTH_MAX_LEN);
  snk_auth_hdr_t forged = hdr();
  buf.resize(size_t(snk_auth_pack(wrong, &forged, &f, 1, buf.data(), buf.size())));
  sock.queued.push_back(buf);
  // plain (unauthenticated) datagram
  sock.push_frames({valve(900, seq)});
  run_ms(1);
  EXPECT_EQ(pwm.inner.duty[0], 300);
  EXPECT_EQ(h.cmds_accepted, accepted);
  EXPECT_EQ(udp.stale, 1u);  // recorded 200 ms ago: its echo expired
  EXPECT_EQ(udp.unauthenticated, 2u);
  // replayed at once (its echo still current): the window refuses it
  cmd(310);
  captured = sock.queued.back();
  run_ms(1);
  sock.queued.push_back(captured);
  run_ms(1);
  EXPECT_EQ(pwm.inner.duty[0], 310);
  EXPECT_EQ(udp.replayed, 1u);
}
