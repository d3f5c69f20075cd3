#include "delay_plan.h"

static uint32_t ceil_ticks(uint32_t ms, uint32_t tick_hz) {
  uint64_t num = (uint64_t)ms * tick_hz;
  return (uint32_t)((num + 999u) / 1000u);
}

snk_delay_plan_t snk_delay_plan_ms(uint32_t ms, uint32_t tick_hz) {
  snk_delay_plan_t p = {0, 0};
  if (ms == 0 || tick_hz == 0) return p;
  /* shorter than 2 tick periods: a blocking delay could return after < ms */
  if ((uint64_t)ms * tick_hz < 2000u) {
    p.busy_us = ms * 1000u;
    return p;
  }
  p.ticks = ceil_ticks(ms, tick_hz) + 1u;
  return p;
}

uint32_t snk_timeout_ticks(uint32_t ms, uint32_t tick_hz) {
  uint32_t t = ceil_ticks(ms, tick_hz) + 1u;
  return t < 2u ? 2u : t;
}
