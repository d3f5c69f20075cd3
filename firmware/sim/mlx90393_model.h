/*
 * Byte-level model of an MLX90393 on I2C, for the host firmware tests and
 * simulator. It follows the datasheet (rev. 011) where the driver's
 * correctness depends on it:
 *   - commands EX, RT, RR, WR, SB, SM, RM, NOP and the status byte (§15.2);
 *     registers are locked (ERROR) while a mode is running;
 *   - burst timing (Table 8, nominal values): the first XYZ sample exists
 *     T_STBY + T_ACTIVE + 3 T_CONVM + T_CONV_END after SB, then one every
 *     T_CONV_BURST_NDLY (3 T_CONVM + T_CONV_END) at BURST_DATA_RATE 0 or
 *     BURST_DATA_RATE x 20 ms + T_ACTIVE + 3 T_CONVM + T_CONV_END above, each
 *     measurement 0.13 ms longer as in Table 19; the conversions run on the main
 *     oscillator (deviation `osc_permille`), the interval on the low-power one
 *     (`lp_osc_permille`);
 *   - data-ready: RM before a new sample exists answers ERROR (§15.2 "reading
 *     back data while DRDY is low");
 *   - output formats and saturation (§16.2.10 Table 21): RES 0/1 two's complement that
 *     wraps on overflow, RES 2/3 unsigned that clips at the word ends;
 *   - RS on the status of the command after RT (§15.4.1.2) and, here, after a
 *     power-on (the datasheet documents RS for RT only: clear `reset_flag`
 *     after `mlx_model_brown_out` for a chip that does not report it); a
 *     brown-out (`brown_out`) drops to idle with default registers;
 *   - EX -> RT: the datasheet recommends 1 ms (§15.4.1.2); the model enforces
 *     it, rejecting an RT sooner (ERROR, no reset).
 * The field is set by the owner in counts at the chip's current settings
 * (int32: may exceed what the 16-bit word can carry).
 */
#ifndef SNAKE_FIRMWARE_MLX90393_MODEL_H
#define SNAKE_FIRMWARE_MLX90393_MODEL_H

#include <stddef.h>
#include <stdint.h>

#include "hal.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  uint16_t reg[64];
  uint8_t burst;       /* in burst mode */
  uint8_t burst_axes;  /* zyxt mask of the SB command */
  uint8_t reset_flag;  /* RS bit pending */
  uint8_t sm_pending;  /* single measurement axes, waiting for RM */
  int32_t field[3];    /* x, y, z counts (before the output format) */
  uint16_t temperature; /* raw temperature word */
  const snk_clock_t *clock; /* time base; NULL: every conversion is instantly done */
  int32_t osc_permille; /* main oscillator deviation, +100 = 10 % slow (times 10 % longer) */
  int32_t lp_osc_permille; /* low-power oscillator (burst interval) deviation, likewise */
  uint64_t t_start_us;  /* SB / SM time */
  uint64_t t_ex_us;     /* last EX time */
  uint32_t samples_read; /* burst samples already returned by RM */
  uint32_t transactions;
  uint32_t fail_next;  /* NACK this many upcoming transfers (fault injection) */
  uint32_t drdy_errors; /* RM answered ERROR because no new sample existed */
} mlx_model_t;

void mlx_model_init(mlx_model_t *m);
/* Power loss and recovery: idle, default registers, RS set. */
void mlx_model_brown_out(mlx_model_t *m);
/* Same contract as snk_i2c_t.transfer for one device. */
int mlx_model_transfer(mlx_model_t *m, const uint8_t *w, size_t wn, uint8_t *r, size_t rn);

#ifdef __cplusplus
}
#endif

#endif
