#include "sensor_node.h"

#include <string.h>

int snk_sensor_index_of(uint8_t body, uint8_t k) {
  if (body == 1) {
    /* left1, left2, right1, right2 -> pos 0/1 on each side */
    if (k >= 4) return -1;
    return (k / 2) * SNK_SENSORS_PER_SIDE + (k % 2);
  }
  if (body < 2 || body > SNK_NUM_BODIES || k >= 2) return -1;
  return k * SNK_SENSORS_PER_SIDE + body; /* pos of B2..B5 is 2..5 */
}

int snk_sensor_node_init(snk_sensor_node_t *node, uint8_t body, const snk_i2c_t *i2c,
                         const snk_clock_t *clock, const snk_link_t *out, uint32_t period_ms) {
  memset(node, 0, sizeof(*node));
  node->body = body;
  node->n_sensors = body == 1 ? 4 : 2;
  node->i2c = i2c;
  node->clock = clock;
  node->out = out;
  node->period_ms = period_ms ? period_ms : SNK_NODE_DEFAULT_PERIOD_MS;
  mlx_default_config(&node->cfg);
  int ok = 0;
  for (uint8_t k = 0; k < node->n_sensors; ++k) {
    node->sensor_index[k] = (uint8_t)snk_sensor_index_of(body, k);
    if (mlx_init(&node->dev[k], i2c, clock, (uint8_t)(SNK_MLX_BASE_ADDR + k), &node->cfg) == MLX_OK)
      ++ok;
  }
  node->next_sample_ms = clock->now_ms(clock->ctx);
  return ok;
}

static void apply_config(snk_sensor_node_t *node, const snk_sensor_config_t *c) {
  mlx_config_t cfg = {c->gain_sel, c->hallconf, c->res_x, c->res_y, c->res_z,
                      c->osr,      c->osr2,     c->dig_filt, c->burst_data_rate};
  if (!mlx_config_valid(&cfg, node->period_ms)) {
    node->config_rejected = 1;
    return;
  }
  node->config_rejected = 0;
  node->cfg = cfg;
  for (uint8_t k = 0; k < node->n_sensors; ++k) {
    node->dev[k].cfg = cfg;
    node->dev[k].ready = 0; /* reconfigured on the next read */
  }
}

void snk_sensor_node_handle(snk_sensor_node_t *node, const snk_frame_t *f) {
  snk_msg_t m;
  if (snk_decode(f, &m) != SNK_OK) {
    if (node->bad_frames != UINT16_MAX) ++node->bad_frames;
    return;
  }
  if (m.type == SNK_MSG_SENSOR_CONFIG &&
      (m.u.config.target == node->body || m.u.config.target == SNK_CONFIG_TARGET_ALL))
    apply_config(node, &m.u.config);
}

uint8_t snk_sensor_node_config_fingerprint(const snk_sensor_node_t *node) {
  const mlx_config_t *c = &node->cfg;
  snk_sensor_config_t s = {node->body, c->gain_sel, c->hallconf, c->res_x, c->res_y, c->res_z,
                           c->osr,     c->osr2,     c->dig_filt, c->burst_data_rate, 0};
  return snk_sensor_config_fingerprint(&s);
}

uint32_t snk_sensor_node_errors(const snk_sensor_node_t *node) {
  uint32_t total = 0;
  for (uint8_t k = 0; k < node->n_sensors; ++k) total += mlx_error_total(&node->dev[k]);
  return total;
}

static void send(snk_sensor_node_t *node, const snk_frame_t *f) {
  if (node->out->send(node->out->ctx, f) != 0 && node->send_errors != UINT16_MAX)
    ++node->send_errors;
}

int snk_sensor_node_poll(snk_sensor_node_t *node) {
  uint32_t now = node->clock->now_ms(node->clock->ctx);
  if ((int32_t)(now - node->next_sample_ms) < 0) return 0;
  node->next_sample_ms += node->period_ms;
  /* after a long stall do not try to catch up with a burst of samples */
  if ((int32_t)(now - node->next_sample_ms) >= 0) node->next_sample_ms = now + node->period_ms;
  node->sensor_fault = 0;
  /* re-initialise every sensor that needs it before reading any, so their
   * first conversions run in parallel rather than one wait per sensor */
  int prepared[SNK_NODE_MAX_SENSORS];
  for (uint8_t k = 0; k < node->n_sensors; ++k) prepared[k] = mlx_prepare(&node->dev[k]);
  for (uint8_t k = 0; k < node->n_sensors; ++k) {
    snk_sensor_data_t s = {node->sensor_index[k], 0, 0, 0, node->sensor_seq[k], 0};
    int16_t xyz[3];
    if (prepared[k] == MLX_OK && mlx_read(&node->dev[k], xyz) == MLX_OK) {
      s.x = xyz[0];
      s.y = xyz[1];
      s.z = xyz[2];
      if (node->dev[k].saturated) s.flags = SNK_SENSOR_FLAG_SATURATED;
    } else {
      s.flags = SNK_SENSOR_FLAG_FAULT;
      node->sensor_fault |= (uint8_t)(1u << k);
    }
    node->sensor_seq[k] = (uint8_t)((node->sensor_seq[k] + 1u) % SNK_SENSOR_SEQ_MOD);
    snk_frame_t f;
    snk_encode_sensor_data(&s, &f);
    send(node, &f);
  }
  if (node->samples % SNK_NODE_STATUS_EVERY == 0) {
    uint32_t err = snk_sensor_node_errors(node);
    snk_status_t st = {node->body,
                       (uint8_t)((node->sensor_fault ? SNK_STATUS_SENSOR_FAULT : 0) |
                                 (node->config_rejected ? SNK_STATUS_CONFIG_REJECTED : 0)),
                       snk_sensor_node_config_fingerprint(node),
                       node->bad_frames,
                       (uint16_t)(err > UINT16_MAX ? UINT16_MAX : err),
                       node->status_seq++};
    snk_frame_t f;
    snk_encode_status(&st, &f);
    send(node, &f);
  }
  ++node->samples;
  return 1;
}
