/*
 * snake robot wire protocol: the ONE definition shared by the ESP32 firmware
 * (firmware/) and the host (python/snake/hw/protocol.py mirrors these numbers;
 * tests/python/test_hw_protocol.py parses this header and checks every SNK_
 * constant, and firmware/common/snake.dbc describes the same frames for CAN tools).
 *
 * Transport-independent frames
 * ----------------------------
 * Every message is a classic-CAN-sized frame: an 11-bit identifier and 1..8
 * payload bytes. All multi-byte fields are little-endian integers (raw counts,
 * per-mille duty); no floats ever go on the wire. The last payload byte is an
 * end-to-end CRC-8 (on top of CAN's own CRC-15 or UDP's checksum):
 *
 *     crc = CRC-8/AUTOSAR( id_lo, id_hi, len, data[0 .. len-2] )
 *
 * CRC-8/AUTOSAR: poly 0x2F, init 0xFF, no reflection, xorout 0xFF (check value
 * of "123456789" is 0xDF). Covering the id and the length means a frame whose
 * id or length was corrupted is rejected too. Over the 80 covered bits the
 * polynomial 0x2F has Hamming distance 4, so every 1-, 2- and 3-bit error is
 * detected. Every frame type also carries a sequence counter.
 *
 * CAN identifiers (lower id = higher bus priority):
 *     0x000  ESTOP          host/any -> all  : engage (latched) / release
 *     0x010  VALVE_CMD      host -> head      : signed duty per link
 *     0x020  SENSOR_CONFIG  host -> sensor nodes : MLX90393 configuration
 *     0x090  VALVE_STATE    head -> host      : duty actually applied
 *     0x100+i SENSOR_DATA   node -> head/host : sensor i (i = 0..11)
 *     0x180+b STATUS        body b -> all     : heartbeat (b = 1..5, B1 = head)
 *
 * UDP transport (the paper's WiFi link)
 * -------------------------------------
 * Port SNK_UDP_PORT. On the robot every datagram is authenticated (secoc.h,
 * layout SNK_UDP_VERSION_AUTH 4: per-boot epoch, host session, freshness and an
 * echo that makes commands expire after the vent timeout); the frames inside
 * are the ones below, unchanged. The plain layout below is the insecure one of
 * local simulators.
 * A datagram is a 4-byte header 'S' 'K' SNK_UDP_VERSION count, followed by
 * `count` records  id_lo id_hi len data[len]  (the same frames as on CAN).
 *
 * Sensor indexing (the order used by the core): index = side*6 + pos with side
 * 0 = left, 1 = right and pos 0..5 = [B1 sensor 1, B1 sensor 2, B2, B3, B4, B5].
 */
#ifndef SNAKE_FIRMWARE_PROTOCOL_H
#define SNAKE_FIRMWARE_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---- robot geometry ---- */
#define SNK_NUM_LINKS 4          /* soft links L1..L4, each a left and a right chamber */
#define SNK_NUM_BODIES 5         /* rigid bodies B1 (head) .. B5 (tail) */
#define SNK_NUM_SENSORS 12       /* MLX90393 tactile sensors */
#define SNK_SENSORS_PER_SIDE 6   /* [B1 s1, B1 s2, B2, B3, B4, B5] */

/* ---- CAN identifiers (11-bit standard frames) ---- */
#define SNK_ID_ESTOP 0x000
#define SNK_ID_VALVE_CMD 0x010
#define SNK_ID_SENSOR_CONFIG 0x020
#define SNK_ID_VALVE_STATE 0x090
#define SNK_ID_SENSOR_BASE 0x100 /* + sensor index 0..11 */
#define SNK_ID_STATUS_BASE 0x180 /* + body number 1..5 */

/* ---- payload lengths (bytes, CRC included) ---- */
#define SNK_LEN_ESTOP 3
#define SNK_LEN_VALVE 8 /* VALVE_CMD and VALVE_STATE */
#define SNK_LEN_SENSOR_CONFIG 7
#define SNK_LEN_SENSOR_DATA 8
#define SNK_LEN_STATUS 8
#define SNK_MAX_LEN 8

/* ---- field ranges ---- */
#define SNK_DUTY_MAX 1000 /* per-mille; +duty = left chamber, -duty = right, 0 = vent */
#define SNK_SENSOR_SEQ_MOD 32 /* SENSOR_DATA carries a 5-bit sequence counter */
#define SNK_CONFIG_TARGET_ALL 0xFF

/* SENSOR_DATA byte 6: bits 0..4 sequence, then these flags */
#define SNK_SENSOR_FLAG_SATURATED 0x20 /* an axis was beyond the chip's usable range: that
                                          axis reads the range limit, not the field */
