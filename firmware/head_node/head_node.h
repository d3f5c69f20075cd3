/*
 * Head node logic (B1): its own 4 sensors, aggregation of the 12 sensor frames
 * of all bodies, the PC uplink, valve commands -> PWM with per-link duty clamps,
 * and the safety rules:
 *   - watchdog: no valid VALVE_CMD (CRC ok and sequence advancing) for
 *     `watchdog_ms` (100 ms) -> every chamber vented, WDT flag, re-sync needed;
 *   - CAN bus lost (bus-off, recovering or stopped; firmware/runtime/can_monitor.h
 *     drives the recovery) -> safe state at once, re-sync needed; commands
 *     received while the bus is down are counted but actuate nothing;
 *   - ESTOP engage (any seq) -> safe state latched until an ESTOP release whose
 *     seq advances past the engage's (a stale or replayed release is refused);
 *     with a store attached (snk_head_attach_estop_store: NVS on the ESP32, a
 *     state file in fwsim) the latch survives a reboot: it is written before
 *     a release takes effect (a release that cannot be written is refused),
 *     and a latch read back at boot (or an unreadable store) is released only
 *     by an ESTOP release received after the boot;
 *   - a PWM write that fails -> every chamber vented, safe state;
 *   - with a fail-safe attached (snk_head_attach_failsafe, the ESP32 build
 *     always does), each accepted command first re-arms the independent
 *     one-shot that vents the valves if the loop itself stalls; an expiry is
 *     reported as a watchdog trip. A command that cannot arm it actuates nothing.
 * Sequence rule: the first valid command after boot / a trip / a release only
 * synchronises the counter; each later one must advance it (protocol.h).
 *
 * Uplink: with `forward_sensors` (UDP/WiFi to the PC) each accepted command is
 * answered by one batch: VALVE_STATE, the head STATUS and the latest frame of
 * each of the 12 sensors (STALE flag when not refreshed since the previous
 * batch) plus body STATUS frames received since. On CAN (`uplink` == `bus`) the
 * PC sees the sensor frames on the bus, so only VALVE_STATE and STATUS are sent.
 * Without commands a batch still goes out every `idle_report_ms`.
 */
#ifndef SNAKE_FIRMWARE_HEAD_NODE_H
#define SNAKE_FIRMWARE_HEAD_NODE_H

#include "can_monitor.h"
#include "failsafe.h"
#include "hal.h"
#include "protocol.h"
#include "sensor_node.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SNK_WATCHDOG_MS 100
#define SNK_IDLE_REPORT_MS 100

typedef struct {
  uint16_t duty_clamp[SNK_NUM_LINKS]; /* per-mille, |duty| is limited to this */
  uint32_t watchdog_ms;
  uint32_t idle_report_ms;
  uint32_t sample_period_ms;
  int forward_sensors;
} snk_head_config_t;

void snk_head_default_config(snk_head_config_t *cfg);

typedef struct {
  snk_head_config_t cfg;
  snk_can_monitor_t can;
  snk_failsafe_t *failsafe; /* NULL: no independent vent timer (host simulator) */
  const snk_clock_t *clock;
  const snk_link_t *bus;
  const snk_link_t *uplink;
  const snk_pwm_t *pwm;
  snk_link_t local_link; /* where the local sensor node's frames go */
  snk_sensor_node_t local;
  snk_frame_t latest[SNK_NUM_SENSORS];
  uint8_t have[SNK_NUM_SENSORS];
  uint8_t fresh[SNK_NUM_SENSORS];
  snk_frame_t body_status[SNK_NUM_BODIES];
  uint8_t body_status_fresh[SNK_NUM_BODIES];
  int16_t applied[SNK_NUM_LINKS];
  uint8_t safe;
  uint8_t synced;
  uint8_t last_seq;
  uint8_t wdt_tripped;
  uint8_t estop;
  uint8_t estop_seq; /* seq of the ESTOP engage that latched the stop */
  uint8_t estop_seq_known; /* 0: latched before this boot, any release may end it */
  const snk_store_t *estop_store; /* NULL: the latch is lost at reboot (host tests) */
  uint8_t bus_off_seen;
  uint8_t reply_due;
  uint8_t status_seq;
  uint32_t last_cmd_ms;
  uint32_t last_report_ms;
  /* counters */
  uint32_t cmds_accepted;
  uint32_t seq_rejects;
  uint32_t estop_rejects; /* ESTOP releases refused: not newer than the engage */
  uint32_t bad_frames;
  uint32_t wdt_trips;
  uint32_t bus_off_events;
  uint32_t reports_sent;
  uint32_t pwm_errors;     /* failed set_duty calls */
  uint32_t failsafe_trips; /* expiries of the independent vent timer */
  uint32_t store_errors;   /* failed loads/stores of the ESTOP latch */
} snk_head_node_t;

/* `uplink` may equal `bus` (CAN-only robot). Starts in the safe state. */
void snk_head_init(snk_head_node_t *h, const snk_head_config_t *cfg, const snk_i2c_t *i2c,
                   const snk_clock_t *clock, const snk_link_t *bus, const snk_link_t *uplink,
                   const snk_pwm_t *pwm);

/* Attach the independent vent timer (initialised by the caller on the same PWM). */
void snk_head_attach_failsafe(snk_head_node_t *h, snk_failsafe_t *fs);

/* Attach the non-volatile ESTOP latch and read it: a stored engage (or a read
 * error: fail safe) latches the stop at once. Returns the load's result. */
int snk_head_attach_estop_store(snk_head_node_t *h, const snk_store_t *store);

/* One scheduler pass: bus state, fail-safe expiry, drain links, local
 * sampling, watchdog, reports. Returns the SNK_CAN_EV_* events of the pass.
 * STATUS bad_frames counts rejected frames, stale/replayed commands and
 * frames the CAN driver dropped (receive queue overflow). */
unsigned snk_head_poll(snk_head_node_t *h);

/* Handle one frame from the bus or the uplink (exposed for tests). */
void snk_head_handle(snk_head_node_t *h, const snk_frame_t *f);

#ifdef __cplusplus
}
#endif

#endif /* SNAKE_FIRMWARE_HEAD_NODE_H */
