/*
 * MLX90393 on-chip byte protocol (I2C) for the sensor nodes.
 *
 * References are to the Melexis MLX90393 datasheet (3901090393, rev. 011, 24 Sep
 * 2024; docs/tactile.md "Sources" lists what was checked against what):
 *   §15.1 Table 11   - command bytes (EX 0x80, SB 0x1zyxt, SM 0x3zyxt, RM 0x4zyxt,
 *                      RR 0x50, WR 0x60, RT 0xF0, NOP 0x00)
 *   §15.2 Table 12   - status byte: BURST_MODE, WOC_MODE, SM_MODE, ERROR, SED, RS, D1:D0
 *   §15.4.1.2        - EX, wait 1 ms, RT, wait 1.5 ms
 *   §16.1 Figure 23  - reg 0 GAIN_SEL/HALLCONF, reg 1 BURST_SEL/BURST_DATA_RATE/TCMP_EN,
 *                      reg 2 OSR/DIG_FILT/RES_XYZ/OSR2
 *   §12 Table 8      - T_STBY, T_ACTIVE, T_CONVM, T_CONVT, T_CONV_END, the burst sums,
 *                      oscillator trim and drift
 *   §16.2.5 Table 19 - typical T_CONV per OSR/DIG_FILT; some pairs are not permitted at
 *                      HALLCONF 0xC (red cells; (0,0), (0,1), (1,0) here)
 *   §16.2.10 Table 21 - TCMP_EN 0: RES 0/1 two's complement over +-2^15; RES 2 unsigned,
 *                      0x8000 = 0 field, +-22000; RES 3 unsigned, 0x4000 = 0 field, +-11000
 * Counts -> microtesla lives in the host tactile model (cpp/include/snake/mlx90393.hpp);
 * this driver only moves raw counts, clipped to the usable range and flagged when
 * an axis saturates (never wrapped). The configuration the nodes boot with is
 * firmware/common/sensor_config.h.
 */
#ifndef SNAKE_FIRMWARE_MLX90393_DRIVER_H
#define SNAKE_FIRMWARE_MLX90393_DRIVER_H

#include <stdint.h>

#include "hal.h"
#include "sensor_config.h"