#define SNK_SENSOR_FLAG_STALE 0x40 /* no fresh sample since the last frame (value repeated) */
#define SNK_SENSOR_FLAG_FAULT 0x80 /* sensor failed (I2C/status error); x,y,z are 0 */

/* STATUS byte 0 flags */
#define SNK_STATUS_SAFE 0x01        /* outputs are in the safe (vent) state */
#define SNK_STATUS_WDT_TRIPPED 0x02 /* valve-command watchdog expired (latched until next cmd) */
#define SNK_STATUS_ESTOP 0x04       /* emergency stop latched */
#define SNK_STATUS_BUS_OFF 0x08     /* CAN bus-off seen since boot */
#define SNK_STATUS_SENSOR_FAULT 0x10 /* at least one local sensor faulted on the last read */
#define SNK_STATUS_CONFIG_REJECTED 0x20 /* last SENSOR_CONFIG was rejected (forbidden combo) */
#define SNK_STATUS_BUS_PASSIVE 0x40 /* CAN error-passive seen since boot */
#define SNK_STATUS_RESERVED 0x80    /* must be zero */

/* ---- UDP framing ---- */
#define SNK_UDP_PORT 9750 /* the head's port (Kconfig SNAKE_UDP_PORT default) */
#define SNK_UDP_MAGIC0 0x53 /* 'S' */
#define SNK_UDP_MAGIC1 0x4B /* 'K' */
#define SNK_UDP_VERSION 2 /* 2: SENSOR_DATA 5-bit seq + SATURATED flag */
#define SNK_UDP_HEADER_LEN 4
#define SNK_UDP_MAX_FRAMES 32
#define SNK_UDP_MAX_LEN (SNK_UDP_HEADER_LEN + SNK_UDP_MAX_FRAMES * (3 + SNK_MAX_LEN))

/* ---- CRC ---- */
#define SNK_CRC8_POLY 0x2F
#define SNK_CRC8_INIT 0xFF
#define SNK_CRC8_XOROUT 0xFF

/* ---- result codes (negative = frame rejected) ---- */
#define SNK_OK 0
#define SNK_ERR_ID (-1)      /* unknown identifier */
#define SNK_ERR_LEN (-2)     /* wrong length for the identifier */
#define SNK_ERR_CRC (-3)     /* end-to-end CRC mismatch */
#define SNK_ERR_RANGE (-4)   /* a field outside its documented range / reserved bit set */
#define SNK_ERR_ARG (-5)     /* encoder given an out-of-range value or buffer too small */
#define SNK_ERR_FORMAT (-6)  /* UDP datagram malformed */

typedef struct {
  uint16_t id;
  uint8_t len;
  uint8_t data[SNK_MAX_LEN];
} snk_frame_t;

typedef enum {
  SNK_MSG_ESTOP = 1,
  SNK_MSG_VALVE_CMD = 2,
  SNK_MSG_SENSOR_CONFIG = 3,
  SNK_MSG_VALVE_STATE = 4,
  SNK_MSG_SENSOR_DATA = 5,
  SNK_MSG_STATUS = 6
} snk_msg_type_t;

typedef struct {
  uint8_t engage; /* 1 = stop and latch, 0 = release */
  uint8_t seq;
} snk_estop_t;

/* VALVE_CMD / VALVE_STATE: duty[i] in per-mille for link i (L1..L4), packed as
 * 12-bit two's complement at bits 12*i..12*i+11 of bytes 0..5; byte 6 = seq. */
typedef struct {
  int16_t duty[SNK_NUM_LINKS];
  uint8_t seq;
} snk_valve_t;

/* SENSOR_CONFIG: MLX90393 register fields (datasheet §16.2 register map).
 * b0 target body (1..5 or 0xFF), b1 gain_sel | hallconf<<4,
 * b2 res_x | res_y<<2 | res_z<<4, b3 osr | osr2<<2 | dig_filt<<4,
 * b4 burst_data_rate (6 bit, x20 ms), b5 seq, b6 crc. */
typedef struct {
  uint8_t target;
  uint8_t gain_sel;  /* 0..7 */
  uint8_t hallconf;  /* 0..15 */
  uint8_t res_x, res_y, res_z; /* 0..3 */
  uint8_t osr;       /* 0..3 */
  uint8_t osr2;      /* 0..3 */
  uint8_t dig_filt;  /* 0..7 */
  uint8_t burst_data_rate; /* 0..63 */
  uint8_t seq;
} snk_sensor_config_t;

