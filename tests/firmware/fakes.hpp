// Host fakes of the firmware HAL: scripted I2C, manual clock, PWM capture, frame queues.
#pragma once

#include <cstdint>
#include <cstring>
#include <deque>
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
  snk_clock_t hal{this, &FakeClock::now_ms, &FakeClock::delay_ms};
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
  snk_link_t hal{this, &FakeLink::send, &FakeLink::recv, &FakeLink::state, &FakeLink::recover};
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
