/* MLX90393 driver: see mlx90393_driver.h for the datasheet references. */
#include "mlx90393_driver.h"

#include <string.h>

static void sat_inc(uint16_t *c) {
  if (*c != UINT16_MAX) ++*c;
}

void mlx_default_config(mlx_config_t *cfg) {
  memset(cfg, 0, sizeof(*cfg));
  cfg->gain_sel = 7;
  cfg->hallconf = 0x0C;
  cfg->osr = 1;
  cfg->dig_filt = 2;
  cfg->burst_data_rate = 0;
}

uint32_t mlx_conversion_time_us(const mlx_config_t *cfg, int n_axes, int with_t) {
  /* §16.2.4: TCONVM = 67 + 64 * 2^OSR * (2 + 2^DIG_FILT) µs per magnetic axis,
   * TCONVT = 67 + 192 * 2^OSR2 µs for the temperature channel. */
  uint32_t per_axis = 67u + 64u * (1u << cfg->osr) * (2u + (1u << cfg->dig_filt));
  uint32_t t = with_t ? 67u + 192u * (1u << cfg->osr2) : 0u;
  return (uint32_t)n_axes * per_axis + t;
}

int mlx_config_valid(const mlx_config_t *cfg, uint32_t sample_period_ms) {
  if (cfg->gain_sel > 7 || cfg->hallconf > 15 || cfg->res_x > 3 || cfg->res_y > 3 ||
      cfg->res_z > 3 || cfg->osr > 3 || cfg->osr2 > 3 || cfg->dig_filt > 7 ||
      cfg->burst_data_rate > 63)
    return 0;
  /* §16.2.4: (OSR, DIG_FILT) = (0,0), (0,1), (1,0) are not permitted. */
  if ((cfg->osr == 0 && cfg->dig_filt <= 1) || (cfg->osr == 1 && cfg->dig_filt == 0)) return 0;
  /* One XYZ conversion must fit in the node's sample period, and a burst
   * interval (rate * 20 ms) longer than the period would make samples stale. */
  if (mlx_conversion_time_us(cfg, 3, 0) > sample_period_ms * 1000u) return 0;
  if ((uint32_t)cfg->burst_data_rate * 20u > sample_period_ms) return 0;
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

static int configure(mlx_dev_t *dev) {
  const mlx_config_t *c = &dev->cfg;
  uint8_t cmd = MLX_CMD_EX; /* leave any running mode first (§15.1 EX) */
  uint8_t st[1];
  int rc;
  dev->ready = 0;
  if ((rc = transact(dev, &cmd, 1, st, 0)) != MLX_OK) return rc;
  cmd = MLX_CMD_RT; /* reset to the NVRAM defaults so unknown bits are known */
  if ((rc = transact(dev, &cmd, 1, st, 0)) != MLX_OK) return rc;
  if (dev->clock && dev->clock->delay_ms) dev->clock->delay_ms(dev->clock->ctx, MLX_RESET_WAIT_MS);
  rc = update_reg(dev, MLX_REG0, (uint16_t)(0x7u << MLX_REG0_GAIN_SHIFT | 0xFu),
                  (uint16_t)(c->gain_sel << MLX_REG0_GAIN_SHIFT | c->hallconf));
  if (rc != MLX_OK) return rc;
  /* reg 1: burst rate and BURST_SEL = zyx, temperature compensation off so RES
   * 0/1 outputs stay two's complement (§16.2.5). */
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

static int16_t to_signed(uint16_t raw, uint8_t res) {
  /* §16.2.5: RES 2 and 3 are unsigned with the zero field at 0x8000 / 0x4000. */
  if (res == 2) return (int16_t)((int32_t)raw - 0x8000);
  if (res == 3) return (int16_t)((int32_t)raw - 0x4000);
  return (int16_t)raw;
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
  /* RM answers T (if selected), X, Y, Z, each MSB first (§15.1 RM) */
  xyz[0] = to_signed((uint16_t)(r[1] << 8 | r[2]), dev->cfg.res_x);
  xyz[1] = to_signed((uint16_t)(r[3] << 8 | r[4]), dev->cfg.res_y);
  xyz[2] = to_signed((uint16_t)(r[5] << 8 | r[6]), dev->cfg.res_z);
  return MLX_OK;
}

int mlx_read(mlx_dev_t *dev, int16_t xyz[3]) {
  int rc;
  if (!dev->ready) {
    sat_inc(&dev->reinits);
    if ((rc = configure(dev)) != MLX_OK) return rc;
  }
  rc = read_once(dev, xyz);
  if (rc == MLX_OK) {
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
