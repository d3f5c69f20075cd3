/*
 * Sensor node logic (one per rigid body B1..B5): samples its MLX90393 sensors
 * over I2C at a fixed period (>= 30 Hz, default 20 ms = 50 Hz) and sends one
 * SENSOR_DATA frame per sensor, plus a STATUS heartbeat every
 * SNK_NODE_STATUS_EVERY samples, carrying the fingerprint of the node's active
 * MLX90393 configuration. Boots with sensor_config.h; applies SENSOR_CONFIG
 * frames addressed to it (rejecting forbidden settings and ones too slow for
 * the sample period). B1 (head) carries 4 sensors
 * (left1, left2, right1, right2), B2..B5 two (left, right).
 */
#ifndef SNAKE_FIRMWARE_SENSOR_NODE_H
#define SNAKE_FIRMWARE_SENSOR_NODE_H

#include "hal.h"
#include "mlx90393_driver.h"
#include "protocol.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SNK_NODE_MAX_SENSORS 4
#define SNK_NODE_DEFAULT_PERIOD_MS 20 /* 50 Hz: faster than the 30 Hz PC loop */
#define SNK_NODE_STATUS_EVERY 25      /* one heartbeat per 0.5 s at 50 Hz */
#define SNK_MLX_BASE_ADDR 0x0C        /* MLX90393xLW-ABA-011, A1 = A0 = 0 (+A0 +2*A1);
                                         other parts: docs/tactile.md "Supported parts" */

typedef struct {
  uint8_t body;      /* 1..5 */
  uint8_t n_sensors; /* 4 on B1, 2 elsewhere */
  uint8_t sensor_index[SNK_NODE_MAX_SENSORS]; /* protocol index of each local sensor */
  mlx_dev_t dev[SNK_NODE_MAX_SENSORS];
  uint8_t sensor_seq[SNK_NODE_MAX_SENSORS];
  uint8_t sensor_fault; /* bitmask of sensors that failed on the last sample */
  mlx_config_t cfg;
  const snk_i2c_t *i2c;
  const snk_clock_t *clock;
  const snk_link_t *out;
  uint32_t period_ms;
  uint32_t next_sample_ms;
  uint32_t samples;
  uint8_t status_seq;
  uint8_t config_rejected;
  uint16_t bad_frames;
  uint16_t send_errors;
} snk_sensor_node_t;

/* Protocol sensor index of local sensor `k` of body `body` (see protocol.h). */
int snk_sensor_index_of(uint8_t body, uint8_t k);

/* Set up the node and initialise its sensors (failures are counted and retried
 * on the next sample). Returns the number of sensors that initialised. */
int snk_sensor_node_init(snk_sensor_node_t *node, uint8_t body, const snk_i2c_t *i2c,
                         const snk_clock_t *clock, const snk_link_t *out, uint32_t period_ms);

/* Handle one received frame (SENSOR_CONFIG for this body or all); other valid
 * frames are ignored, invalid ones counted in bad_frames. */
void snk_sensor_node_handle(snk_sensor_node_t *node, const snk_frame_t *f);

/* Sample when the period has elapsed; returns 1 when a sample was taken. */
int snk_sensor_node_poll(snk_sensor_node_t *node);

/* Fingerprint of the node's active configuration (sent in STATUS b1). */
uint8_t snk_sensor_node_config_fingerprint(const snk_sensor_node_t *node);

/* Sum of the I2C/status error counters of all local sensors. */
uint32_t snk_sensor_node_errors(const snk_sensor_node_t *node);

#ifdef __cplusplus
}
#endif

#endif /* SNAKE_FIRMWARE_SENSOR_NODE_H */