#ifdef __cplusplus
extern "C" {
#endif

/* command bytes (§15.1 Table 11); the low nibble of SB/SM/RM selects z,y,x,t */
#define MLX_CMD_NOP 0x00
#define MLX_CMD_SB 0x10
#define MLX_CMD_SWOC 0x20
#define MLX_CMD_SM 0x30
#define MLX_CMD_RM 0x40
#define MLX_CMD_RR 0x50
#define MLX_CMD_WR 0x60
#define MLX_CMD_EX 0x80
#define MLX_CMD_RT 0xF0
#define MLX_AXIS_T 0x01
#define MLX_AXIS_X 0x02
#define MLX_AXIS_Y 0x04
#define MLX_AXIS_Z 0x08
#define MLX_AXES_XYZ (MLX_AXIS_X | MLX_AXIS_Y | MLX_AXIS_Z)

/* status byte bits (§15.2 Table 12) */
#define MLX_ST_BURST 0x80
#define MLX_ST_WOC 0x40
#define MLX_ST_SM 0x20
#define MLX_ST_ERROR 0x10
#define MLX_ST_SED 0x08 /* single-bit memory error detected and corrected: warning only */
#define MLX_ST_RS 0x04  /* device has been reset (power-on / RT): configuration lost */
#define MLX_ST_D_MASK 0x03 /* response data bytes = 2 * D + 2 */

/* register addresses and field positions (§16.1 Figure 23) */
#define MLX_REG0 0x00
#define MLX_REG1 0x01
#define MLX_REG2 0x02
#define MLX_REG0_HALLCONF_SHIFT 0
#define MLX_REG0_GAIN_SHIFT 4
#define MLX_REG1_BURST_RATE_SHIFT 0
#define MLX_REG1_BURST_SEL_SHIFT 6
#define MLX_REG1_TCMP_EN 0x0400
#define MLX_REG2_OSR_SHIFT 0
#define MLX_REG2_DIG_FILT_SHIFT 2
#define MLX_REG2_RES_X_SHIFT 5
#define MLX_REG2_RES_Y_SHIFT 7
#define MLX_REG2_RES_Z_SHIFT 9
#define MLX_REG2_OSR2_SHIFT 11

#define MLX_MAX_RETRIES 2          /* extra attempts per transaction */
#define MLX_REINIT_AFTER_FAILURES 3 /* consecutive failed reads before a re-init */
#define MLX_RESET_WAIT_MS 2         /* after RT: 1.5 ms recommended (§15.4.1.2), T_POR max 1.5 ms */
#define MLX_EX_RT_WAIT_MS 1         /* 1 ms between EX and RT (§15.4.1.2) */

/* Timing, datasheet rev. 011 section 12 "Timing Specification" (Table 8), in us.
 * Nominal (Nom column) and worst case (Max column) of the fixed steps: */
#define MLX_T_STBY_US 220u         /* IDLE -> STBY (min 176, max 264) */
#define MLX_T_STBY_MAX_US 264u
#define MLX_T_ACTIVE_US 360u       /* STBY -> ACTIVE (min 288, max 432) */
#define MLX_T_ACTIVE_MAX_US 432u
#define MLX_T_CONV_END_US 100u     /* end of the analog active mode (min 80, max 120) */
#define MLX_T_CONV_END_MAX_US 120u
/* Table 19's typical T_CONV(TXYZ) is, in all 32 OSR/DIG_FILT cells, the Table 8
 * sum 3 T_CONVM + T_CONVT + T_CONV_END plus 0.13 ms (+-4 us of print rounding),
 * the T_INT_RDY of Table 8: counted in every measurement. */
#define MLX_T_INT_RDY_US 132u
/* Oscillator tolerances (Table 8), per mille: the main oscillator (conversions,
 * T_STBY, T_ACTIVE, T_CONV_END) is trimmed to +-5 % and drifts +-5 % over
 * temperature; the low-power oscillator (T_INTERVAL = BURST_DATA_RATE x 20 ms)
 * +-4 % and +-5 %. Table 20's maximum data rates are 1 / (1.10 x Table 19). */
#define MLX_OSC_TOL_PERMILLE 100u
#define MLX_LPOSC_TOL_PERMILLE 90u

typedef struct {
  uint8_t gain_sel; /* 0..7 */
  uint8_t hallconf; /* 0..15, 0xC is the datasheet default */
  uint8_t res_x, res_y, res_z; /* 0..3 */
  uint8_t osr;      /* 0..3 */
  uint8_t osr2;     /* 0..3 (temperature) */
  uint8_t dig_filt; /* 0..7 */
  uint8_t burst_data_rate; /* 0..63, interval = rate * 20 ms, 0 = back-to-back */
} mlx_config_t;

/* The robot's configuration (sensor_config.h): every node boots with it. */
void mlx_default_config(mlx_config_t *cfg);

/* Magnetic conversion time of `n_axes` axes (+ temperature if `with_t`), in µs,
 * nominal: per axis T_CONVM = 67 + 64 * 2^OSR * (2 + 2^DIG_FILT), temperature
 * T_CONVT = 67 + 192 * 2^OSR2 (Table 8). */
uint32_t mlx_conversion_time_us(const mlx_config_t *cfg, int n_axes, int with_t);

/* One XYZ burst cycle in µs (Table 8): T_CONV_BURST_NDLY = 3 T_CONVM + T_CONV_END
 * at BURST_DATA_RATE 0, T_INTERVAL + T_CONV_BURST_DLY = T_INTERVAL + T_ACTIVE +
 * 3 T_CONVM + T_CONV_END above, plus T_INT_RDY. `slowest` = 0: nominal values;
 * 1: the Max column and the slowest oscillators (main +10 %, low-power +9 %). */
uint32_t mlx_burst_period_us(const mlx_config_t *cfg, int slowest);

/* Worst-case time from SB to the first XYZ sample, µs: the chip leaves IDLE
 * through STBY and ACTIVE first, T_STBY + T_ACTIVE + 3 T_CONVM + T_CONV_END (the
 * T_CONV_SMM sum; the datasheet gives no separate figure for the first burst
 * sample) + T_INT_RDY, Max column, main oscillator +10 %. */
uint32_t mlx_first_sample_us(const mlx_config_t *cfg);

/* 1 when every field is in range, the (OSR, DIG_FILT) pair is permitted and the
 * chip's burst period on its slowest oscillator is no longer than
 * `sample_period_ms` (else some reads find no new data: ERROR status); 0 otherwise. */
int mlx_config_valid(const mlx_config_t *cfg, uint32_t sample_period_ms);

typedef enum {
  MLX_OK = 0,
  MLX_E_I2C = -1,     /* transfer failed (NACK, timeout) */
  MLX_E_STATUS = -2,  /* ERROR bit set in the status byte */
  MLX_E_COUNT = -3,   /* D1:D0 disagrees with the bytes asked for */
  MLX_E_MODE = -4,    /* chip not in the expected mode (e.g. burst left after a reset) */
  MLX_E_VERIFY = -5,  /* register read-back differs from what was written */
  MLX_E_CONFIG = -6   /* configuration rejected by mlx_config_valid */
} mlx_result_t;

typedef struct {
  const snk_i2c_t *i2c;
  const snk_clock_t *clock;
  uint8_t addr;
  mlx_config_t cfg;
  uint8_t last_status;
  uint8_t ready; /* configured and in burst mode */
  uint8_t saturated; /* axes (bit 0 x, 1 y, 2 z) out of the usable range in the last read */
  uint32_t data_at_ms; /* when a new sample is sure to exist (clock ms): after SB the
                          first conversion, after a read one slowest burst period */
  uint8_t consecutive_failures;
  /* error counters (saturating) */
  uint16_t err_i2c;
  uint16_t err_status;
  uint16_t err_count;
  uint16_t err_mode;
  uint16_t retries_ok; /* transactions that succeeded after a retry */
  uint16_t reinits;
  uint16_t sed_warnings;
} mlx_dev_t;

/* Configure the chip (EX, 1 ms, RT, reset wait, read-modify-write-verify regs
 * 0..2, SB xyz). The first read waits until the first conversion is done. */
int mlx_init(mlx_dev_t *dev, const snk_i2c_t *i2c, const snk_clock_t *clock, uint8_t addr,
             const mlx_config_t *cfg);

/* Read the latest burst sample (RM xyz) as signed counts relative to zero field,
 * each clipped to the usable range; dev->saturated says which axes were beyond it.
 * Waits (at most one burst period) if no new sample can exist yet: right after
 * a (re)configure, or when the previous read was delayed into this period.
 * Retries failed transactions, re-initialises after repeated failures, and on
 * the first read that shows a reset (RS, even with ERROR) or lost burst mode. */
int mlx_read(mlx_dev_t *dev, int16_t xyz[3]);

/* Re-initialise now if the device needs it (a no-op returning MLX_OK when it is
 * ready), so that several sensors' first conversions overlap before their reads. */
int mlx_prepare(mlx_dev_t *dev);

/* Total of all error counters (for the STATUS frame). */
uint32_t mlx_error_total(const mlx_dev_t *dev);

#ifdef __cplusplus
}
#endif

#endif /* SNAKE_FIRMWARE_MLX90393_DRIVER_H */