/* SENSOR_DATA: signed raw counts relative to zero field (the node removes the
 * RES=2/3 unsigned offsets and clips to the usable range, flagging SATURATED),
 * b0..5 x,y,z int16 LE, b6 seq(5 bit)|flags, b7 crc. */
typedef struct {
  uint8_t sensor; /* 0..11, from the identifier */
  int16_t x, y, z;
  uint8_t seq;    /* 0..31 */
  uint8_t flags;  /* SNK_SENSOR_FLAG_* */
} snk_sensor_data_t;

/* STATUS: b0 flags, b1 last accepted VALVE_CMD seq (head, body 1) or, from a
 * sensor node (bodies 2..5), the fingerprint of its active MLX90393
 * configuration (snk_sensor_config_fingerprint), b2..3 bad frames (u16),
 * b4..5 error counter (u16: I2C errors on sensor nodes, watchdog trips on the
 * head), b6 seq, b7 crc. */
typedef struct {
  uint8_t body; /* 1..5, from the identifier */
  uint8_t flags;
  uint8_t last_cmd_seq;
  uint16_t bad_frames;
  uint16_t err_count;
  uint8_t seq;
} snk_status_t;

typedef struct {
  snk_msg_type_t type;
  union {
    snk_estop_t estop;
    snk_valve_t valve; /* VALVE_CMD and VALVE_STATE */
    snk_sensor_config_t config;
    snk_sensor_data_t sensor;
    snk_status_t status;
  } u;
} snk_msg_t;

/* CRC-8/AUTOSAR over n bytes, starting from SNK_CRC8_INIT, with the final xor. */
uint8_t snk_crc8(const uint8_t *buf, size_t n);

/* Fingerprint of a sensor configuration: CRC-8 of SENSOR_CONFIG bytes b1..b4
 * (the register fields; target and seq excluded). Sensor nodes report it in
 * STATUS b1 so the host can check what every node runs. */
uint8_t snk_sensor_config_fingerprint(const snk_sensor_config_t *c);

/* Encoders: fill *out (id, len, data incl. CRC). Return SNK_OK or SNK_ERR_ARG. */
int snk_encode_estop(const snk_estop_t *m, snk_frame_t *out);
int snk_encode_valve_cmd(const snk_valve_t *m, snk_frame_t *out);
int snk_encode_valve_state(const snk_valve_t *m, snk_frame_t *out);
int snk_encode_sensor_config(const snk_sensor_config_t *m, snk_frame_t *out);
int snk_encode_sensor_data(const snk_sensor_data_t *m, snk_frame_t *out);
int snk_encode_status(const snk_status_t *m, snk_frame_t *out);
int snk_encode(const snk_msg_t *m, snk_frame_t *out);

/* Decode any frame: SNK_OK and *out filled, or a negative SNK_ERR_* (never
 * reads past f->data[SNK_MAX_LEN-1]; len > 8 is rejected). */
int snk_decode(const snk_frame_t *f, snk_msg_t *out);

/* UDP datagrams. pack returns the datagram length or SNK_ERR_ARG; unpack
 * returns the number of records (frames not yet CRC-checked: decode each) or
 * SNK_ERR_FORMAT. */
int snk_udp_pack(const snk_frame_t *frames, size_t n, uint8_t *buf, size_t cap);
int snk_udp_unpack(const uint8_t *buf, size_t n, snk_frame_t *frames, size_t cap);
/* Write the frame list of a datagram: n frames (id u16 LE, len u8, data) from buf[start],
 * none past buf[end]; at most SNK_UDP_MAX_FRAMES, each 1..SNK_MAX_LEN bytes, id <= 0x7FF.
 * Returns the end position or SNK_ERR_ARG. Shared by snk_udp_pack and secoc.h. */
int snk_udp_write_frames(const snk_frame_t *frames, size_t n, uint8_t *buf, size_t start,
                         size_t end);
/* The frame list of a datagram: `count` frames (id u16 LE, len u8, data) from buf[start]
 * to exactly buf[end]; at most min(cap, SNK_UDP_MAX_FRAMES). Returns count or
 * SNK_ERR_FORMAT. Shared by snk_udp_unpack and the authenticated datagrams (secoc.h). */
int snk_udp_parse_frames(const uint8_t *buf, size_t start, size_t end, size_t count,
                         snk_frame_t *frames, size_t cap);

/* 8-bit sequence counter "advancing": (seq - last) mod 256 in 1..127. */
int snk_seq_advances(uint8_t last, uint8_t seq);

#ifdef __cplusplus
}
#endif

#endif /* SNAKE_FIRMWARE_PROTOCOL_H */
