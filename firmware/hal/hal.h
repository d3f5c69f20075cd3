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
 * unsigned differences) and blocking delays. delay_ms waits AT LEAST `ms`
 * milliseconds whatever the RTOS tick (firmware/runtime/delay_plan.h is the
 * rule the ESP32 glue follows); delay_us is a busy wait for sub-millisecond
 * waits and may be NULL on hosts that need no settling time. */
typedef struct {
  void *ctx;
  uint32_t (*now_ms)(void *ctx);
  void (*delay_ms)(void *ctx, uint32_t ms);
  void (*delay_us)(void *ctx, uint32_t us);
} snk_clock_t;

/* PWM outputs: channel 2*i drives the left-chamber valve of link i, 2*i+1 the
 * right one; duty in per-mille (0 = valve closed, chamber vented). */
#define SNK_PWM_CHANNELS (2 * SNK_NUM_LINKS)
typedef struct {
  void *ctx;
  int (*set_duty)(void *ctx, unsigned channel, uint16_t permille);
} snk_pwm_t;

/* Controller state of a CAN link, as the driver reports it:
 *   ACTIVE      running, both error counters < 128 (ISO 11898-1 error active)
 *   PASSIVE     running, an error counter >= 128 (error passive: still sends,
 *               but a sign the bus is failing)
 *   OFF         bus-off (TEC > 255): takes no part in the bus until `recover`
 *   RECOVERING  recovery under way (128 x 11 recessive bits seen by the driver)
 *   STOPPED     not started, or recovered: the driver needs `start` again
 *               (ESP-IDF's TWAI driver ends every recovery in this state). */
typedef enum {
  SNK_BUS_ACTIVE = 0,
  SNK_BUS_PASSIVE = 1,
  SNK_BUS_OFF = 2,
  SNK_BUS_RECOVERING = 3,
  SNK_BUS_STOPPED = 4
} snk_bus_state_t;

/* A frame link: CAN (TWAI) or the UDP uplink. recv returns 1 when a frame was
 * stored, 0 when none is pending, negative on a driver error. `state`,
 * `recover`, `start` and `rx_lost` may be NULL for links without a bus (UDP);
 * `flush` is NULL for links that send each frame at once (CAN).
 * recover starts bus-off recovery, start (re)starts a STOPPED controller; both
 * return 0 or negative. rx_lost is the driver's running count of received
 * frames it dropped (receive queue full or hardware FIFO overrun). */
typedef struct {
  void *ctx;
  int (*send)(void *ctx, const snk_frame_t *f);
  int (*recv)(void *ctx, snk_frame_t *f);
  snk_bus_state_t (*state)(void *ctx);
  int (*recover)(void *ctx);
  int (*start)(void *ctx);
  uint32_t (*rx_lost)(void *ctx);
  int (*flush)(void *ctx); /* send what send() queued (batched UDP); NULL: sends at once */
} snk_link_t;

/* Raw datagram socket (the UDP uplink). recv stores one queued datagram and
 * returns its length (0 = an empty datagram), SNK_DGRAM_NONE when nothing is
 * queued, or another negative value on a socket error; `cap` bytes at most
 * (longer datagrams are truncated: the unpacker rejects them by length).
 * keep_sender makes the sender of the datagram just read the reply address
 * (called only for authentic ones that advance the session); send transmits
 * to that address and returns 0 or negative (also when no sender is known
 * yet); reply transmits to the sender of the datagram just read without
 * keeping it (the answer to a session HELLO), 0 or negative. */
#define SNK_DGRAM_NONE (-1)
typedef struct {
  void *ctx;
  int (*recv)(void *ctx, uint8_t *buf, size_t cap);
  void (*keep_sender)(void *ctx);
  int (*send)(void *ctx, const uint8_t *buf, size_t n);
  int (*reply)(void *ctx, const uint8_t *buf, size_t n);
} snk_dgram_t;

/* A random source for the robot's session epoch (the ESP32's hardware RNG with
 * the radio on; the OS's in fwsim): fill `n` bytes, 0 or negative. */
typedef struct {
  void *ctx;
  int (*fill)(void *ctx, uint8_t *buf, size_t n);
} snk_rng_t;

/* One byte that survives a reboot (NVS on the ESP32, a state file in fwsim).
 * load: SNK_OK with *value, SNK_STORE_EMPTY when never written, another
 * negative value on a read error; store: write it durably (committed), 0 or
 * negative. */
#define SNK_STORE_EMPTY (-20)
typedef struct {
  void *ctx;
  int (*load)(void *ctx, uint8_t *value);
  int (*store)(void *ctx, uint8_t value);
} snk_store_t;

/* One-shot timer, independent of the control loop (on the ESP32 an esp_timer
 * whose callback runs in the esp_timer task): arm (re)starts it to fire once
 * after `ms`, replacing any pending expiry; returns 0 or negative. What it
 * calls is bound when the glue creates it (firmware/runtime/failsafe.h). */
typedef struct {
  void *ctx;
  int (*arm)(void *ctx, uint32_t ms);
} snk_oneshot_t;

#ifdef __cplusplus
}
#endif

#endif /* SNAKE_FIRMWARE_HAL_H */
