/* MLX90393 driver: see mlx90393_driver.h for the datasheet references. */
#include "mlx90393_driver.h"

#include <string.h>

static void sat_inc(uint16_t *c) {
  if (*c != UINT16_MAX) ++*c;
}

void mlx_default_config(mlx_config_t *cfg) {
  memset(cfg, 0, sizeof(*cfg));
  cfg->gain_sel = SNK_MLX_GAIN_SEL;
  cfg->hallconf = SNK_MLX_HALLCONF;
  cfg->res_x = cfg->res_y = cfg->res_z = SNK_MLX_RES_XYZ;
  cfg->osr = SNK_MLX_OSR;
  cfg->osr2 = SNK_MLX_OSR2;
  cfg->dig_filt = SNK_MLX_DIG_FILT;
  cfg->burst_data_rate = SNK_MLX_BURST_DATA_RATE;
}

uint32_t mlx_conversion_time_us(const mlx_config_t *cfg, int n_axes, int with_t) {
  /* Table 8: TCONVM = 67 + 64 * 2^OSR * (2 + 2^DIG_FILT) µs per magnetic axis,
   * TCONVT = 67 + 192 * 2^OSR2 µs for the temperature channel. */
  uint32_t per_axis = 67u + 64u * (1u << cfg->osr) * (2u + (1u << cfg->dig_filt));
  uint32_t t = with_t ? 67u + 192u * (1u << cfg->osr2) : 0u;
  return (uint32_t)n_axes * per_axis + t;
}

/* `us` on an oscillator `permille` slow, rounded up */
static uint32_t slow(uint32_t us, uint32_t permille) {
  return (uint32_t)(((uint64_t)us * (1000u + permille) + 999u) / 1000u);
}

uint32_t mlx_burst_period_us(const mlx_config_t *cfg, int slowest) {
  const uint32_t interval = (uint32_t)cfg->burst_data_rate * 20000u;
  const int dly = cfg->burst_data_rate > 0; /* T_CONV_BURST_DLY wakes through ACTIVE */
  const uint32_t conv = mlx_conversion_time_us(cfg, 3, 0);
  if (!slowest)
    return interval + (dly ? MLX_T_ACTIVE_US : 0u) + conv + MLX_T_CONV_END_US + MLX_T_INT_RDY_US;
  return slow(interval, MLX_LPOSC_TOL_PERMILLE) +
         slow((dly ? MLX_T_ACTIVE_MAX_US : 0u) + conv + MLX_T_CONV_END_MAX_US + MLX_T_INT_RDY_US,
              MLX_OSC_TOL_PERMILLE);
}

uint32_t mlx_first_sample_us(const mlx_config_t *cfg) {
  return slow(MLX_T_STBY_MAX_US + MLX_T_ACTIVE_MAX_US + mlx_conversion_time_us(cfg, 3, 0) +
                  MLX_T_CONV_END_MAX_US + MLX_T_INT_RDY_US,
              MLX_OSC_TOL_PERMILLE);
}

int mlx_config_valid(const mlx_config_t *cfg, uint32_t sample_period_ms) {
  if (cfg->gain_sel > 7 || cfg->hallconf > 15 || cfg->res_x > 3 || cfg->res_y > 3 ||
      cfg->res_z > 3 || cfg->osr > 3 || cfg->osr2 > 3 || cfg->dig_filt > 7 ||
      cfg->burst_data_rate > 63)
    return 0;
  /* §16.2.5 / Table 19: (OSR, DIG_FILT) = (0,0), (0,1), (1,0) are not permitted. */
  if ((cfg->osr == 0 && cfg->dig_filt <= 1) || (cfg->osr == 1 && cfg->dig_filt == 0)) return 0;
  /* Every read must find a new sample: the whole burst cycle, on the slowest
   * oscillator, has to fit in the node's sample period. */
  if (mlx_burst_period_us(cfg, 1) > sample_period_ms * 1000u) return 0;
  return 1;
}

/* One command transaction with the status checks of §15.2. `n_data` is the
 * number of data bytes after the status byte; when >0 the status D1:D0 must
 * announce exactly that many. */
static int transact_once(mlx_dev_t *dev, const uint8_t *w, size_t wn, uint8_t *r, size_t n_data) {
  uint8_t buf[1 + 8];
  if (n_data > 8) return MLX_E_COUNT;
  memset(buf, 0, sizeof(buf));
  if (dev->i2c->transfer(dev->i2c->ctx, dev->addr, w, wn, buf, 1 + n_data) != 0) {
    sat_inc(&dev->err_i2c);
    return MLX_E_I2C;
  }
  uint8_t st = buf[0];
  dev->last_status = st;
  if (dev->ready && ((st & MLX_ST_RS) || !(st & MLX_ST_BURST))) {
    /* reset since we configured it (brown-out) or out of burst mode: the chip is
     * idle (default registers after a reset), so its ERROR answer is not worth
     * retrying - reconfigure. BURST_MODE is checked as well as RS because the
     * datasheet documents RS for the RT command only, not for a power-on reset. */
    sat_inc(&dev->err_mode);
    return MLX_E_MODE;
  }
  if (st & MLX_ST_ERROR) {
    sat_inc(&dev->err_status);
    return MLX_E_STATUS;
  }
  if (st & MLX_ST_SED) sat_inc(&dev->sed_warnings);
  if (n_data > 0 && (size_t)(2u * (st & MLX_ST_D_MASK) + 2u) != n_data) {
    sat_inc(&dev->err_count);
    return MLX_E_COUNT;
  }
  if (r) memcpy(r, buf, 1 + n_data);
  return MLX_OK;
}

