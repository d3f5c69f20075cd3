// Runtime policies behind the HAL: bus recovery, fail-safe timer, link drains,
// tick-independent delays and valve PWM arithmetic.
#include <gtest/gtest.h>

#include <algorithm>

#include "fakes.hpp"

extern "C" {
#include "can_monitor.h"
#include "delay_plan.h"
#include "failsafe.h"
#include "link_drain.h"
#include "pin_map.h"
#include "udp_link.h"
#include "valve_pwm.h"
}

namespace {

snk_frame_t valve_frame(int16_t d0, uint8_t seq) {
  snk_valve_t v = {{d0, 0, 0, 0}, seq};
  snk_frame_t f;
  snk_encode_valve_cmd(&v, &f);
  return f;
}

void collect(void *ctx, const snk_frame_t *f) {
  static_cast<std::vector<snk_frame_t> *>(ctx)->push_back(*f);
}

}  // namespace

// ---- delays and timeouts ----

// The wait a plan guarantees at least / at most: busy part exact, vTaskDelay(n)
// blocks between n-1 and n tick periods.
static double min_wait_ms(snk_delay_plan_t p, uint32_t hz) {
  return p.busy_us / 1000.0 + (p.ticks ? (p.ticks - 1) * 1000.0 / hz : 0.0);
}
static double max_wait_ms(snk_delay_plan_t p, uint32_t hz) {
  return p.busy_us / 1000.0 + p.ticks * 1000.0 / hz;
}

TEST(DelayPlan, NeverShorterThanAskedAtAnyTickRate) {
  for (uint32_t hz : {100u, 250u, 1000u}) {
    double tick_ms = 1000.0 / hz;
    for (uint32_t ms = 0; ms <= 200; ++ms) {
      snk_delay_plan_t p = snk_delay_plan_ms(ms, hz);
      EXPECT_GE(min_wait_ms(p, hz), ms) << "hz=" << hz << " ms=" << ms;
      // at most two ticks of slack (ceil + the partial first tick)
      EXPECT_LE(max_wait_ms(p, hz), ms + 2 * tick_ms + 1e-9) << "hz=" << hz << " ms=" << ms;
    }
  }
}

TEST(DelayPlan, SubTickWaitsBusyWaitExactly) {
  // The MLX90393 reset wait (1 ms) at the 1 kHz tick of sdkconfig.defaults, and the
  // 5 ms the old glue turned into vTaskDelay(0) at the default 100 Hz tick.
  snk_delay_plan_t p = snk_delay_plan_ms(1, 1000);
  EXPECT_EQ(p.busy_us, 1000u);
  EXPECT_EQ(p.ticks, 0u);
  p = snk_delay_plan_ms(5, 100);
  EXPECT_EQ(p.busy_us, 5000u);
  EXPECT_EQ(p.ticks, 0u);
  p = snk_delay_plan_ms(10, 1000);
  EXPECT_EQ(p.busy_us, 0u);
  EXPECT_EQ(p.ticks, 11u);
}

TEST(DelayPlan, TimeoutsAreAtLeastTwoTicks) {
  EXPECT_EQ(snk_timeout_ticks(0, 1000), 2u);
  EXPECT_EQ(snk_timeout_ticks(5, 100), 2u);  // pdMS_TO_TICKS(5) would be 0 here
  EXPECT_EQ(snk_timeout_ticks(5, 1000), 6u);
  EXPECT_EQ(snk_timeout_ticks(100, 100), 11u);
}

// ---- valve PWM ----

TEST(ValvePwm, ResolutionFitsTheLedcDivider) {
  const uint32_t apb = 80000000;
  for (uint32_t f : {10u, 30u, 50u, 100u, 200u}) {
    int res = snk_pwm_resolution(apb, f);
    ASSERT_GE(res, SNK_PWM_RES_MIN) << f;
    double div = apb / (double(f) * (1u << res));
    EXPECT_GE(div, 1.0) << f;
    EXPECT_LT(div, 1024.0) << f;
  }
  EXPECT_EQ(snk_pwm_resolution(apb, 50), 14);  // divider 97.7
  EXPECT_EQ(snk_pwm_resolution(apb, 5000), 13);  // 14 bits would need a divider < 1
  EXPECT_EQ(snk_pwm_resolution(apb, 1), -1);  // even 8 bits needs a divider > 1023
  EXPECT_EQ(snk_pwm_resolution(apb, 0), -1);
}

TEST(ValvePwm, FullDutyIsFullOn) {
  EXPECT_EQ(snk_pwm_duty_counts(1000, 14), 1u << 14);  // LEDC full-on, not 2^14 - 1
  EXPECT_EQ(snk_pwm_duty_counts(1000, 10), 1024u);
  EXPECT_EQ(snk_pwm_duty_counts(1200, 10), 1024u);  // clamped
  EXPECT_EQ(snk_pwm_duty_counts(500, 14), 8192u);
  EXPECT_EQ(snk_pwm_duty_counts(0, 14), 0u);
  EXPECT_EQ(snk_pwm_duty_counts(1, 14), 16u);  // 16.384 rounded
}

