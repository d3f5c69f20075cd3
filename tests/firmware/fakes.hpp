// Host fakes of the firmware HAL: scripted I2C, manual clock, PWM capture, frame queues.
#pragma once

#include <cstdint>
#include <cstring>
#include <deque>
#include <functional>
#include <string>
#include <vector>

extern "C" {
#include "hal.h"
#include "protocol.h"
}

// I2C whose every transaction is scripted: the expected write bytes and the
// bytes (or a failure) returned. Anything unexpected is recorded as a mismatch.
struct ScriptedI2c {
  struct Step {
    uint8_t addr;
    std::vector<uint8_t> write;
    std::vector<uint8_t> response;  // status byte first
    int rc = 0;
  };
  std::deque<Step> script;
  std::vector<std::string> mismatches;
  int calls = 0;
  snk_i2c_t hal{this, &ScriptedI2c::transfer};

  void expect(uint8_t addr, std::vector<uint8_t> w, std::vector<uint8_t> r, int rc = 0) {
    script.push_back({addr, std::move(w), std::move(r), rc});
  }
  static int transfer(void *ctx, uint8_t addr, const uint8_t *w, size_t wn, uint8_t *r, size_t rn) {
    auto *self = static_cast<ScriptedI2c *>(ctx);
    ++self->calls;
    if (self->script.empty()) {
      self->mismatches.push_back("unexpected transfer cmd=" + std::to_string(wn ? w[0] : -1));
      return -1;
    }
    Step s = self->script.front();
    self->script.pop_front();
    std::vector<uint8_t> got(w, w + wn);
    if (s.addr != addr || s.write != got)
      self->mismatches.push_back("write mismatch at call " + std::to_string(self->calls));
    if (s.rc != 0) return s.rc;
    std::memset(r, 0, rn);
    for (size_t i = 0; i < rn && i < s.response.size(); ++i) r[i] = s.response[i];
    return 0;
  }
};

struct FakeClock {
  uint32_t now = 0;
  uint32_t delayed = 0;
  snk_clock_t hal{this, &FakeClock::now_ms, &FakeClock::delay_ms, nullptr};
  static uint32_t now_ms(void *ctx) { return static_cast<FakeClock *>(ctx)->now; }
  static void delay_ms(void *ctx, uint32_t ms) {
    auto *c = static_cast<FakeClock *>(ctx);
    c->now += ms;
    c->delayed += ms;
  }
};

struct FakePwm {
  uint16_t duty[SNK_PWM_CHANNELS] = {};
  int writes = 0;
  snk_pwm_t hal{this, &FakePwm::set};
  static int set(void *ctx, unsigned ch, uint16_t permille) {
    auto *p = static_cast<FakePwm *>(ctx);
    if (ch >= SNK_PWM_CHANNELS) return -1;
    p->duty[ch] = permille;
    ++p->writes;
    return 0;
  }
  bool all_vented() const {
    for (uint16_t d : duty)
      if (d != 0) return false;
    return true;
  }
};

// A link: frames sent are collected in `sent`; frames in `inbox` are received.
struct FakeLink {
  std::vector<snk_frame_t> sent;
  std::deque<snk_frame_t> inbox;
  snk_bus_state_t bus = SNK_BUS_ACTIVE;
  int recover_calls = 0;
  snk_link_t hal{this, &FakeLink::send, &FakeLink::recv, &FakeLink::state, &FakeLink::recover,
                 nullptr, nullptr};
  static int send(void *ctx, const snk_frame_t *f) {
    static_cast<FakeLink *>(ctx)->sent.push_back(*f);
    return 0;
  }
  static int recv(void *ctx, snk_frame_t *f) {
    auto *l = static_cast<FakeLink *>(ctx);
    if (l->inbox.empty()) return 0;
    *f = l->inbox.front();
    l->inbox.pop_front();
    return 1;
  }
  static snk_bus_state_t state(void *ctx) { return static_cast<FakeLink *>(ctx)->bus; }
  static int recover(void *ctx) {
    ++static_cast<FakeLink *>(ctx)->recover_calls;
    return 0;
  }
};

