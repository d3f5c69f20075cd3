#include "valve_pwm.h"

int snk_pwm_resolution(uint32_t src_clk_hz, uint32_t freq_hz) {
  if (freq_hz == 0) return -1;
  for (int res = SNK_PWM_RES_MAX; res >= SNK_PWM_RES_MIN; --res) {
    uint64_t steps = (uint64_t)freq_hz << res;
    /* integer part of the divider: at least 1, at most 1023 (10 bits) */
    uint64_t div = src_clk_hz / steps;
    if (div >= 1 && div <= 1023) return res;
  }
  return -1;
}

uint32_t snk_pwm_duty_counts(uint16_t permille, unsigned res_bits) {
  uint32_t full = 1u << res_bits;
  if (permille >= 1000) return full;
  /* round to nearest so 500 is exactly half */
  return (uint32_t)(((uint64_t)permille * full + 500u) / 1000u);
}

uint32_t snk_pwm_hpoint(unsigned channel, unsigned n_channels, uint32_t duty, unsigned res_bits) {
  uint32_t full = 1u << res_bits;
  if (n_channels == 0 || duty >= full) return 0;
  uint32_t h = (uint32_t)(((uint64_t)full * (channel % n_channels)) / n_channels);
  if (h + duty > full) h = full - duty;
  return h;
}