TEST(ValvePwm, PhasesAreStaggeredAndPulsesStayInsideThePeriod) {
  const unsigned res = 14, n = SNK_PWM_CHANNELS;
  const uint32_t full = 1u << res;
  for (uint32_t duty = 0; duty <= full; duty += 37) {
    for (unsigned ch = 0; ch < n; ++ch) {
      uint32_t h = snk_pwm_hpoint(ch, n, duty, res);
      EXPECT_LE(h, full - 1);  // ledc.h: hpoint range [0, 2^res - 1]
      EXPECT_LE(h + duty, full) << "duty " << duty << " ch " << ch;
    }
  }
  // eight valves at 1/8 duty each: no two are on at the same time
  uint32_t d = full / n;
  std::vector<std::pair<uint32_t, uint32_t>> pulses;
  for (unsigned ch = 0; ch < n; ++ch) {
    uint32_t h = snk_pwm_hpoint(ch, n, d, res);
    pulses.emplace_back(h, h + d);
  }
  std::sort(pulses.begin(), pulses.end());
  for (size_t i = 1; i < pulses.size(); ++i) EXPECT_LE(pulses[i - 1].second, pulses[i].first);
  // a long pulse on the last channel starts early rather than wrapping
  EXPECT_EQ(snk_pwm_hpoint(7, n, full / 2, res), full / 2);
  EXPECT_EQ(snk_pwm_hpoint(3, n, full / 4, res), 3 * full / 8);
}

// ---- CAN recovery ----

struct Can : ::testing::Test {
  FakeClock clock;
  FakeTwai twai{&clock};
  snk_can_monitor_t m{};
  void SetUp() override { snk_can_monitor_init(&m, &twai.hal, &clock.hal); }
  unsigned step(uint32_t ms = 1) {
    unsigned ev = 0;
    for (uint32_t i = 0; i < ms; ++i) {
      ev |= snk_can_monitor_poll(&m);
      ++clock.now;
    }
    return ev;
  }
};

TEST_F(Can, BusOffIsRecoveredAndTheStoppedControllerRestarted) {
  EXPECT_EQ(step(5), 0u);
  twai.bus_off();
  EXPECT_EQ(step(1), unsigned(SNK_CAN_EV_WENT_OFF));
  EXPECT_EQ(m.up, 0);
  EXPECT_EQ(twai.recover_calls, 1);
  // recovering (3 ms), then STOPPED: one start, and the bus is back
  unsigned ev = step(10);
  EXPECT_TRUE(ev & SNK_CAN_EV_RECOVERED);
  EXPECT_EQ(twai.st, SNK_BUS_ACTIVE);
  EXPECT_EQ(m.up, 1);
  EXPECT_EQ(twai.start_calls, 1);
  EXPECT_EQ(twai.recover_calls, 1);
  EXPECT_EQ(twai.rejected_calls, 0);  // never called in the wrong state
  EXPECT_EQ(m.off_events, 1u);
  EXPECT_EQ(m.recoveries, 1u);
  EXPECT_EQ(m.off_seen, 1);
  // and it survives a second bus-off
  twai.bus_off();
  step(20);
  EXPECT_EQ(twai.st, SNK_BUS_ACTIVE);
  EXPECT_EQ(m.off_events, 2u);
  EXPECT_EQ(twai.start_calls, 2);
}

TEST_F(Can, AFailedStartIsRetriedAfterTheRetryPeriod) {
  twai.bus_off();
  twai.fail_start = 2;
  step(4);  // off -> recovering -> stopped at 3 ms, first start (fails)
  ASSERT_EQ(twai.st, SNK_BUS_STOPPED);
  EXPECT_EQ(twai.start_calls, 1);
  step(SNK_CAN_RETRY_MS - 1);
  EXPECT_EQ(twai.start_calls, 1);  // no hammering within the retry period
  step(SNK_CAN_RETRY_MS + 1);
  EXPECT_EQ(twai.start_calls, 3);  // second failed, third worked
  EXPECT_EQ(twai.st, SNK_BUS_ACTIVE);
  EXPECT_EQ(m.action_errors, 2u);
}

TEST_F(Can, AControllerStoppedAtBootIsStarted) {
  // e.g. twai_start failed in the glue at boot: the old glue read STOPPED as
  // "passive" and never started it.
  twai.st = SNK_BUS_STOPPED;
  EXPECT_TRUE(step(1) & SNK_CAN_EV_WENT_OFF);
  EXPECT_EQ(twai.start_calls, 1);
  EXPECT_TRUE(step(1) & SNK_CAN_EV_RECOVERED);
}

TEST_F(Can, ErrorPassiveIsReportedOnceAndStaysUp) {
  twai.st = SNK_BUS_PASSIVE;
  EXPECT_EQ(step(1), unsigned(SNK_CAN_EV_PASSIVE));
  EXPECT_EQ(step(5), 0u);
  EXPECT_EQ(m.passive, 1);
  EXPECT_EQ(m.up, 1);
  EXPECT_EQ(twai.recover_calls + twai.start_calls, 0);
  twai.st = SNK_BUS_ACTIVE;
  step(1);
  EXPECT_EQ(m.passive, 0);
  twai.st = SNK_BUS_PASSIVE;
  step(1);
  EXPECT_EQ(m.passive_events, 2u);
}

