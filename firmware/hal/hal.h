/*
 * Hardware abstraction for the snake firmware. All node logic (sensor_node/,
 * head_node/) talks to hardware only through these function tables, so the same
 * C code runs on the ESP32 (firmware/esp32/ fills the tables with ESP-IDF
 * drivers) and on the host (tests/firmware/fakes, firmware/sim/).
 */
#ifndef SNAKE_FIRMWARE_HAL_H
#define SNAKE_FIRMWARE_HAL_H

#include <stddef.h>
#include <stdint.h>

#include "protocol.h"

#ifdef __cplusplus
extern "C" {
#endif

/* I2C master: write `wn` bytes to 7-bit `addr`, then (repeated start) read `rn`
 * bytes (rn may be 0). Returns 0 on success, negative on NACK/timeout/bus error. */
typedef struct {
  void *ctx;
  int (*transfer)(void *ctx, uint8_t addr, const uint8_t *w, size_t wn, uint8_t *r, size_t rn);
} snk_i2c_t;

/* Monotonic millisecond clock (wraps after 49 days; all comparisons use
 * unsigned differences) and a blocking delay. */
typedef struct {
  void *ctx;
  uint32_t (*now_ms)(void *ctx);
  void (*delay_ms)(void *ctx, uint32_t ms);
} snk_clock_t;

/* PWM outputs: channel 2*i drives the left-chamber valve of link i, 2*i+1 the
 * right one; duty in per-mille (0 = valve closed, chamber vented). */
#define SNK_PWM_CHANNELS (2 * SNK_NUM_LINKS)
typedef struct {
  void *ctx;
  int (*set_duty)(void *ctx, unsigned channel, uint16_t permille);
} snk_pwm_t;

typedef enum { SNK_BUS_ACTIVE = 0, SNK_BUS_PASSIVE = 1, SNK_BUS_OFF = 2 } snk_bus_state_t;

/* A frame link: CAN (TWAI) or the UDP uplink. recv returns 1 when a frame was
 * stored, 0 when none is pending, negative on a driver error. `state` and
 * `recover` may be NULL for links without a bus state (UDP). */
typedef struct {
  void *ctx;
  int (*send)(void *ctx, const snk_frame_t *f);
  int (*recv)(void *ctx, snk_frame_t *f);
  snk_bus_state_t (*state)(void *ctx);
  int (*recover)(void *ctx);
} snk_link_t;

#ifdef __cplusplus
}
#endif

#endif /* SNAKE_FIRMWARE_HAL_H */
