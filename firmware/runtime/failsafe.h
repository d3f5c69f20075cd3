/*
 * Valve fail-safe independent of the control loop. Every fresh accepted valve
 * command re-arms a one-shot timer (snk_oneshot_t) `timeout_ms` ahead; when
 * it fires, its callback snk_failsafe_expire() vents every chamber from the
 * timer's own context, so a control loop stalled in an I2C or Wi-Fi call can
 * no longer hold the valves at their last duty. The control loop's own
 * watchdog (head_node) trips at the same deadline when it is running; this is
 * the backstop when it is not.
 *
 * Concurrency (ESP32): expire() runs in the esp_timer task while the control
 * task may be writing duties; the glue's set_duty serialises LEDC access
 * (ledc.h: set_duty/update_duty are not thread-safe). `fired` is only ever
 * incremented by expire() and read by the control loop.
 */
#ifndef SNAKE_FIRMWARE_FAILSAFE_H
#define SNAKE_FIRMWARE_FAILSAFE_H

#include "hal.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  const snk_pwm_t *pwm;
  const snk_oneshot_t *timer;
  uint32_t timeout_ms;
  volatile uint32_t fired; /* expiries so far (written by the timer context) */
  uint32_t fired_seen;     /* expiries already reported to the control loop */
  uint32_t arm_errors;
  uint32_t vent_errors;    /* set_duty failures while venting */
} snk_failsafe_t;

/* Write duty 0 (vented) to every channel, trying all of them even when one
 * fails; returns the number of channels whose write failed. */
unsigned snk_vent_all(const snk_pwm_t *pwm);

/* Vents every channel (boot state) and leaves the timer disarmed: nothing can
 * be actuated before the first fresh command arms it. Returns the number of
 * failed channel writes (a fault: the caller must not go on as if vented). */
unsigned snk_failsafe_init(snk_failsafe_t *fs, const snk_pwm_t *pwm, const snk_oneshot_t *timer,
                           uint32_t timeout_ms);

/* Re-arm after a fresh command, BEFORE its duties are applied. Returns 0, or
 * negative when the timer could not be armed: the caller must then keep the
 * valves vented (no command may actuate without a running backstop). */
int snk_failsafe_feed(snk_failsafe_t *fs);

/* The timer callback: vent every channel. */
void snk_failsafe_expire(snk_failsafe_t *fs);

/* 1 when the timer fired since the last call (control-loop side). */
int snk_failsafe_take_fired(snk_failsafe_t *fs);

#ifdef __cplusplus
}
#endif

#endif /* SNAKE_FIRMWARE_FAILSAFE_H */