// CAN controller following the ESP-IDF TWAI driver's state rules (driver/twai.h,
// v5.3-v5.5): recover() is accepted only in BUS_OFF and leads to RECOVERING, which
// ends `recovery_ms` later in STOPPED; start() is accepted only in STOPPED; send
// fails unless running; the receive queue holds `rx_queue_len` frames and
// counts the ones it drops (twai_status_info_t::rx_missed_count).
struct FakeTwai {
  FakeClock *clock;
  snk_bus_state_t st = SNK_BUS_ACTIVE;
  uint32_t recovering_since = 0;
  uint32_t recovery_ms = 3;
  size_t rx_queue_len = 32;
  uint32_t rx_missed = 0;
  int recover_calls = 0, start_calls = 0, rejected_calls = 0, send_fail = 0;
  int fail_start = 0;  // > 0: the next start() calls fail (e.g. a transient driver error)
  std::deque<snk_frame_t> rxq;
  std::vector<snk_frame_t> sent;
  snk_link_t hal{this, &FakeTwai::send, &FakeTwai::recv, &FakeTwai::state, &FakeTwai::recover,
                 &FakeTwai::start, &FakeTwai::lost};
  explicit FakeTwai(FakeClock *c) : clock(c) {}
  bool running() const { return st == SNK_BUS_ACTIVE || st == SNK_BUS_PASSIVE; }
  void deliver(const snk_frame_t &f) {  // a frame arrives from the bus
    if (!running()) return;
    if (rxq.size() >= rx_queue_len) {
      ++rx_missed;
      return;
    }
    rxq.push_back(f);
  }
  void bus_off() {
    st = SNK_BUS_OFF;
    rxq.clear();
  }
  static FakeTwai *self(void *ctx) { return static_cast<FakeTwai *>(ctx); }
  static int send(void *ctx, const snk_frame_t *f) {
    auto *t = self(ctx);
    if (!t->running()) {
      ++t->send_fail;
      return -1;
    }
    t->sent.push_back(*f);
    return 0;
  }
  static int recv(void *ctx, snk_frame_t *f) {
    auto *t = self(ctx);
    if (t->rxq.empty()) return 0;
    *f = t->rxq.front();
    t->rxq.pop_front();
    return 1;
  }
  static snk_bus_state_t state(void *ctx) {
    auto *t = self(ctx);
    if (t->st == SNK_BUS_RECOVERING && t->clock->now - t->recovering_since >= t->recovery_ms)
      t->st = SNK_BUS_STOPPED;
    return t->st;
  }
  static int recover(void *ctx) {
    auto *t = self(ctx);
    ++t->recover_calls;
    if (t->st != SNK_BUS_OFF) {
      ++t->rejected_calls;  // ESP_ERR_INVALID_STATE
      return -1;
    }
    t->st = SNK_BUS_RECOVERING;
    t->recovering_since = t->clock->now;
    return 0;
  }
  static int start(void *ctx) {
    auto *t = self(ctx);
    ++t->start_calls;
    if (t->fail_start > 0) {
      --t->fail_start;
      return -1;
    }
    if (t->st != SNK_BUS_STOPPED) {
      ++t->rejected_calls;
      return -1;
    }
    t->st = SNK_BUS_ACTIVE;
    return 0;
  }
  static uint32_t lost(void *ctx) { return self(ctx)->rx_missed; }
};

// One-shot timer on the fake clock: fire_due() runs the bound callback once when
// the armed deadline has passed (what the esp_timer task does on the chip).
struct FakeOneshot {
  FakeClock *clock;
  bool armed = false;
  uint32_t deadline = 0;
  int arms = 0, fires = 0;
  int fail_arm = 0;  // > 0: the next arm() calls fail
  std::function<void()> on_expire;
  snk_oneshot_t hal{this, &FakeOneshot::arm};
  explicit FakeOneshot(FakeClock *c) : clock(c) {}
  static int arm(void *ctx, uint32_t ms) {
    auto *t = static_cast<FakeOneshot *>(ctx);
    if (t->fail_arm > 0) {
      --t->fail_arm;
      return -1;
    }
    ++t->arms;
    t->armed = true;
    t->deadline = t->clock->now + ms;
    return 0;
  }
  void fire_due() {
    if (armed && (int32_t)(clock->now - deadline) >= 0) {
      armed = false;
      ++fires;
      if (on_expire) on_expire();
    }
  }
};