TEST_F(Can, DroppedFramesAreTotalled) {
  twai.rx_queue_len = 32;
  for (int i = 0; i < 40; ++i) twai.deliver(valve_frame(0, uint8_t(i)));
  step(1);
  EXPECT_EQ(m.rx_lost, 8u);
  twai.rxq.clear();
  for (int i = 0; i < 33; ++i) twai.deliver(valve_frame(0, uint8_t(i)));
  step(1);
  EXPECT_EQ(m.rx_lost, 9u);
}

TEST(CanLinkless, ALinkWithoutBusStateIsAlwaysUp) {
  FakeClock clock;
  FakeLink l;
  l.hal.state = nullptr;
  snk_can_monitor_t m;
  snk_can_monitor_init(&m, &l.hal, &clock.hal);
  EXPECT_EQ(snk_can_monitor_poll(&m), 0u);
  EXPECT_EQ(m.up, 1);
}

// ---- fail-safe timer ----

TEST(Failsafe, VentsOnInitAndOnExpiry) {
  FakeClock clock;
  FakePwm pwm;
  FakeOneshot timer{&clock};
  for (auto &d : pwm.duty) d = 700;  // whatever the pins did before
  snk_failsafe_t fs;
  EXPECT_EQ(snk_failsafe_init(&fs, &pwm.hal, &timer.hal, 100), 0u);
  EXPECT_TRUE(pwm.all_vented());
  EXPECT_FALSE(timer.armed);  // nothing to back up before the first command
  timer.on_expire = [&] { snk_failsafe_expire(&fs); };
  ASSERT_EQ(snk_failsafe_feed(&fs), 0);
  for (auto &d : pwm.duty) d = 500;
  clock.now = 99;
  timer.fire_due();
  EXPECT_EQ(pwm.duty[0], 500);
  EXPECT_EQ(snk_failsafe_take_fired(&fs), 0);
  clock.now = 100;
  timer.fire_due();
  EXPECT_TRUE(pwm.all_vented());
  EXPECT_EQ(snk_failsafe_take_fired(&fs), 1);
  EXPECT_EQ(snk_failsafe_take_fired(&fs), 0);  // reported once
  timer.fail_arm = 1;
  EXPECT_NE(snk_failsafe_feed(&fs), 0);
  EXPECT_EQ(fs.arm_errors, 1u);
}

// ---- UDP link and drains ----

struct Udp : ::testing::Test {
  FakeDgram sock;
  FakeClock clock;
  snk_udp_link_t u{};
  void SetUp() override { snk_udp_link_init(&u, &sock.hal, nullptr, &clock.hal, 100); }
  std::vector<snk_frame_t> pass(unsigned max = SNK_DRAIN_MAX_FRAMES) {
    std::vector<snk_frame_t> got;
    snk_link_drain(&u.link, max, collect, &got, nullptr);
    return got;
  }
};

TEST_F(Udp, MalformedAndEmptyDatagramsNeitherEndThePassNorHideValidOnes) {
  sock.queued.push_back({0x53, 0x4B, 9, 1});  // wrong version
  sock.queued.push_back({});                    // zero-length datagram
  sock.push_frames({valve_frame(100, 1), valve_frame(200, 2)});
  sock.queued.push_back({0x53, 0x4B, SNK_UDP_VERSION, 0});  // header only: no records
  std::vector<uint8_t> cut(SNK_UDP_MAX_LEN);
  snk_frame_t one = valve_frame(300, 3);
  int n = snk_udp_pack(&one, 1, cut.data(), cut.size());
  cut.resize(size_t(n - 2));  // truncated record
  sock.queued.push_back(cut);
  sock.push_frames({valve_frame(400, 4)});
  auto got = pass();
  ASSERT_EQ(got.size(), 3u);  // every valid frame, in one pass
  snk_msg_t m;
  ASSERT_EQ(snk_decode(&got[2], &m), SNK_OK);
  EXPECT_EQ(m.u.valve.duty[0], 400);
  EXPECT_EQ(u.malformed, 2u);
  EXPECT_EQ(u.empty, 2u);
  EXPECT_EQ(u.datagrams, 2u);
  EXPECT_EQ(sock.kept, 2);  // only well-formed datagrams set the reply address
  EXPECT_TRUE(sock.queued.empty());
}

TEST_F(Udp, AnOverlongDatagramIsRejectedNotTruncatedIntoAValidOne) {
  std::vector<snk_frame_t> full(SNK_UDP_MAX_FRAMES, valve_frame(1, 1));
  sock.push_frames(full);
  sock.queued.back().resize(SNK_UDP_MAX_LEN + 10, 0xAA);  // 32 good records, then junk
  sock.push_frames(full);                                // the same without the junk
  auto got = pass();
  EXPECT_EQ(got.size(), size_t(SNK_UDP_MAX_FRAMES));
  EXPECT_EQ(u.malformed, 1u);
}

