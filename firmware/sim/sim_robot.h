/*
 * Host build of the whole robot's firmware: the head node (B1) and four sensor
 * nodes (B2..B5) with MLX90393 chip models on their I2C buses, joined by an
 * in-memory broadcast bus, driven by a clock the caller advances. It is the
 * firmware simulator behind snk_fw_sim (UDP) and snake.hw.fwsim (python-can).
 *
 * The simulated field of sensor i is deterministic so tests can check it:
 *   x = 100 - 10 i,  y = -7 i,  z = 1500 + 40 i + duty(link of the body) / 4
 * where the link of body b is L1 for B1/B2, L(b-1) for b >= 3, and duty is the
 * signed per-mille applied by the head (left chamber positive).
 */
#ifndef SNAKE_FIRMWARE_SIM_ROBOT_H
#define SNAKE_FIRMWARE_SIM_ROBOT_H

#include <stdint.h>

#include "hal.h"
#include "protocol.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct snk_sim snk_sim_t;

/* forward_sensors = 1: UDP/WiFi robot (head batches everything to the PC);
 * 0: CAN robot (the PC is on the bus and sees every frame). */
snk_sim_t *snk_sim_create(int forward_sensors, uint32_t now_ms);
void snk_sim_destroy(snk_sim_t *s);
void snk_sim_step(snk_sim_t *s, uint32_t now_ms);
/* host -> robot; returns 0, or -1 when the robot's receive queue is full */
int snk_sim_push(snk_sim_t *s, uint16_t id, uint8_t len, const uint8_t *data);
/* robot -> host; returns 1 with a frame, 0 when empty */
int snk_sim_pop(snk_sim_t *s, uint16_t *id, uint8_t *len, uint8_t *data);
/* PWM duty (per-mille) of the 8 valve channels as last written by the head */
void snk_sim_pwm(const snk_sim_t *s, uint16_t out[8]);
/* head counters: [accepted, seq_rejects, bad_frames, wdt_trips, bus_off_events,
 * reports_sent, safe, synced] */
void snk_sim_head_counters(const snk_sim_t *s, uint32_t out[8]);
/* Attach the head's non-volatile ESTOP latch (hal.h snk_store_t; must outlive
 * the simulator) and read it; returns the load's result. */
int snk_sim_attach_estop_store(snk_sim_t *s, const snk_store_t *store);
/* 1 while the head's emergency stop is latched. */
int snk_sim_head_estop(const snk_sim_t *s);
/* Force the CAN bus state seen by the head (0 active, 2 bus-off). */
void snk_sim_set_bus_state(snk_sim_t *s, int state);
/* Make sensor `k` of body `body` NACK the next `n` transfers. */
void snk_sim_inject_i2c_failures(snk_sim_t *s, int body, int k, uint32_t n);

#ifdef __cplusplus
}
#endif

#endif
