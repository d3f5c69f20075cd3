/*
 * CAN bus supervision shared by the head and the body nodes: reads the
 * controller state once per pass and drives the recovery sequence
 *
 *     OFF --recover()--> RECOVERING --(driver)--> STOPPED --start()--> ACTIVE
 *
 * (the ESP-IDF TWAI driver leaves a recovered controller STOPPED; without the
 * start() the node stays off the bus until reboot). A failed recover()/start()
 * is retried every `retry_ms`. Error-passive is reported while it lasts, and
 * the driver's lost-frame counter is turned into a running total.
 */
#ifndef SNAKE_FIRMWARE_CAN_MONITOR_H
#define SNAKE_FIRMWARE_CAN_MONITOR_H

#include "hal.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SNK_CAN_RETRY_MS 20 /* a recovery takes >= 128 x 11 bits = 2.8 ms at 500 kbit/s */

/* events returned by snk_can_monitor_poll (bit mask) */
#define SNK_CAN_EV_WENT_OFF 0x01   /* the bus was lost on this pass (off, recovering or stopped) */
#define SNK_CAN_EV_RECOVERED 0x02  /* back to running after a loss */
#define SNK_CAN_EV_PASSIVE 0x04    /* entered error-passive on this pass */

typedef struct {
  const snk_link_t *link;
  const snk_clock_t *clock;
  uint32_t retry_ms;
  snk_bus_state_t state;  /* as read on the last pass */
  uint8_t up;             /* running (ACTIVE or PASSIVE) on the last pass */
  uint8_t off_seen;       /* latched: the bus was lost at least once since boot */
  uint8_t passive_seen;   /* latched: error-passive at least once since boot (STATUS flag) */
  uint8_t passive;        /* error-passive on the last pass */
  uint8_t action_pending; /* a recover()/start() is due (first try or retry) */
  uint32_t last_action_ms;
  uint32_t last_rx_lost;
  /* counters */
  uint32_t off_events;
  uint32_t recoveries;
  uint32_t passive_events;
  uint32_t action_errors; /* recover()/start() calls that failed */
  uint32_t rx_lost;       /* frames the driver dropped since init */
} snk_can_monitor_t;

/* The link must stay valid; `state` NULL means a link without a bus (always up). */
void snk_can_monitor_init(snk_can_monitor_t *m, const snk_link_t *link, const snk_clock_t *clock);

/* One pass: read the state, start/retry recovery, return SNK_CAN_EV_* events. */
unsigned snk_can_monitor_poll(snk_can_monitor_t *m);

#ifdef __cplusplus
}
#endif

#endif /* SNAKE_FIRMWARE_CAN_MONITOR_H */