// Datagram socket: `queued` datagrams are received in order (from sender
// `from[i]` when given, else 0); sent ones collected, with the peer they went
// to; HELLO answers (reply) go to the sender of the datagram just read.
struct FakeDgram {
  std::deque<std::vector<uint8_t>> queued;
  std::deque<int> from;
  std::vector<std::vector<uint8_t>> sent, replied;
  std::vector<int> sent_to, replied_to;
  int kept = 0, recv_calls = 0, last = -1, peer = -1;
  bool have_sender = false;
  snk_dgram_t hal{this, &FakeDgram::recv, &FakeDgram::keep, &FakeDgram::send, &FakeDgram::reply};
  static int recv(void *ctx, uint8_t *buf, size_t cap) {
    auto *d = static_cast<FakeDgram *>(ctx);
    ++d->recv_calls;
    if (d->queued.empty()) return SNK_DGRAM_NONE;
    std::vector<uint8_t> g = d->queued.front();
    d->queued.pop_front();
    d->last = 0;
    if (!d->from.empty()) {
      d->last = d->from.front();
      d->from.pop_front();
    }
    size_t n = g.size() < cap ? g.size() : cap;
    if (n) std::memcpy(buf, g.data(), n);
    return static_cast<int>(n);
  }
  static void keep(void *ctx) {
    auto *d = static_cast<FakeDgram *>(ctx);
    ++d->kept;
    d->have_sender = true;
    d->peer = d->last;
  }
  static int send(void *ctx, const uint8_t *buf, size_t n) {
    auto *d = static_cast<FakeDgram *>(ctx);
    if (!d->have_sender) return -1;
    d->sent.emplace_back(buf, buf + n);
    d->sent_to.push_back(d->peer);
    return 0;
  }
  static int reply(void *ctx, const uint8_t *buf, size_t n) {
    auto *d = static_cast<FakeDgram *>(ctx);
    d->replied.emplace_back(buf, buf + n);
    d->replied_to.push_back(d->last);
    return 0;
  }
  void push_frames(const std::vector<snk_frame_t> &frames) {
    std::vector<uint8_t> buf(SNK_UDP_MAX_LEN);
    int n = snk_udp_pack(frames.data(), frames.size(), buf.data(), buf.size());
    buf.resize(n < 0 ? 0 : static_cast<size_t>(n));
    queued.push_back(buf);
  }
};

// Deterministic "random" source: hands out the queued words (0 = fail when empty).
struct FakeRng {
  std::deque<uint64_t> words;
  snk_rng_t hal{this, &FakeRng::fill};
  static int fill(void *ctx, uint8_t *buf, size_t n) {
    auto *r = static_cast<FakeRng *>(ctx);
    if (r->words.empty() || n != 8) return -1;
    uint64_t w = r->words.front();
    r->words.pop_front();
    for (size_t i = 0; i < 8; ++i) buf[i] = uint8_t(w >> (8 * i));
    return 0;
  }
};

// ESTOP latch store (hal.h snk_store_t) that survives a "reboot" of the head.
struct FakeStore {
  int value = -1;  // -1: never written
  bool fail_load = false, fail_store = false;
  int stores = 0;
  snk_store_t hal{this, &FakeStore::load, &FakeStore::store};
  static int load(void *ctx, uint8_t *v) {
    auto *s = static_cast<FakeStore *>(ctx);
    if (s->fail_load) return -1;
    if (s->value < 0) return SNK_STORE_EMPTY;
    *v = uint8_t(s->value);
    return SNK_OK;
  }
  static int store(void *ctx, uint8_t v) {
    auto *s = static_cast<FakeStore *>(ctx);
    if (s->fail_store) return -1;
    s->value = v;
    ++s->stores;
    return 0;
  }
};

extern "C" {
#include "mlx90393_model.h"
#include "sensor_node.h"
}

// I2C bus with MLX90393 chip models at 0x0C..0x0F (byte-level emulation).
struct ModelI2c {
  mlx_model_t chip[SNK_NODE_MAX_SENSORS];
  snk_i2c_t hal{this, &ModelI2c::transfer};
  ModelI2c() {
    for (auto &c : chip) mlx_model_init(&c);
  }
  static int transfer(void *ctx, uint8_t addr, const uint8_t *w, size_t wn, uint8_t *r, size_t rn) {
    auto *self = static_cast<ModelI2c *>(ctx);
    int k = addr - SNK_MLX_BASE_ADDR;
    if (k < 0 || k >= SNK_NODE_MAX_SENSORS) return -1;
    return mlx_model_transfer(&self->chip[k], w, wn, r, rn);
  }
};
