#include "udp_link.h"

#include <string.h>

/* Robot uptime in ms (64 bit: the HAL's 32-bit clock wraps after 49 days). */
static uint64_t uptime(snk_udp_link_t *u) {
  uint32_t t = u->clock->now_ms(u->clock->ctx);
  u->uptime_ms += (uint32_t)(t - u->clock_last);
  u->clock_last = t;
  return u->uptime_ms;
}

static uint64_t next_freshness(snk_udp_link_t *u) {
  uint64_t t = uptime(u) << SNK_AUTH_TIME_SHIFT;
  u->tx_freshness = t > u->tx_freshness ? t : u->tx_freshness + 1;
  return u->tx_freshness;
}

static int session_active(const snk_udp_link_t *u, uint64_t now) {
  return u->session != 0 && now - u->host_heard_ms <= SNK_AUTH_SESSION_IDLE_MS;
}

/* A HELLO: one record-less answer to its sender, rate-limited; no state change. */
static void answer_hello(snk_udp_link_t *u, const snk_auth_hdr_t *h) {
  uint64_t now = uptime(u);
  if (u->hello_answered && now - u->hello_ms < SNK_AUTH_HELLO_MIN_MS) {
    ++u->hellos_limited;
    return;
  }
  if (!u->sock->reply) return;
  /* the answer also reports refusals since the last datagram: a host whose every
   * command expires learns why even when the robot has no reply address */
  snk_auth_hdr_t r = {SNK_SENDER_ROBOT, (uint8_t)(SNK_AUTH_FLAG_HELLO | u->tx_flags), u->epoch,
                      session_active(u, now) ? u->session : 0, next_freshness(u), h->freshness};
  uint8_t buf[SNK_AUTH_HEADER_LEN + SNK_AUTH_MAC_LEN];
  int n = snk_auth_pack(u->key, &r, NULL, 0, buf, sizeof(buf));
  if (n < 0) return;
  u->hello_answered = 1;
  u->hello_ms = now;
  if (u->sock->reply(u->sock->ctx, buf, (size_t)n) != 0) {
    ++u->sock_errors;
    return;
  }
  u->tx_flags = 0;
  ++u->hellos;
  ++u->sent;
}

/* The rules of secoc.h for one authentic host datagram: SNK_OK (and whether it
 * raised the high-water mark) or the refusal. */
static int admit(snk_udp_link_t *u, const snk_auth_hdr_t *h, int *advances) {
  if (h->epoch != u->epoch) return SNK_ERR_STALE;
  uint64_t now = uptime(u);
  uint64_t sent_ms = h->echo >> SNK_AUTH_TIME_SHIFT;
  if (h->echo == 0 || h->echo > u->tx_freshness || sent_ms > now || now - sent_ms > u->max_age_ms) {
    u->tx_flags |= SNK_AUTH_FLAG_STALE;
    return SNK_ERR_STALE;
  }
  if (h->session == 0) return SNK_ERR_FORMAT;
  if (h->session != u->session) {
    if (session_active(u, now) && !(h->flags & SNK_AUTH_FLAG_TAKEOVER)) {
      u->tx_flags |= SNK_AUTH_FLAG_BUSY;
      return SNK_ERR_BUSY;
    }
    if (u->session != 0) ++u->takeovers;
    u->session = h->session; /* a fresh datagram of the new session: its window starts empty */
    snk_replay_init(&u->replay, 0);
  }
  if (snk_replay_check(&u->replay, h->freshness) != SNK_OK) return SNK_ERR_REPLAY;
  *advances = h->freshness > u->replay.high;
  snk_replay_accept(&u->replay, h->freshness);
  u->host_heard_ms = now;
  return SNK_OK;
}

/* Decode one datagram into u->rx; returns the record count or a negative code. */
static int unpack(snk_udp_link_t *u, const uint8_t *buf, size_t n, int *advances) {
  if (!u->authenticated) {
    *advances = 1;
    return snk_udp_unpack(buf, n, u->rx, SNK_UDP_MAX_FRAMES);
  }
  snk_auth_hdr_t h;
  int count = snk_auth_unpack(u->key, SNK_SENDER_HOST, buf, n, u->rx, SNK_UDP_MAX_FRAMES, &h);
  if (count < 0) return count;
  if (u->epoch == 0) return SNK_ERR_STALE; /* not begun: no session to belong to */
  if (h.flags & SNK_AUTH_FLAG_HELLO) {
    if (count != 0 || h.session == 0) return SNK_ERR_FORMAT;
    answer_hello(u, &h);
    *advances = -1; /* not a session datagram: counted in hellos */
    return 0;
  }
  int rc = admit(u, &h, advances);
  return rc < 0 ? rc : count;
}

