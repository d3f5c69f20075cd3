#include "mlx90393_model.h"

#include <string.h>

#include "mlx90393_driver.h"

static void power_on(mlx_model_t *m) {
  memset(m->reg, 0, sizeof(m->reg));
  m->reg[MLX_REG0] = 0x007C; /* GAIN_SEL 7, HALLCONF 0xC */
  m->reg[MLX_REG1] = 0x0000;
  m->reg[MLX_REG2] = 0x0000;
  m->burst = 0;
  m->burst_axes = 0;
  m->sm_pending = 0;
  m->reset_flag = 1;
}

void mlx_model_init(mlx_model_t *m) {
  memset(m, 0, sizeof(*m));
  power_on(m);
  m->temperature = 46244; /* ~25 °C in the datasheet's raw scale */
}

void mlx_model_brown_out(mlx_model_t *m) { power_on(m); }

static uint64_t now_us(const mlx_model_t *m) {
  return m->clock ? (uint64_t)m->clock->now_ms(m->clock->ctx) * 1000u : 0u;
}

/* Timing, datasheet rev. 011 Table 8, nominal values on the model's oscillators:
 * the main one (osc_permille: conversions, T_STBY, T_ACTIVE, T_CONV_END) and the
 * low-power one (lp_osc_permille: T_INTERVAL = BURST_DATA_RATE x 20 ms). */
static uint64_t scaled(uint64_t us, int32_t permille) {
  return us * (uint64_t)(1000 + permille) / 1000u;
}

static int n_axes_of(uint8_t axes) {
  return !!(axes & MLX_AXIS_X) + !!(axes & MLX_AXIS_Y) + !!(axes & MLX_AXIS_Z);
}

/* The conversions of `axes` (zyxt mask): m T_CONVM + T_CONVT if t + T_CONV_END,
 * plus the 0.13 ms by which Table 19's typical times exceed that sum (T_INT_RDY). */
static uint64_t conversions_us(const mlx_model_t *m, uint8_t axes) {
  uint16_t reg2 = m->reg[MLX_REG2];
  unsigned osr = (reg2 >> MLX_REG2_OSR_SHIFT) & 3u, df = (reg2 >> MLX_REG2_DIG_FILT_SHIFT) & 7u;
  unsigned osr2 = (reg2 >> MLX_REG2_OSR2_SHIFT) & 3u;
  uint64_t tconvm = 67u + 64u * (1u << osr) * (2u + (1u << df));
  uint64_t tconvt = (axes & MLX_AXIS_T) ? 67u + 192u * (1u << osr2) : 0u;
  return (uint64_t)n_axes_of(axes) * tconvm + tconvt + MLX_T_CONV_END_US + MLX_T_INT_RDY_US;
}

/* From IDLE (SM, or the first sample after SB): T_CONV_SMM = T_STBY + T_ACTIVE +
 * the conversions. */
static uint64_t from_idle_us(const mlx_model_t *m, uint8_t axes) {
  return scaled(MLX_T_STBY_US + MLX_T_ACTIVE_US + conversions_us(m, axes), m->osc_permille);
}

/* Burst samples completed by now. Later cycles: T_INTERVAL + T_CONV_BURST_DLY
 * (T_ACTIVE + conversions) at BURST_DATA_RATE > 0, T_CONV_BURST_NDLY (the
 * conversions alone) at 0. */
static uint32_t samples_done(const mlx_model_t *m) {
  if (!m->clock) return m->samples_read + 1u;
  uint64_t first = m->t_start_us + from_idle_us(m, m->burst_axes);
  uint64_t t = now_us(m);
  if (t < first) return 0;
  unsigned rate = (m->reg[MLX_REG1] >> MLX_REG1_BURST_RATE_SHIFT) & 0x3Fu;
  uint64_t period = scaled((uint64_t)rate * 20000u, m->lp_osc_permille) +
                    scaled((rate ? MLX_T_ACTIVE_US : 0u) + conversions_us(m, m->burst_axes),
                           m->osc_permille);
  return (uint32_t)(1u + (t - first) / period);
}

static uint8_t mode_bits(const mlx_model_t *m) {
  return (uint8_t)((m->burst ? MLX_ST_BURST : 0) | (m->sm_pending ? MLX_ST_SM : 0) |
                   (m->reset_flag ? MLX_ST_RS : 0));
}

/* §16.2.5 output formats: RES 0/1 two's complement (an overflow wraps), RES 2/3
 * unsigned with an offset (clipped at the word ends). */
static uint16_t encode_axis(int32_t counts, unsigned res) {
  if (res <= 1) return (uint16_t)((uint32_t)counts & 0xFFFFu);
  int32_t w = counts + (res == 2 ? 0x8000 : 0x4000);
  return (uint16_t)(w < 0 ? 0 : (w > 0xFFFF ? 0xFFFF : w));
}