static int transact(mlx_dev_t *dev, const uint8_t *w, size_t wn, uint8_t *r, size_t n_data) {
  int rc = MLX_E_I2C;
  for (int attempt = 0; attempt <= MLX_MAX_RETRIES; ++attempt) {
    rc = transact_once(dev, w, wn, r, n_data);
    if (rc == MLX_OK) {
      if (attempt > 0) sat_inc(&dev->retries_ok);
      return MLX_OK;
    }
    if (rc == MLX_E_MODE) break;
  }
  return rc;
}

static int read_reg(mlx_dev_t *dev, uint8_t reg, uint16_t *value) {
  uint8_t w[2] = {MLX_CMD_RR, (uint8_t)(reg << 2)};
  uint8_t r[3];
  int rc = transact(dev, w, 2, r, 2);
  if (rc == MLX_OK) *value = (uint16_t)((r[1] << 8) | r[2]);
  return rc;
}

static int write_reg(mlx_dev_t *dev, uint8_t reg, uint16_t value) {
  uint8_t w[4] = {MLX_CMD_WR, (uint8_t)(value >> 8), (uint8_t)(value & 0xFFu), (uint8_t)(reg << 2)};
  return transact(dev, w, 4, NULL, 0);
}

/* read-modify-write-verify of the bits in `mask` */
static int update_reg(mlx_dev_t *dev, uint8_t reg, uint16_t mask, uint16_t bits) {
  uint16_t v = 0, back = 0;
  int rc = read_reg(dev, reg, &v);
  if (rc != MLX_OK) return rc;
  v = (uint16_t)((v & ~mask) | (bits & mask));
  if ((rc = write_reg(dev, reg, v)) != MLX_OK) return rc;
  if ((rc = read_reg(dev, reg, &back)) != MLX_OK) return rc;
  return back == v ? MLX_OK : MLX_E_VERIFY;
}

static void wait_ms(mlx_dev_t *dev, uint32_t ms) {
  if (dev->clock && dev->clock->delay_ms) dev->clock->delay_ms(dev->clock->ctx, ms);
}

static uint32_t now_ms(const mlx_dev_t *dev) {
  return dev->clock && dev->clock->now_ms ? dev->clock->now_ms(dev->clock->ctx) : 0u;
}

static int configure(mlx_dev_t *dev) {
  const mlx_config_t *c = &dev->cfg;
  uint8_t cmd = MLX_CMD_EX; /* leave any running mode first (§15.1 EX) */
  uint8_t st[1];
  int rc;
  dev->ready = 0;
  if ((rc = transact(dev, &cmd, 1, st, 0)) != MLX_OK) return rc;
  wait_ms(dev, MLX_EX_RT_WAIT_MS);
  cmd = MLX_CMD_RT; /* reset to the NVRAM defaults so unknown bits are known */
  if ((rc = transact(dev, &cmd, 1, st, 0)) != MLX_OK) return rc;
  wait_ms(dev, MLX_RESET_WAIT_MS);
  rc = update_reg(dev, MLX_REG0, (uint16_t)(0x7u << MLX_REG0_GAIN_SHIFT | 0xFu),
                  (uint16_t)(c->gain_sel << MLX_REG0_GAIN_SHIFT | c->hallconf));
  if (rc != MLX_OK) return rc;
  /* reg 1: burst rate and BURST_SEL = zyx, temperature compensation off so RES
   * 0/1 outputs stay two's complement (§16.2.10 Table 21). */
  rc = update_reg(dev, MLX_REG1,
                  (uint16_t)(0x3Fu << MLX_REG1_BURST_RATE_SHIFT | 0xFu << MLX_REG1_BURST_SEL_SHIFT |
                             MLX_REG1_TCMP_EN),
                  (uint16_t)(c->burst_data_rate << MLX_REG1_BURST_RATE_SHIFT |
                             (MLX_AXES_XYZ) << MLX_REG1_BURST_SEL_SHIFT));
  if (rc != MLX_OK) return rc;
  rc = update_reg(dev, MLX_REG2, 0x1FFFu,
                  (uint16_t)(c->osr << MLX_REG2_OSR_SHIFT | c->dig_filt << MLX_REG2_DIG_FILT_SHIFT |
                             c->res_x << MLX_REG2_RES_X_SHIFT | c->res_y << MLX_REG2_RES_Y_SHIFT |
                             c->res_z << MLX_REG2_RES_Z_SHIFT | c->osr2 << MLX_REG2_OSR2_SHIFT));
  if (rc != MLX_OK) return rc;
  cmd = MLX_CMD_SB | MLX_AXES_XYZ;
  if ((rc = transact(dev, &cmd, 1, st, 0)) != MLX_OK) return rc;
  if (!(st[0] & MLX_ST_BURST)) {
    sat_inc(&dev->err_mode);
    return MLX_E_MODE;
  }
  /* the first sample exists only after one whole conversion: reading earlier
   * returns ERROR (data-ready low), so the first read waits until then */
  dev->data_at_ms = now_ms(dev) + (mlx_first_sample_us(c) + 999u) / 1000u;
  dev->ready = 1;
  dev->consecutive_failures = 0;
  return MLX_OK;
}

