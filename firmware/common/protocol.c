/* Encode/decode of the snake wire protocol; see protocol.h for the layouts. */
#include "protocol.h"

#include <string.h>

static uint8_t crc_table[256];
static int crc_table_ready;

static void crc_init_table(void) {
  for (int i = 0; i < 256; ++i) {
    uint8_t c = (uint8_t)i;
    for (int b = 0; b < 8; ++b) {
      c = (uint8_t)((c & 0x80u) ? (uint8_t)((c << 1) ^ SNK_CRC8_POLY) : (uint8_t)(c << 1));
    }
    crc_table[i] = c;
  }
  crc_table_ready = 1;
}

static uint8_t crc_update(uint8_t crc, const uint8_t *buf, size_t n) {
  if (!crc_table_ready) crc_init_table();
  for (size_t i = 0; i < n; ++i) crc = crc_table[crc ^ buf[i]];
  return crc;
}

uint8_t snk_crc8(const uint8_t *buf, size_t n) {
  return (uint8_t)(crc_update(SNK_CRC8_INIT, buf, n) ^ SNK_CRC8_XOROUT);
}

/* CRC of a frame: id_lo, id_hi, len, data[0..len-2]. */
static uint8_t frame_crc(uint16_t id, uint8_t len, const uint8_t *data) {
  uint8_t hdr[3] = {(uint8_t)(id & 0xFFu), (uint8_t)(id >> 8), len};
  uint8_t crc = crc_update(SNK_CRC8_INIT, hdr, 3);
  crc = crc_update(crc, data, (size_t)(len - 1));
  return (uint8_t)(crc ^ SNK_CRC8_XOROUT);
}

static void finish(snk_frame_t *out, uint16_t id, uint8_t len) {
  out->id = id;
  out->len = len;
  for (uint8_t i = len; i < SNK_MAX_LEN; ++i) out->data[i] = 0;
  out->data[len - 1] = frame_crc(id, len, out->data);
}

static void put_u16(uint8_t *p, uint16_t v) {
  p[0] = (uint8_t)(v & 0xFFu);
  p[1] = (uint8_t)(v >> 8);
}

static uint16_t get_u16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }

int snk_encode_estop(const snk_estop_t *m, snk_frame_t *out) {
  if (m->engage > 1) return SNK_ERR_ARG;
  out->data[0] = m->engage;
  out->data[1] = m->seq;
  finish(out, SNK_ID_ESTOP, SNK_LEN_ESTOP);
  return SNK_OK;
}

static int encode_valve(const snk_valve_t *m, snk_frame_t *out, uint16_t id) {
  uint64_t packed = 0;
  for (int i = 0; i < SNK_NUM_LINKS; ++i) {
    int d = m->duty[i];
    if (d > SNK_DUTY_MAX || d < -SNK_DUTY_MAX) return SNK_ERR_ARG;
    packed |= ((uint64_t)((uint16_t)d & 0x0FFFu)) << (12 * i);
  }
  for (int b = 0; b < 6; ++b) out->data[b] = (uint8_t)(packed >> (8 * b));
  out->data[6] = m->seq;
  finish(out, id, SNK_LEN_VALVE);
  return SNK_OK;
}

int snk_encode_valve_cmd(const snk_valve_t *m, snk_frame_t *out) {
  return encode_valve(m, out, SNK_ID_VALVE_CMD);
}

int snk_encode_valve_state(const snk_valve_t *m, snk_frame_t *out) {
  return encode_valve(m, out, SNK_ID_VALVE_STATE);
}

static int config_in_range(const snk_sensor_config_t *m) {
  int target_ok = m->target == SNK_CONFIG_TARGET_ALL || (m->target >= 1 && m->target <= SNK_NUM_BODIES);
  return target_ok && m->gain_sel <= 7 && m->hallconf <= 15 && m->res_x <= 3 && m->res_y <= 3 &&
         m->res_z <= 3 && m->osr <= 3 && m->osr2 <= 3 && m->dig_filt <= 7 &&
         m->burst_data_rate <= 63;
}

static void pack_config_fields(const snk_sensor_config_t *m, uint8_t b[4]) {
  b[0] = (uint8_t)(m->gain_sel | (m->hallconf << 4));
  b[1] = (uint8_t)(m->res_x | (m->res_y << 2) | (m->res_z << 4));
  b[2] = (uint8_t)(m->osr | (m->osr2 << 2) | (m->dig_filt << 4));
  b[3] = m->burst_data_rate;
}

uint8_t snk_sensor_config_fingerprint(const snk_sensor_config_t *c) {
  uint8_t b[4];
  pack_config_fields(c, b);
  return snk_crc8(b, sizeof(b));
}

int snk_encode_sensor_config(const snk_sensor_config_t *m, snk_frame_t *out) {
  if (!config_in_range(m)) return SNK_ERR_ARG;
  out->data[0] = m->target;
  pack_config_fields(m, &out->data[1]);
  out->data[5] = m->seq;
  finish(out, SNK_ID_SENSOR_CONFIG, SNK_LEN_SENSOR_CONFIG);
  return SNK_OK;
}

