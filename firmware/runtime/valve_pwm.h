/*
 * Valve PWM arithmetic for the ESP32 LEDC (docs/robot.md, "Valve PWM"):
 *   - per-mille duty -> LEDC counts with 1000 = 2^res, the LEDC's full-on
 *     value (ledc.h: duty range [0, 2^duty_resolution]);
 *   - each channel's pulse starts at its own phase (hpoint), staggered by
 *     1/N of the period so the 8 solenoids do not all pull in at once; a pulse
 *     that would run past the end of the period starts earlier instead
 *     (hpoint = 2^res - duty), so no pulse depends on the counter wrapping;
 *   - the duty resolution: the finest the LEDC divider allows at the chosen
 *     frequency (divider = src_clk / (freq * 2^res) must lie in [1, 1023] on
 *     the ESP32's 10.8 fixed-point divider).
 */
#ifndef SNAKE_FIRMWARE_VALVE_PWM_H
#define SNAKE_FIRMWARE_VALVE_PWM_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SNK_PWM_RES_MIN 8
#define SNK_PWM_RES_MAX 14

/* Duty resolution in bits for `freq_hz` from a `src_clk_hz` timer clock, or
 * -1 when no resolution in [SNK_PWM_RES_MIN, SNK_PWM_RES_MAX] fits. */
int snk_pwm_resolution(uint32_t src_clk_hz, uint32_t freq_hz);

/* LEDC duty counts for `permille` (clamped to 1000) at `res_bits`. */
uint32_t snk_pwm_duty_counts(uint16_t permille, unsigned res_bits);

/* hpoint of `channel` out of `n_channels` for a pulse of `duty` counts. */
uint32_t snk_pwm_hpoint(unsigned channel, unsigned n_channels, uint32_t duty, unsigned res_bits);

#ifdef __cplusplus
}
#endif

#endif /* SNAKE_FIRMWARE_VALVE_PWM_H */