TEST_F(Udp, AFloodOfJunkDelaysButDoesNotStarveAValidDatagram) {
  for (int i = 0; i < 100; ++i) sock.queued.push_back({0x00});
  sock.push_frames({valve_frame(100, 1)});
  int passes = 0;
  std::vector<snk_frame_t> got;
  while (got.empty() && passes < 50) {
    got = pass();
    ++passes;
  }
  ASSERT_EQ(got.size(), 1u);
  // each pass reads at most SNK_UDP_SKIP_MAX junk datagrams: ceil(101 / 16) passes
  EXPECT_EQ(passes, (100 + SNK_UDP_SKIP_MAX) / SNK_UDP_SKIP_MAX);
}

TEST_F(Udp, SendNeedsAKnownSenderAndBatchesFramesUntilFlush) {
  snk_frame_t f = valve_frame(5, 9);
  EXPECT_EQ(u.link.send(u.link.ctx, &f), 0);  // queued
  EXPECT_NE(u.link.flush(u.link.ctx), 0);      // no reply address yet
  EXPECT_EQ(u.sock_errors, 1u);
  sock.push_frames({valve_frame(1, 1)});
  pass();
  for (int i = 0; i < 18; ++i) EXPECT_EQ(u.link.send(u.link.ctx, &f), 0);
  EXPECT_TRUE(sock.sent.empty());
  EXPECT_EQ(u.link.flush(u.link.ctx), 0);
  ASSERT_EQ(sock.sent.size(), 1u);  // one head report (18 frames), one datagram
  snk_frame_t back[SNK_UDP_MAX_FRAMES];
  ASSERT_EQ(snk_udp_unpack(sock.sent[0].data(), sock.sent[0].size(), back, SNK_UDP_MAX_FRAMES), 18);
  EXPECT_EQ(back[17].id, f.id);
  EXPECT_EQ(std::memcmp(back[17].data, f.data, f.len), 0);
  // a full batch goes out by itself
  for (int i = 0; i < SNK_UDP_MAX_FRAMES; ++i) u.link.send(u.link.ctx, &f);
  EXPECT_EQ(sock.sent.size(), 2u);
  EXPECT_EQ(u.link.flush(u.link.ctx), 0);  // nothing left: no empty datagram
  EXPECT_EQ(sock.sent.size(), 2u);
}

// ---- authenticated UDP link (secoc.h) ----

namespace {
const uint8_t kKey[SNK_AUTH_KEY_LEN] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16,
                                        17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32};
constexpr uint64_t kHostA = 0xA1A1A1A1A1A1A1A1ull, kHostB = 0xB2B2B2B2B2B2B2B2ull;

std::vector<uint8_t> auth_dgram(const uint8_t *key, const snk_auth_hdr_t &h,
                                const std::vector<snk_frame_t> &frames) {
  std::vector<uint8_t> buf(SNK_AUTH_MAX_LEN);
  int n = snk_auth_pack(key, &h, frames.data(), frames.size(), buf.data(), buf.size());
  buf.resize(n < 0 ? 0 : size_t(n));
  return buf;
}

}  // namespace

struct AuthUdp : ::testing::Test {
  FakeDgram sock;
  FakeClock clock;
  FakeRng rng;
  snk_udp_link_t u{};
  static constexpr uint64_t kEpoch = 0x5EED5EED12345678ull;
  void SetUp() override {
    clock.now = 5000;
    snk_udp_link_init(&u, &sock.hal, kKey, &clock.hal, 100);
    rng.words = {kEpoch};
    ASSERT_EQ(snk_udp_link_begin(&u, &rng.hal), 0);
  }
  std::vector<snk_frame_t> pass() {
    std::vector<snk_frame_t> got;
    snk_link_drain(&u.link, SNK_DRAIN_MAX_FRAMES, collect, &got, nullptr);
    return got;
  }
  // the robot's answer to a HELLO: its freshness is what the host echoes
  uint64_t hello(uint64_t session = kHostA, int from = 0) {
    clock.now += SNK_AUTH_HELLO_MIN_MS;  // past the answer rate limit
    snk_auth_hdr_t h = {SNK_SENDER_HOST, SNK_AUTH_FLAG_HELLO, 0, session, 1, 0};
    sock.queued.push_back(auth_dgram(kKey, h, {}));
    sock.from.push_back(from);
    pass();
    return u.tx_freshness;
  }
  snk_auth_hdr_t hdr(uint64_t fresh, uint64_t echo, uint64_t session = kHostA, uint8_t flags = 0,
                     uint64_t epoch = kEpoch) {
    return {SNK_SENDER_HOST, flags, epoch, session, fresh, echo};
  }
  void host(const snk_auth_hdr_t &h, uint8_t seq, int from = 0) {
    sock.queued.push_back(auth_dgram(kKey, h, {valve_frame(10, seq)}));
    sock.from.push_back(from);
  }
  snk_auth_hdr_t robot_reply() {
    snk_frame_t f = valve_frame(7, 7);
    u.link.send(u.link.ctx, &f);
    EXPECT_EQ(u.link.flush(u.link.ctx), 0);
    snk_frame_t back[2];
    snk_auth_hdr_t h{};
    EXPECT_EQ(snk_auth_unpack(kKey, SNK_SENDER_ROBOT, sock.sent.back().data(), sock.sent.back().size(),
                              back, 2, &h), 1);
    return h;
  }
};

