/*
 * Body node B2..B5: the sensor node (firmware/sensor_node) on the CAN bus,
 * with the bus supervision the head has too (firmware/runtime/can_monitor.h):
 * every pass reads the controller state, recovers from bus-off (recover, then
 * start the STOPPED controller), and only hands frames to a running bus.
 * The node's STATUS heartbeat carries SNK_STATUS_BUS_OFF once the bus was
 * lost since boot, so the PC and the head learn that this body dropped out.
 * Error-passive episodes are counted in `can.passive_events` and returned by
 * snk_body_poll for the glue to log (the STATUS frame has no bit for it).
 */
#ifndef SNAKE_FIRMWARE_BODY_NODE_H
#define SNAKE_FIRMWARE_BODY_NODE_H

#include "can_monitor.h"
#include "hal.h"
#include "sensor_node.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  snk_sensor_node_t node;
  snk_can_monitor_t can;
  const snk_link_t *bus;
  snk_link_t out;           /* what the sensor node sends through: adds the bus flags */
  uint32_t frames_handled;
  uint32_t held_while_down; /* frames not sent because the bus was not running */
} snk_body_node_t;

/* Returns the number of sensors that initialised (snk_sensor_node_init). */
int snk_body_init(snk_body_node_t *b, uint8_t body, const snk_i2c_t *i2c, const snk_clock_t *clock,
                  const snk_link_t *bus, uint32_t period_ms);

/* One pass: bus state and recovery, drain the bus, sample. Returns the
 * SNK_CAN_EV_* events of this pass. */
unsigned snk_body_poll(snk_body_node_t *b);

#ifdef __cplusplus
}
#endif

#endif /* SNAKE_FIRMWARE_BODY_NODE_H */