static int udp_recv(void *ctx, snk_frame_t *f) {
  snk_udp_link_t *u = (snk_udp_link_t *)ctx;
  for (int skipped = 0; u->rx_i >= u->rx_n; ) {
    if (skipped >= SNK_UDP_SKIP_MAX) return 0; /* the rest waits for the next pass */
    /* one spare byte: a datagram longer than the protocol allows arrives
     * truncated to the maximum + 1 and fails the unpacker's length check */
    uint8_t buf[SNK_AUTH_MAX_LEN + 1];
    int n = u->sock->recv(u->sock->ctx, buf, sizeof(buf));
    if (n == SNK_DGRAM_NONE) return 0;
    if (n < 0) {
      ++u->sock_errors;
      return n;
    }
    int advances = 0;
    int count = n == 0 ? 0 : unpack(u, buf, (size_t)n, &advances);
    if (count < 0) {
      if (count == SNK_ERR_MAC) ++u->unauthenticated;
      else if (count == SNK_ERR_REPLAY) ++u->replayed;
      else if (count == SNK_ERR_STALE) ++u->stale;
      else if (count == SNK_ERR_BUSY) ++u->busy;
      else ++u->malformed;
      ++skipped;
      continue;
    }
    if (count == 0) {
      if (advances >= 0) ++u->empty;
      ++skipped;
      continue;
    }
    /* only the newest datagram of the session may say where replies go */
    if (advances && u->sock->keep_sender) {
      u->sock->keep_sender(u->sock->ctx);
      ++u->addr_moves;
    }
    ++u->datagrams;
    u->rx_n = count;
    u->rx_i = 0;
  }
  *f = u->rx[u->rx_i++];
  return 1;
}

int snk_udp_link_flush(snk_udp_link_t *u) {
  if (u->tx_n == 0) return 0;
  uint8_t buf[SNK_AUTH_MAX_LEN];
  int n;
  if (u->authenticated) {
    snk_auth_hdr_t h = {SNK_SENDER_ROBOT, u->tx_flags, u->epoch, u->session, next_freshness(u),
                        u->replay.high};
    n = u->epoch ? snk_auth_pack(u->key, &h, u->tx, u->tx_n, buf, sizeof(buf)) : SNK_ERR_ARG;
  } else {
    n = snk_udp_pack(u->tx, u->tx_n, buf, sizeof(buf));
  }
  u->tx_n = 0;
  if (n < 0) return n;
  if (u->sock->send(u->sock->ctx, buf, (size_t)n) != 0) {
    ++u->sock_errors;
    return -1;
  }
  u->tx_flags = 0; /* reported (a report with no reply address yet reports nothing) */
  ++u->sent;
  return 0;
}

static int udp_send(void *ctx, const snk_frame_t *f) {
  snk_udp_link_t *u = (snk_udp_link_t *)ctx;
  if (f->len < 1 || f->len > SNK_MAX_LEN || f->id > 0x7FF) return SNK_ERR_ARG;
  u->tx[u->tx_n++] = *f;
  if (u->tx_n == SNK_UDP_MAX_FRAMES) return snk_udp_link_flush(u);
  return 0;
}

static int udp_flush(void *ctx) { return snk_udp_link_flush((snk_udp_link_t *)ctx); }

void snk_udp_link_init(snk_udp_link_t *u, const snk_dgram_t *sock, const uint8_t *key,
                       const snk_clock_t *clock, uint32_t max_age_ms) {
  memset(u, 0, sizeof(*u));
  u->sock = sock;
  u->clock = clock;
  u->max_age_ms = max_age_ms;
  if (key) {
    u->authenticated = 1;
    memcpy(u->key, key, SNK_AUTH_KEY_LEN);
  }
  u->clock_last = clock->now_ms(clock->ctx);
  u->uptime_ms = 1; /* robot freshness is never 0 */
  snk_replay_init(&u->replay, 0);
  u->link.ctx = u;
  u->link.send = udp_send;
  u->link.recv = udp_recv;
  u->link.flush = udp_flush;
}

int snk_udp_link_begin(snk_udp_link_t *u, const snk_rng_t *rng) {
  /* a zero draw would read as "no epoch": draw again (a working source never
   * gives zero twice in a row in practice) */
  for (int attempt = 0; attempt < 4; ++attempt) {
    uint8_t b[8];
    if (rng->fill(rng->ctx, b, sizeof(b)) != 0) return -1;
    uint64_t e = 0;
    for (int i = 0; i < 8; ++i) e |= (uint64_t)b[i] << (8 * i);
    if (e != 0) {
      u->epoch = e;
      u->session = 0;
      snk_replay_init(&u->replay, 0);
      return 0;
    }
  }
  return -1;
}
