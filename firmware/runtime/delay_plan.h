/*
 * Delays and timeouts that mean the same whatever the RTOS tick. A FreeRTOS
 * vTaskDelay(n) returns after n-1..n tick periods (it counts tick interrupts,
 * the first may come at once), and pdMS_TO_TICKS truncates: at the default
 * 100 Hz tick, pdMS_TO_TICKS(5) is 0. So:
 *   - waits shorter than 2 ticks busy-wait for exactly that time (esp_rom_delay_us);
 *   - longer waits block for ceil(ms / tick) + 1 ticks, never less than `ms`;
 *   - queue/semaphore timeouts are at least 2 ticks, so a timeout never
 *     expires before one whole tick period has passed.
 */
#ifndef SNAKE_FIRMWARE_DELAY_PLAN_H
#define SNAKE_FIRMWARE_DELAY_PLAN_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  uint32_t busy_us; /* busy-wait this long (sub-tick part) */
  uint32_t ticks;   /* then block for this many ticks */
} snk_delay_plan_t;

/* How to wait at least `ms` milliseconds with a `tick_hz` tick (tick_hz 1..1000). */
snk_delay_plan_t snk_delay_plan_ms(uint32_t ms, uint32_t tick_hz);

/* Ticks for a blocking-call timeout of at least `ms` milliseconds (>= 2). */
uint32_t snk_timeout_ticks(uint32_t ms, uint32_t tick_hz);

#ifdef __cplusplus
}
#endif

#endif /* SNAKE_FIRMWARE_DELAY_PLAN_H */