TEST_F(AuthUdp, OnlyAuthenticFreshHostDatagramsAreAcceptedAndSetTheReplyAddress) {
  uint64_t echo = hello();
  uint8_t other[SNK_AUTH_KEY_LEN];
  std::memcpy(other, kKey, sizeof(other));
  other[31] ^= 1;
  sock.queued.push_back(auth_dgram(other, hdr(5, echo), {valve_frame(1, 1)}));  // forged
  sock.push_frames({valve_frame(1, 1)});                                       // plain
  snk_auth_hdr_t refl = hdr(6, echo);
  refl.sender = SNK_SENDER_ROBOT;
  sock.queued.push_back(auth_dgram(kKey, refl, {valve_frame(1, 1)}));  // reflected
  EXPECT_TRUE(pass().empty());
  EXPECT_EQ(u.unauthenticated, 3u);
  EXPECT_EQ(sock.kept, 0);  // no reply address learned from any of them
  host(hdr(100, echo), 1);
  ASSERT_EQ(pass().size(), 1u);
  EXPECT_EQ(sock.kept, 1);
  host(hdr(100, echo), 1);  // duplicate
  host(hdr(90, echo), 2);   // reordered, inside the window, not seen: accepted once
  host(hdr(90, echo), 2);
  host(hdr(100 - SNK_AUTH_WINDOW, echo), 3);  // older than the window
  EXPECT_EQ(pass().size(), 1u);
  EXPECT_EQ(u.replayed, 3u);
  EXPECT_EQ(sock.kept, 1);  // the reordered one did not raise the high-water mark
}

TEST_F(AuthUdp, NothingIsAcceptedBeforeTheEpochIsDrawn) {
  snk_udp_link_t fresh_boot;
  snk_udp_link_init(&fresh_boot, &sock.hal, kKey, &clock.hal, 100);
  sock.queued.push_back(auth_dgram(kKey, hdr(1, 1, kHostA, 0, 0), {valve_frame(1, 1)}));
  sock.queued.push_back(auth_dgram(kKey, {SNK_SENDER_HOST, SNK_AUTH_FLAG_HELLO, 0, kHostA, 2, 0}, {}));
  std::vector<snk_frame_t> got;
  snk_link_drain(&fresh_boot.link, SNK_DRAIN_MAX_FRAMES, collect, &got, nullptr);
  EXPECT_TRUE(got.empty());
  EXPECT_EQ(fresh_boot.stale, 2u);
  EXPECT_TRUE(sock.replied.empty());
  // the epoch is never 0: a zero draw is drawn again, a failing source is an error
  FakeRng r;
  r.words = {0, 77};
  ASSERT_EQ(snk_udp_link_begin(&fresh_boot, &r.hal), 0);
  EXPECT_EQ(fresh_boot.epoch, 77u);
  EXPECT_NE(snk_udp_link_begin(&fresh_boot, &r.hal), 0);
}

TEST_F(AuthUdp, AHelloIsAnsweredToItsSenderWithTheEpochAndMovesNothing) {
  snk_auth_hdr_t h = {SNK_SENDER_HOST, SNK_AUTH_FLAG_HELLO, 0, kHostA, 4242, 0};
  sock.queued.push_back(auth_dgram(kKey, h, {}));
  sock.from.push_back(7);
  EXPECT_TRUE(pass().empty());
  ASSERT_EQ(sock.replied.size(), 1u);
  EXPECT_EQ(sock.replied_to[0], 7);
  EXPECT_EQ(sock.kept, 0);  // not the reply address
  snk_frame_t none[1];
  snk_auth_hdr_t r{};
  ASSERT_EQ(snk_auth_unpack(kKey, SNK_SENDER_ROBOT, sock.replied[0].data(), sock.replied[0].size(), none,
                            1, &r), 0);
  EXPECT_EQ(r.flags, SNK_AUTH_FLAG_HELLO);
  EXPECT_EQ(r.epoch, kEpoch);
  EXPECT_EQ(r.session, 0u);  // nobody served yet
  EXPECT_EQ(r.echo, 4242u);
  EXPECT_EQ(r.freshness >> SNK_AUTH_TIME_SHIFT, u.uptime_ms);  // says when it was sent
  // a flood of (replayed) HELLOs gets at most one answer per SNK_AUTH_HELLO_MIN_MS
  for (int i = 0; i < 50; ++i) sock.queued.push_back(auth_dgram(kKey, h, {}));
  for (int i = 0; i < 10; ++i) pass();
  EXPECT_EQ(sock.replied.size(), 1u);
  EXPECT_EQ(u.hellos_limited, 50u);
  clock.now += SNK_AUTH_HELLO_MIN_MS;
  sock.queued.push_back(auth_dgram(kKey, h, {}));
  pass();
  EXPECT_EQ(sock.replied.size(), 2u);
  // a HELLO with records or without a session id is malformed
  h.session = 0;
  sock.queued.push_back(auth_dgram(kKey, h, {}));
  pass();
  EXPECT_EQ(u.malformed, 1u);
}

