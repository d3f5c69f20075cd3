/*
 * Byte-level model of an MLX90393 on I2C, for the host firmware simulator:
 * implements EX, RT, RR, WR, SB, SM, RM, NOP with the status byte of datasheet
 * §15.2 and the RES_XYZ output encodings of §16.2.5. The field it reports is
 * set by the simulator (signed counts relative to zero field).
 */
#ifndef SNAKE_FIRMWARE_MLX90393_MODEL_H
#define SNAKE_FIRMWARE_MLX90393_MODEL_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  uint16_t reg[64];
  uint8_t burst;       /* in burst mode */
  uint8_t burst_axes;  /* zyxt mask of the SB command */
  uint8_t reset_flag;  /* RS bit pending */
  uint8_t sm_pending;  /* single measurement taken, waiting for RM */
  int16_t field[3];    /* x, y, z counts */
  int16_t temperature; /* raw temperature word */
  uint32_t transactions;
  uint32_t fail_next;  /* NACK this many upcoming transfers (fault injection) */
} mlx_model_t;

void mlx_model_init(mlx_model_t *m);
/* Same contract as snk_i2c_t.transfer for one device. */
int mlx_model_transfer(mlx_model_t *m, const uint8_t *w, size_t wn, uint8_t *r, size_t rn);

#ifdef __cplusplus
}
#endif

#endif