int snk_encode_sensor_data(const snk_sensor_data_t *m, snk_frame_t *out) {
  if (m->sensor >= SNK_NUM_SENSORS || m->seq >= SNK_SENSOR_SEQ_MOD ||
      (m->flags & ~(SNK_SENSOR_FLAG_SATURATED | SNK_SENSOR_FLAG_STALE | SNK_SENSOR_FLAG_FAULT)) != 0)
    return SNK_ERR_ARG;
  put_u16(out->data + 0, (uint16_t)m->x);
  put_u16(out->data + 2, (uint16_t)m->y);
  put_u16(out->data + 4, (uint16_t)m->z);
  out->data[6] = (uint8_t)(m->seq | m->flags);
  finish(out, (uint16_t)(SNK_ID_SENSOR_BASE + m->sensor), SNK_LEN_SENSOR_DATA);
  return SNK_OK;
}

int snk_encode_status(const snk_status_t *m, snk_frame_t *out) {
  if (m->body < 1 || m->body > SNK_NUM_BODIES || (m->flags & SNK_STATUS_RESERVED) != 0)
    return SNK_ERR_ARG;
  out->data[0] = m->flags;
  out->data[1] = m->last_cmd_seq;
  put_u16(out->data + 2, m->bad_frames);
  put_u16(out->data + 4, m->err_count);
  out->data[6] = m->seq;
  finish(out, (uint16_t)(SNK_ID_STATUS_BASE + m->body), SNK_LEN_STATUS);
  return SNK_OK;
}

int snk_encode(const snk_msg_t *m, snk_frame_t *out) {
  switch (m->type) {
    case SNK_MSG_ESTOP: return snk_encode_estop(&m->u.estop, out);
    case SNK_MSG_VALVE_CMD: return snk_encode_valve_cmd(&m->u.valve, out);
    case SNK_MSG_VALVE_STATE: return snk_encode_valve_state(&m->u.valve, out);
    case SNK_MSG_SENSOR_CONFIG: return snk_encode_sensor_config(&m->u.config, out);
    case SNK_MSG_SENSOR_DATA: return snk_encode_sensor_data(&m->u.sensor, out);
    case SNK_MSG_STATUS: return snk_encode_status(&m->u.status, out);
  }
  return SNK_ERR_ARG;
}

static int expected_len(uint16_t id, snk_msg_type_t *type) {
  if (id == SNK_ID_ESTOP) { *type = SNK_MSG_ESTOP; return SNK_LEN_ESTOP; }
  if (id == SNK_ID_VALVE_CMD) { *type = SNK_MSG_VALVE_CMD; return SNK_LEN_VALVE; }
  if (id == SNK_ID_SENSOR_CONFIG) { *type = SNK_MSG_SENSOR_CONFIG; return SNK_LEN_SENSOR_CONFIG; }
  if (id == SNK_ID_VALVE_STATE) { *type = SNK_MSG_VALVE_STATE; return SNK_LEN_VALVE; }
  if (id >= SNK_ID_SENSOR_BASE && id < SNK_ID_SENSOR_BASE + SNK_NUM_SENSORS) {
    *type = SNK_MSG_SENSOR_DATA;
    return SNK_LEN_SENSOR_DATA;
  }
  if (id >= SNK_ID_STATUS_BASE + 1 && id <= SNK_ID_STATUS_BASE + SNK_NUM_BODIES) {
    *type = SNK_MSG_STATUS;
    return SNK_LEN_STATUS;
  }
  return SNK_ERR_ID;
}

static int16_t sext12(uint16_t v) {
  return (int16_t)((v & 0x800u) ? (int)(v & 0xFFFu) - 4096 : (int)(v & 0xFFFu));
}