TEST_F(AuthUdp, HeldBackCommandsExpireAfterTheAgeLimit) {
  uint64_t echo = hello();
  clock.now += 100;  // exactly the limit: still accepted
  host(hdr(1, echo), 1);
  EXPECT_EQ(pass().size(), 1u);
  clock.now += 1;  // one ms more: expired
  host(hdr(2, echo), 2);
  EXPECT_TRUE(pass().empty());
  EXPECT_EQ(u.stale, 1u);
  EXPECT_EQ(robot_reply().flags, SNK_AUTH_FLAG_STALE);  // the host is told
  EXPECT_EQ(robot_reply().flags, 0);                    // once per refusal burst
  // a host whose commands all expire may get no report at all: a HELLO answer says it too,
  // even when reports to no reply address went nowhere in between
  host(hdr(6, echo), 6);
  pass();
  sock.have_sender = false;
  snk_frame_t f = valve_frame(1, 1);
  u.link.send(u.link.ctx, &f);
  EXPECT_NE(u.link.flush(u.link.ctx), 0);
  hello();
  snk_frame_t none[1];
  snk_auth_hdr_t r{};
  ASSERT_EQ(snk_auth_unpack(kKey, SNK_SENDER_ROBOT, sock.replied.back().data(),
                            sock.replied.back().size(), none, 1, &r), 0);
  EXPECT_EQ(r.flags, SNK_AUTH_FLAG_HELLO | SNK_AUTH_FLAG_STALE);
  EXPECT_EQ(u.stale, 2u);
  // an echo of a freshness the robot never sent, or of 0, is refused too
  host(hdr(3, u.tx_freshness + 1), 3);
  host(hdr(4, 0), 4);
  EXPECT_TRUE(pass().empty());
  EXPECT_EQ(u.stale, 4u);
  // a current echo works again
  host(hdr(5, u.tx_freshness), 5);
  EXPECT_EQ(pass().size(), 1u);
}

TEST_F(AuthUdp, AnotherEpochIsRefusedEvenWithAFreshEcho) {
  uint64_t echo = hello();
  host(hdr(1, echo, kHostA, 0, kEpoch ^ 1), 1);  // a previous boot's datagram
  EXPECT_TRUE(pass().empty());
  EXPECT_EQ(u.stale, 1u);
  EXPECT_EQ(u.datagrams, 0u);
}

TEST_F(AuthUdp, TheReplyAddressMovesOnlyOnADatagramThatRaisesTheHighWaterMark) {
  uint64_t echo = hello();
  host(hdr(10, echo), 1, /*from=*/1);
  host(hdr(8, echo), 2, /*from=*/2);  // delayed, new to the window, from elsewhere
  EXPECT_EQ(pass().size(), 2u);
  EXPECT_EQ(sock.peer, 1);
  EXPECT_EQ(robot_reply().echo, 10u);
  EXPECT_EQ(sock.sent_to.back(), 1);
  host(hdr(11, echo), 3, /*from=*/2);  // the host moved: the newest one says so
  EXPECT_EQ(pass().size(), 1u);
  EXPECT_EQ(sock.peer, 2);
  EXPECT_EQ(u.addr_moves, 2u);
}

TEST_F(AuthUdp, ASecondHostSessionIsRefusedUnlessItTakesOverOrTheFirstIsGone) {
  uint64_t echo = hello();
  host(hdr(1, echo, kHostA), 1, 1);
  EXPECT_EQ(pass().size(), 1u);
  // B asks: the answer names the session being served
  hello(kHostB, 2);
  snk_frame_t none[1];
  snk_auth_hdr_t r{};
  ASSERT_EQ(snk_auth_unpack(kKey, SNK_SENDER_ROBOT, sock.replied.back().data(),
                            sock.replied.back().size(), none, 1, &r), 0);
  EXPECT_EQ(r.session, kHostA);
  host(hdr(500, echo, kHostB), 2, 2);  // B without TAKEOVER: refused, A keeps the robot
  EXPECT_TRUE(pass().empty());
  EXPECT_EQ(u.busy, 1u);
  EXPECT_EQ(robot_reply().flags, SNK_AUTH_FLAG_BUSY);
  EXPECT_EQ(sock.peer, 1);
  host(hdr(2, echo, kHostA), 3, 1);
  EXPECT_EQ(pass().size(), 1u);
  // B takes over explicitly: served from now on, A is refused
  host(hdr(501, echo, kHostB, SNK_AUTH_FLAG_TAKEOVER), 4, 2);
  EXPECT_EQ(pass().size(), 1u);
  EXPECT_EQ(u.takeovers, 1u);
  EXPECT_EQ(sock.peer, 2);
  EXPECT_EQ(robot_reply().session, kHostB);
  host(hdr(3, u.tx_freshness, kHostA), 5, 1);
  EXPECT_TRUE(pass().empty());
  EXPECT_EQ(u.busy, 2u);
  // B goes silent for longer than SNK_AUTH_SESSION_IDLE_MS: A may come back
  clock.now += SNK_AUTH_SESSION_IDLE_MS + 1;
  uint64_t echo2 = hello(kHostA, 1);
  host(hdr(4, echo2, kHostA), 6, 1);
  EXPECT_EQ(pass().size(), 1u);
  EXPECT_EQ(u.takeovers, 2u);
}

