/*
 * libFuzzer target for the robot's session rules (runtime/udp_link.c, built by
 * tools/fuzz.sh with mbedTLS). The input is a sequence of records
 *   mode, dt_ms, len, payload[len]
 * each becoming one datagram received dt_ms after the previous one: raw bytes
 * (mode bit 0 clear), or, with bit 0 set, a datagram sealed with the link key
 * whose header fields come from the payload (epoch this boot's or not, one of
 * three host sessions, small freshness values, an echo near the robot's newest
 * freshness), so the MAC passes and the epoch / age / session / window rules
 * are reached. Checked on every step, besides no crash or sanitizer report:
 *   - the reply address moves only for a sealed datagram of this epoch that is
 *     now the session's high-water mark and whose echo is at most max_age old;
 *   - a HELLO answer goes out only for a sealed HELLO;
 *   - the robot's freshness never goes back.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "udp_link.h"

static const uint8_t kKey[SNK_AUTH_KEY_LEN] = {9, 8, 7, 6, 5, 4, 3, 2, 1, 0, 11, 12, 13, 14, 15, 16,
                                               17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32};
#define AGE 100u
#define EPOCH 0x1122334455667788ull

static struct {
  const uint8_t *data;
  size_t n, pos;
  uint32_t now;
  snk_udp_link_t *u;
  int sealed;             /* the datagram just read was sealed with the key */
  snk_auth_hdr_t hdr;     /* and had this header */
  uint64_t last_tx;
} F;

static uint32_t now_ms(void *ctx) {
  (void)ctx;
  return F.now;
}

static uint64_t get(const uint8_t *p, size_t n) {
  uint64_t v = 0;
  for (size_t i = 0; i < n && i < 8; ++i) v |= (uint64_t)p[i] << (8 * i);
  return v;
}

static int recv_cb(void *ctx, uint8_t *buf, size_t cap) {
  (void)ctx;
  if (F.pos + 3 > F.n) return SNK_DGRAM_NONE;
  uint8_t mode = F.data[F.pos], dt = F.data[F.pos + 1];
  size_t len = F.data[F.pos + 2];
  F.pos += 3;
  if (F.pos + len > F.n) len = F.n - F.pos;
  const uint8_t *p = F.data + F.pos;
  F.pos += len;
  F.now += dt;
  F.sealed = 0;
  if (!(mode & 1)) {
    size_t m = len < cap ? len : cap;
    memcpy(buf, p, m);
    return (int)m;
  }
  uint8_t b[16] = {0};
  memcpy(b, p, len < sizeof(b) ? len : sizeof(b));
  snk_auth_hdr_t h;
  h.sender = SNK_SENDER_HOST;
  h.flags = (uint8_t)(b[0] & SNK_AUTH_FLAGS_HOST);
  h.epoch = (b[1] & 3) ? EPOCH : get(b + 2, 2); /* mostly this boot's */
  h.session = (uint64_t)(b[4] % 4);               /* 0 (malformed) or one of three */
  h.freshness = 1 + get(b + 5, 1) + (get(b + 6, 1) << 3);
  uint64_t back = get(b + 7, 1);
  h.echo = (b[8] & 1) ? (F.u->tx_freshness > back ? F.u->tx_freshness - back : 0)
                      : (F.u->tx_freshness - (get(b + 9, 2) << SNK_AUTH_TIME_SHIFT));
  snk_frame_t fr[2];
  size_t nf = (h.flags & SNK_AUTH_FLAG_HELLO) ? 0 : (size_t)(b[11] % 3);
  for (size_t i = 0; i < nf; ++i) {
    snk_valve_t v = {{(int16_t)(b[12] % 200), 0, 0, 0}, b[13 + i]};
    snk_encode_valve_cmd(&v, &fr[i]);
  }
  int n = snk_auth_pack(kKey, &h, fr, nf, buf, cap);
  if (n < 0) return 0;
  F.sealed = 1;
  F.hdr = h;
  return n;
}

static void keep_cb(void *ctx) {
  (void)ctx;
  snk_udp_link_t *u = F.u;
  uint64_t sent_ms = F.hdr.echo >> SNK_AUTH_TIME_SHIFT;
  if (!F.sealed || (F.hdr.flags & SNK_AUTH_FLAG_HELLO) || F.hdr.epoch != u->epoch ||
      F.hdr.session != u->session || F.hdr.freshness != u->replay.high || F.hdr.echo == 0 ||
      F.hdr.echo > u->tx_freshness || sent_ms > u->uptime_ms || u->uptime_ms - sent_ms > AGE)
    abort();
}

static int send_cb(void *ctx, const uint8_t *buf, size_t n) {
  (void)ctx;
  (void)buf;
  (void)n;
  return 0;
}

static int reply_cb(void *ctx, const uint8_t *buf, size_t n) {
  (void)ctx;
  if (!F.sealed || !(F.hdr.flags & SNK_AUTH_FLAG_HELLO)) abort();
  snk_frame_t fr[1];
  snk_auth_hdr_t h;
  if (snk_auth_unpack(kKey, SNK_SENDER_ROBOT, buf, n, fr, 1, &h) != 0 || h.echo != F.hdr.freshness ||
      h.epoch != EPOCH)
    abort();
  return 0;
}

static int rng_fill(void *ctx, uint8_t *buf, size_t n) {
  (void)ctx;
  for (size_t i = 0; i < n; ++i) buf[i] = (uint8_t)(EPOCH >> (8 * (i % 8)));
  return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  static snk_udp_link_t u;
  memset(&F, 0, sizeof(F));
  F.data = data;
  F.n = size;
  F.now = 1000;
  F.u = &u;
  snk_clock_t clock = {NULL, now_ms, NULL, NULL};
  snk_dgram_t sock = {NULL, recv_cb, keep_cb, send_cb, reply_cb};
  snk_rng_t rng = {NULL, rng_fill};
  snk_udp_link_init(&u, &sock, kKey, &clock, AGE);
  if (snk_udp_link_begin(&u, &rng) != 0) abort();
  for (int pass = 0; pass < 64 && F.pos < F.n; ++pass) {
    snk_frame_t f;
    while (u.link.recv(u.link.ctx, &f) == 1) {
      snk_msg_t m;
      (void)snk_decode(&f, &m);
    }
    /* a report now and then: the robot's freshness moves on */
    snk_frame_t st;
    snk_status_t s = {1, 0, 0, 0, 0, (uint8_t)pass};
    snk_encode_status(&s, &st);
    u.link.send(u.link.ctx, &st);
    snk_udp_link_flush(&u);
    if (u.tx_freshness < F.last_tx) abort();
    F.last_tx = u.tx_freshness;
  }
  return 0;
}