int snk_decode(const snk_frame_t *f, snk_msg_t *out) {
  snk_msg_type_t type;
  int len = expected_len(f->id, &type);
  if (len < 0) return len;
  if (f->len != len) return SNK_ERR_LEN;
  const uint8_t *d = f->data;
  if (frame_crc(f->id, f->len, d) != d[len - 1]) return SNK_ERR_CRC;
  out->type = type;
  switch (type) {
    case SNK_MSG_ESTOP:
      if (d[0] > 1) return SNK_ERR_RANGE;
      out->u.estop.engage = d[0];
      out->u.estop.seq = d[1];
      return SNK_OK;
    case SNK_MSG_VALVE_CMD:
    case SNK_MSG_VALVE_STATE: {
      uint64_t packed = 0;
      for (int b = 0; b < 6; ++b) packed |= (uint64_t)d[b] << (8 * b);
      for (int i = 0; i < SNK_NUM_LINKS; ++i) {
        int16_t v = sext12((uint16_t)(packed >> (12 * i)));
        if (v > SNK_DUTY_MAX || v < -SNK_DUTY_MAX) return SNK_ERR_RANGE;
        out->u.valve.duty[i] = v;
      }
      out->u.valve.seq = d[6];
      return SNK_OK;
    }
    case SNK_MSG_SENSOR_CONFIG: {
      snk_sensor_config_t *c = &out->u.config;
      c->target = d[0];
      c->gain_sel = d[1] & 0x07u;
      c->hallconf = (uint8_t)(d[1] >> 4);
      c->res_x = d[2] & 3u;
      c->res_y = (d[2] >> 2) & 3u;
      c->res_z = (d[2] >> 4) & 3u;
      c->osr = d[3] & 3u;
      c->osr2 = (d[3] >> 2) & 3u;
      c->dig_filt = (d[3] >> 4) & 7u;
      c->burst_data_rate = d[4];
      c->seq = d[5];
      /* reserved bits must be zero */
      if ((d[1] & 0x08u) || (d[2] & 0xC0u) || (d[3] & 0x80u) || !config_in_range(c))
        return SNK_ERR_RANGE;
      return SNK_OK;
    }
    case SNK_MSG_SENSOR_DATA: {
      snk_sensor_data_t *s = &out->u.sensor;
      s->sensor = (uint8_t)(f->id - SNK_ID_SENSOR_BASE);
      s->x = (int16_t)get_u16(d + 0);
      s->y = (int16_t)get_u16(d + 2);
      s->z = (int16_t)get_u16(d + 4);
      s->seq = d[6] & (SNK_SENSOR_SEQ_MOD - 1);
      s->flags = d[6] & (SNK_SENSOR_FLAG_SATURATED | SNK_SENSOR_FLAG_STALE | SNK_SENSOR_FLAG_FAULT);
      return SNK_OK;
    }
    case SNK_MSG_STATUS: {
      snk_status_t *s = &out->u.status;
      if (d[0] & SNK_STATUS_RESERVED) return SNK_ERR_RANGE;
      s->body = (uint8_t)(f->id - SNK_ID_STATUS_BASE);
      s->flags = d[0];
      s->last_cmd_seq = d[1];
      s->bad_frames = get_u16(d + 2);
      s->err_count = get_u16(d + 4);
      s->seq = d[6];
      return SNK_OK;
    }
  }
  return SNK_ERR_ID;
}

int snk_udp_write_frames(const snk_frame_t *frames, size_t n, uint8_t *buf, size_t start,
                         size_t end) {
  if (n > SNK_UDP_MAX_FRAMES) return SNK_ERR_ARG;
  size_t pos = start;
  for (size_t i = 0; i < n; ++i) {
    const snk_frame_t *f = &frames[i];
    if (f->len < 1 || f->len > SNK_MAX_LEN || f->id > 0x7FF) return SNK_ERR_ARG;
    if (pos + 3u + f->len > end) return SNK_ERR_ARG;
    buf[pos++] = (uint8_t)(f->id & 0xFFu);
    buf[pos++] = (uint8_t)(f->id >> 8);
    buf[pos++] = f->len;
    memcpy(buf + pos, f->data, f->len);
    pos += f->len;
  }
  return (int)pos;
}

int snk_udp_pack(const snk_frame_t *frames, size_t n, uint8_t *buf, size_t cap) {
  if (n > SNK_UDP_MAX_FRAMES || cap < SNK_UDP_HEADER_LEN) return SNK_ERR_ARG;
  int pos = snk_udp_write_frames(frames, n, buf, SNK_UDP_HEADER_LEN, cap);
  if (pos < 0) return pos;
  buf[0] = SNK_UDP_MAGIC0;
  buf[1] = SNK_UDP_MAGIC1;
  buf[2] = SNK_UDP_VERSION;
  buf[3] = (uint8_t)n;
  return pos;
}

int snk_udp_parse_frames(const uint8_t *buf, size_t start, size_t end, size_t count,
                         snk_frame_t *frames, size_t cap) {
  if (count > SNK_UDP_MAX_FRAMES || count > cap) return SNK_ERR_FORMAT;
  size_t pos = start;
  for (size_t i = 0; i < count; ++i) {
    if (pos + 3u > end) return SNK_ERR_FORMAT;
    uint16_t id = (uint16_t)(buf[pos] | (buf[pos + 1] << 8));
    uint8_t len = buf[pos + 2];
    pos += 3;
    if (id > 0x7FF || len < 1 || len > SNK_MAX_LEN || pos + len > end) return SNK_ERR_FORMAT;
    frames[i].id = id;
    frames[i].len = len;
    memset(frames[i].data, 0, SNK_MAX_LEN);
    memcpy(frames[i].data, buf + pos, len);
    pos += len;
  }
  if (pos != end) return SNK_ERR_FORMAT; /* trailing bytes: corrupted count or length */
  return (int)count;
}

int snk_udp_unpack(const uint8_t *buf, size_t n, snk_frame_t *frames, size_t cap) {
  if (n < SNK_UDP_HEADER_LEN || buf[0] != SNK_UDP_MAGIC0 || buf[1] != SNK_UDP_MAGIC1 ||
      buf[2] != SNK_UDP_VERSION)
    return SNK_ERR_FORMAT;
  return snk_udp_parse_frames(buf, SNK_UDP_HEADER_LEN, n, buf[3], frames, cap);
}

int snk_seq_advances(uint8_t last, uint8_t seq) {
  uint8_t delta = (uint8_t)(seq - last);
  return delta >= 1 && delta <= 127;
}