TEST_F(AuthUdp, RepliesCarryTheEpochTheSessionAndATimeCodedFreshness) {
  uint64_t echo = hello();
  host(hdr(1234, echo), 1);
  pass();
  snk_auth_hdr_t a = robot_reply();
  snk_auth_hdr_t b = robot_reply();  // same ms: one more
  EXPECT_EQ(a.epoch, kEpoch);
  EXPECT_EQ(a.session, kHostA);
  EXPECT_EQ(a.echo, 1234u);
  EXPECT_EQ(b.freshness, a.freshness + 1);
  clock.now += 3;
  EXPECT_EQ(robot_reply().freshness >> SNK_AUTH_TIME_SHIFT, (a.freshness >> SNK_AUTH_TIME_SHIFT) + 3);
  // the 32-bit HAL clock wraps; robot time does not
  clock.now = 0xFFFFFFF0u;
  uint64_t before = robot_reply().freshness;
  clock.now = 0x10u;
  EXPECT_GT(robot_reply().freshness, before);
}

TEST_F(AuthUdp, EverySingleBitFlipIsRejected) {
  uint64_t echo = hello();
  auto good = auth_dgram(kKey, hdr(7, echo), {valve_frame(300, 3), valve_frame(-5, 4)});
  for (size_t bit = 0; bit < good.size() * 8; ++bit) {
    auto bad = good;
    bad[bit / 8] ^= uint8_t(1u << (bit % 8));
    sock.queued.push_back(bad);
  }
  int got = 0;
  for (int k = 0; k < 100 && !sock.queued.empty(); ++k) got += int(pass().size());
  EXPECT_EQ(got, 0);
  EXPECT_EQ(u.unauthenticated + u.malformed, good.size() * 8);
  EXPECT_EQ(sock.kept, 0);
}

TEST(Replay, WindowAcceptsEachValueOnceAndNothingBelowIt) {
  snk_replay_t w;
  snk_replay_init(&w, 0);
  EXPECT_EQ(snk_replay_check(&w, 0), SNK_ERR_REPLAY);
  for (uint64_t v : {5u, 3u, 200u, 199u, 137u}) {
    ASSERT_EQ(snk_replay_check(&w, v), SNK_OK) << v;
    snk_replay_accept(&w, v);
    EXPECT_EQ(snk_replay_check(&w, v), SNK_ERR_REPLAY) << v;
  }
  EXPECT_EQ(snk_replay_check(&w, 136), SNK_ERR_REPLAY);  // 200 - 64: outside
  EXPECT_EQ(snk_replay_check(&w, 138), SNK_OK);
  snk_replay_init(&w, 1000);  // a floor (persisted across reboots) is itself seen
  EXPECT_EQ(snk_replay_check(&w, 1000), SNK_ERR_REPLAY);
  EXPECT_EQ(snk_replay_check(&w, 1001), SNK_OK);
}

TEST(LinkDrain, BoundedPerPassAndResumedOnTheNext) {
  FakeLink l;
  for (int i = 0; i < 300; ++i) l.inbox.push_back(valve_frame(0, uint8_t(i)));
  std::vector<snk_frame_t> got;
  int rc = 0;
  EXPECT_EQ(snk_link_drain(&l.hal, SNK_DRAIN_MAX_FRAMES, collect, &got, &rc), 256u);
  EXPECT_EQ(rc, 1);
  EXPECT_EQ(snk_link_drain(&l.hal, SNK_DRAIN_MAX_FRAMES, collect, &got, &rc), 44u);
  EXPECT_EQ(rc, 0);
  EXPECT_EQ(got.size(), 300u);
  EXPECT_EQ(got.back().data[6], uint8_t(299));  // in order
}

// ---- pin map and the committed ESP-IDF configuration ----

#include <fstream>
#include <map>
#include <regex>
#include <sstream>

