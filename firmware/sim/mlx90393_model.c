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
  m->temperature = (int16_t)46244; /* ~25 °C in the datasheet's raw scale */
}

static uint8_t mode_bits(const mlx_model_t *m) {
  return (uint8_t)((m->burst ? MLX_ST_BURST : 0) | (m->sm_pending ? MLX_ST_SM : 0) |
                   (m->reset_flag ? MLX_ST_RS : 0));
}

static uint16_t encode_axis(int16_t counts, unsigned res) {
  if (res == 2) return (uint16_t)((int32_t)counts + 0x8000);
  if (res == 3) return (uint16_t)((int32_t)counts + 0x4000);
  return (uint16_t)counts;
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
      status = mode_bits(m);
      break;
    case MLX_CMD_RT:
      power_on(m);
      status = 0; /* RS is reported from the next command on */
      break;
    case MLX_CMD_SB:
      if (m->burst || axes == 0) {
        status = mode_bits(m) | MLX_ST_ERROR;
      } else {
        m->burst = 1;
        m->burst_axes = axes;
        status = mode_bits(m);
      }
      break;
    case MLX_CMD_SM:
      if (m->burst) {
        status = mode_bits(m) | MLX_ST_ERROR;
      } else {
        m->sm_pending = axes;
        status = mode_bits(m);
      }
      break;
    case MLX_CMD_RM: {
      uint8_t avail = m->burst ? m->burst_axes : m->sm_pending;
      if (!avail || (axes & ~avail)) {
        status = mode_bits(m) | MLX_ST_ERROR;
        break;
      }
      uint16_t reg2 = m->reg[MLX_REG2];
      unsigned res[3] = {(reg2 >> MLX_REG2_RES_X_SHIFT) & 3u, (reg2 >> MLX_REG2_RES_Y_SHIFT) & 3u,
                         (reg2 >> MLX_REG2_RES_Z_SHIFT) & 3u};
      if (axes & MLX_AXIS_T) {
        data[n_data++] = (uint8_t)((uint16_t)m->temperature >> 8);
        data[n_data++] = (uint8_t)((uint16_t)m->temperature & 0xFFu);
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