int mlx_init(mlx_dev_t *dev, const snk_i2c_t *i2c, const snk_clock_t *clock, uint8_t addr,
             const mlx_config_t *cfg) {
  memset(dev, 0, sizeof(*dev));
  dev->i2c = i2c;
  dev->clock = clock;
  dev->addr = addr;
  dev->cfg = *cfg;
  if (!mlx_config_valid(cfg, 1000)) return MLX_E_CONFIG;
  return configure(dev);
}

/* Signed counts of an output word, clipped to the usable range; *sat set when
 * the word is beyond it. Table 21: RES 2 and 3 are unsigned with the zero field
 * at 0x8000 / 0x4000 and usable +-22000 / +-11000; RES 0/1 are two's complement
 * and wrap on overflow, so only a word at either rail can be flagged. */
static int16_t to_counts(uint16_t raw, uint8_t res, int *sat) {
  int32_t c, lim;
  if (res == 2) {
    c = (int32_t)raw - 0x8000;
    lim = SNK_MLX_USABLE_RES2;
  } else if (res == 3) {
    c = (int32_t)raw - 0x4000;
    lim = SNK_MLX_USABLE_RES3;
  } else {
    c = (int16_t)raw;
    *sat = c == INT16_MAX || c == INT16_MIN;
    return (int16_t)c;
  }
  *sat = c > lim || c < -lim;
  return (int16_t)(c > lim ? lim : (c < -lim ? -lim : c));
}

static int read_once(mlx_dev_t *dev, int16_t xyz[3]) {
  uint8_t cmd = MLX_CMD_RM | MLX_AXES_XYZ;
  uint8_t r[7];
  int rc = transact(dev, &cmd, 1, r, 6);
  if (rc != MLX_OK) return rc;
  if ((r[0] & MLX_ST_RS) || !(r[0] & MLX_ST_BURST)) {
    /* the chip was reset (brown-out) or left burst mode: data is not ours */
    sat_inc(&dev->err_mode);
    return MLX_E_MODE;
  }
  /* RM answers T (if selected), X, Y, Z, each MSB first (§15.4.1.3) */
  const uint8_t res[3] = {dev->cfg.res_x, dev->cfg.res_y, dev->cfg.res_z};
  dev->saturated = 0;
  for (int a = 0; a < 3; ++a) {
    int sat = 0;
    xyz[a] = to_counts((uint16_t)(r[1 + 2 * a] << 8 | r[2 + 2 * a]), res[a], &sat);
    if (sat) dev->saturated |= (uint8_t)(1u << a);
  }
  return MLX_OK;
}

int mlx_prepare(mlx_dev_t *dev) {
  if (dev->ready) return MLX_OK;
  sat_inc(&dev->reinits);
  return configure(dev);
}

int mlx_read(mlx_dev_t *dev, int16_t xyz[3]) {
  int rc;
  if ((rc = mlx_prepare(dev)) != MLX_OK) return rc;
  int32_t early = (int32_t)(dev->data_at_ms - now_ms(dev));
  if (early > 0) wait_ms(dev, (uint32_t)early); /* no new sample can exist yet */
  rc = read_once(dev, xyz);
  if (rc == MLX_OK) {
    /* the next sample is complete at the latest one (slowest) burst period from now */
    dev->data_at_ms = now_ms(dev) + (mlx_burst_period_us(&dev->cfg, 1) + 999u) / 1000u;
    dev->consecutive_failures = 0;
    return MLX_OK;
  }
  if (rc == MLX_E_MODE) {
    dev->ready = 0; /* re-initialise on the next read */
  } else if (++dev->consecutive_failures >= MLX_REINIT_AFTER_FAILURES) {
    dev->ready = 0;
    dev->consecutive_failures = 0;
  }
  return rc;
}

uint32_t mlx_error_total(const mlx_dev_t *dev) {
  return (uint32_t)dev->err_i2c + dev->err_status + dev->err_count + dev->err_mode;
}