namespace {

std::string slurp(const char *path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// `config NAME` ... `default VALUE` pairs of a Kconfig file
std::map<std::string, std::string> kconfig_defaults(const std::string &text) {
  std::map<std::string, std::string> out;
  std::regex re(R"(config\s+(\w+)[^]*?default\s+(\S+))");
  for (std::sregex_iterator it(text.begin(), text.end(), re), end; it != end; ++it)
    out[(*it)[1]] = (*it)[2];
  return out;
}

}  // namespace

TEST(PinMap, TheDefaultKconfigPinsAreClean) {
  auto d = kconfig_defaults(slurp(SNK_KCONFIG_FILE));
  const char *valves[SNK_PWM_CHANNELS] = {"L1_LEFT", "L1_RIGHT", "L2_LEFT", "L2_RIGHT",
                                          "L3_LEFT", "L3_RIGHT", "L4_LEFT", "L4_RIGHT"};
  snk_pin_map_t m;
  for (int i = 0; i < SNK_PWM_CHANNELS; ++i) {
    std::string key = std::string("SNAKE_PIN_VALVE_") + valves[i];
    ASSERT_TRUE(d.count(key)) << key;
    m.valve[i] = std::stoi(d[key]);
  }
  m.can_tx = std::stoi(d.at("SNAKE_PIN_CAN_TX"));
  m.can_rx = std::stoi(d.at("SNAKE_PIN_CAN_RX"));
  m.i2c_sda = std::stoi(d.at("SNAKE_PIN_I2C_SDA"));
  m.i2c_scl = std::stoi(d.at("SNAKE_PIN_I2C_SCL"));
  char why[96];
  EXPECT_EQ(snk_pin_map_check(&m, why, sizeof(why)), 0) << why;
  // and the old map is rejected for the reasons of issue 23
  snk_pin_map_t old = m;
  int old_valves[SNK_PWM_CHANNELS] = {25, 26, 27, 14, 12, 13, 32, 33};
  for (int i = 0; i < SNK_PWM_CHANNELS; ++i) old.valve[i] = old_valves[i];
  EXPECT_NE(snk_pin_map_check(&old, why, sizeof(why)), 0);
  EXPECT_STREQ(why, "valve 3: GPIO14 is driven during boot");
  old.valve[3] = 4;
  EXPECT_NE(snk_pin_map_check(&old, why, sizeof(why)), 0);
  EXPECT_STREQ(why, "valve 4: GPIO12 is a strapping pin");
  m.can_tx = 5;
  EXPECT_NE(snk_pin_map_check(&m, why, sizeof(why)), 0);
  EXPECT_STREQ(why, "CAN TX: GPIO5 is a strapping pin");
}

TEST(PinMap, RulesPerPin) {
  for (int g : {0, 2, 5, 12, 15, 1, 3, 14, 13, 6, 11, 16, 17, 20, 24, 28, 34, 39, 40, -1})
    EXPECT_FALSE(snk_pin_quiet_output(g)) << g;
  for (int g : {4, 18, 19, 21, 22, 23, 25, 26, 27, 32, 33}) EXPECT_TRUE(snk_pin_quiet_output(g)) << g;
  EXPECT_TRUE(snk_pin_input(34));
  EXPECT_FALSE(snk_pin_input(12));
  snk_pin_map_t m = {{4, 18, 19, 25, 26, 27, 32, 33}, 23, 34, 21, 22};
  char why[96];
  EXPECT_EQ(snk_pin_map_check(&m, why, sizeof(why)), 0);
  m.i2c_scl = 33;
  EXPECT_NE(snk_pin_map_check(&m, why, sizeof(why)), 0);
  EXPECT_STREQ(why, "I2C SCL: GPIO33 is also valve 7");
  m.i2c_scl = 22;
  m.can_tx = 35;
  EXPECT_NE(snk_pin_map_check(&m, why, sizeof(why)), 0);
  EXPECT_STREQ(why, "CAN TX: GPIO35 is input-only");
}

TEST(Sdkconfig, DefaultsPinTheTickTheWatchdogAndTheCores) {
  std::string s = slurp(SNK_SDKCONFIG_DEFAULTS);
  for (const char *line :
       {"CONFIG_FREERTOS_HZ=1000", "CONFIG_ESP_TASK_WDT_EN=y", "CONFIG_ESP_TASK_WDT_INIT=y",
        "CONFIG_ESP_TASK_WDT_PANIC=y", "CONFIG_ESP_TASK_WDT_CHECK_IDLE_TASK_CPU1=y",
        "CONFIG_LWIP_TCPIP_TASK_AFFINITY_CPU0=y", "CONFIG_ESP_TIMER_TASK_AFFINITY_CPU0=y",
        "CONFIG_ESP_WIFI_TASK_PINNED_TO_CORE_0=y", "CONFIG_ESP_MAIN_TASK_AFFINITY_CPU0=y"})
    EXPECT_NE(s.find(std::string("\n") + line + "\n"), std::string::npos) << line;
  auto d = kconfig_defaults(slurp(SNK_KCONFIG_FILE));
  int hz = std::stoi(d.at("SNAKE_VALVE_PWM_HZ"));
  EXPECT_GE(hz, 10);  // tens of Hz: solenoid valves with ms responses
  EXPECT_LE(hz, 100);
  EXPECT_GE(snk_pwm_resolution(80000000, uint32_t(hz)), 12);  // >= 4096 duty steps
  EXPECT_EQ(std::stoi(d.at("SNAKE_VALVE_TIMEOUT_MS")), 100);  // = SNK_WATCHDOG_MS
  EXPECT_EQ(std::stoi(d.at("SNAKE_CONTROL_PERIOD_MS")), 1);
}