int mlx_model_transfer(mlx_model_t *m, const uint8_t *w, size_t wn, uint8_t *r, size_t rn) {
  ++m->transactions;
  if (m->fail_next) {
    --m->fail_next;
    return -1;
  }
  if (wn < 1 || rn < 1) return -1;
  uint8_t cmd = w[0] & 0xF0u, axes = w[0] & 0x0Fu;
  uint8_t status = 0;
  size_t n_data = 0;
  uint8_t data[8] = {0};
  switch (cmd) {
    case MLX_CMD_NOP: status = mode_bits(m); break;
    case MLX_CMD_EX:
      m->burst = 0;
      m->sm_pending = 0;
      m->t_ex_us = now_us(m);
      status = mode_bits(m);
      break;
    case MLX_CMD_RT:
      if (m->clock && m->t_ex_us && now_us(m) < m->t_ex_us + 1000u) {
        status = mode_bits(m) | MLX_ST_ERROR; /* datasheet: wait 1 ms after EX */
        break;
      }
      power_on(m);
      status = 0; /* RS is reported from the next command on */
      break;
    case MLX_CMD_SB:
      if (m->burst || axes == 0) {
        status = mode_bits(m) | MLX_ST_ERROR;
      } else {
        m->burst = 1;
        m->burst_axes = axes;
        m->t_start_us = now_us(m);
        m->samples_read = 0;
        status = mode_bits(m);
      }
      break;
    case MLX_CMD_SM:
      if (m->burst) {
        status = mode_bits(m) | MLX_ST_ERROR;
      } else {
        m->sm_pending = axes;
        m->t_start_us = now_us(m);
        status = mode_bits(m);
      }
      break;
    case MLX_CMD_RM: {
      uint8_t avail = m->burst ? m->burst_axes : m->sm_pending;
      if (!avail || (axes & ~avail)) {
        status = mode_bits(m) | MLX_ST_ERROR;
        break;
      }
      /* data-ready: a new sample must exist */
      uint32_t done = m->burst ? samples_done(m)
                               : (!m->clock || now_us(m) >= m->t_start_us + from_idle_us(m, avail))
                                     ? m->samples_read + 1u
                                     : 0u;
      if (done <= m->samples_read) {
        ++m->drdy_errors;
        status = mode_bits(m) | MLX_ST_ERROR;
        break;
      }
      m->samples_read = m->burst ? done : 0u;
      uint16_t reg2 = m->reg[MLX_REG2];
      unsigned res[3] = {(reg2 >> MLX_REG2_RES_X_SHIFT) & 3u, (reg2 >> MLX_REG2_RES_Y_SHIFT) & 3u,
                         (reg2 >> MLX_REG2_RES_Z_SHIFT) & 3u};
      if (axes & MLX_AXIS_T) {
        data[n_data++] = (uint8_t)(m->temperature >> 8);
        data[n_data++] = (uint8_t)(m->temperature & 0xFFu);
      }
      for (int a = 0; a < 3; ++a) {
        if (!(axes & (MLX_AXIS_X << a))) continue;
        uint16_t v = encode_axis(m->field[a], res[a]);
        data[n_data++] = (uint8_t)(v >> 8);
        data[n_data++] = (uint8_t)(v & 0xFFu);
      }
      status = mode_bits(m);
      if (!m->burst) m->sm_pending = 0;
      break;
    }
    case MLX_CMD_RR: {
      if (wn < 2) return -1;
      uint16_t v = m->reg[(w[1] >> 2) & 0x3Fu];
      data[0] = (uint8_t)(v >> 8);
      data[1] = (uint8_t)(v & 0xFFu);
      n_data = 2;
      status = mode_bits(m);
      break;
    }
    case MLX_CMD_WR:
      if (wn < 4) return -1;
      if (m->burst) {
        status = mode_bits(m) | MLX_ST_ERROR; /* registers are locked while measuring */
      } else {
        m->reg[(w[3] >> 2) & 0x3Fu] = (uint16_t)(w[1] << 8 | w[2]);
        status = mode_bits(m);
      }
      break;
    default: status = mode_bits(m) | MLX_ST_ERROR; break;
  }
  if (n_data >= 2) status |= (uint8_t)(((n_data - 2) / 2) & MLX_ST_D_MASK);
  if (cmd != MLX_CMD_RT) m->reset_flag = 0;
  memset(r, 0, rn);
  r[0] = status;
  for (size_t i = 0; i + 1 < rn && i < n_data; ++i) r[1 + i] = data[i];
  return 0;
}
