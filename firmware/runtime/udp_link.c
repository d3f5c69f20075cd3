#include "udp_link.h"

#include <string.h>

/* Decode one datagram into u->rx; returns the record count or a negative code. */
static int unpack(snk_udp_link_t *u, const uint8_t *buf, size_t n, uint64_t *fresh) {
  if (!u->authenticated) {
    *fresh = 0;
    return snk_udp_unpack(buf, n, u->rx, SNK_UDP_MAX_FRAMES);
  }
  uint64_t echo;
  int count = snk_auth_unpack(u->key, SNK_SENDER_HOST, buf, n, u->rx, SNK_UDP_MAX_FRAMES, fresh,
                              &echo);
  if (count >= 0 && snk_replay_check(&u->replay, *fresh) != SNK_OK) return SNK_ERR_REPLAY;
  return count;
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
    uint64_t fresh = 0;
    int count = n == 0 ? 0 : unpack(u, buf, (size_t)n, &fresh);
    if (count < 0) {
      if (count == SNK_ERR_MAC) ++u->unauthenticated;
      else if (count == SNK_ERR_REPLAY) ++u->replayed;
      else ++u->malformed;
      ++skipped;
      continue;
    }
    /* authentic and fresh (or insecure): its freshness is used up; a non-empty
     * one makes its sender the reply address */
    if (u->authenticated) snk_replay_accept(&u->replay, fresh);
    if (count == 0) {
      ++u->empty;
      ++skipped;
      continue;
    }
    if (u->sock->keep_sender) u->sock->keep_sender(u->sock->ctx);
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
  if (u->authenticated)
    n = snk_auth_pack(u->key, SNK_SENDER_ROBOT, ++u->tx_freshness, u->replay.high, u->tx, u->tx_n,
                      buf, sizeof(buf));
  else
    n = snk_udp_pack(u->tx, u->tx_n, buf, sizeof(buf));
  u->tx_n = 0;
  if (n < 0) return n;
  if (u->sock->send(u->sock->ctx, buf, (size_t)n) != 0) {
    ++u->sock_errors;
    return -1;
  }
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
                       uint64_t floor) {
  memset(u, 0, sizeof(*u));
  u->sock = sock;
  if (key) {
    u->authenticated = 1;
    memcpy(u->key, key, SNK_AUTH_KEY_LEN);
  }
  snk_replay_init(&u->replay, floor);
  u->link.ctx = u;
  u->link.send = udp_send;
  u->link.recv = udp_recv;
  u->link.flush = udp_flush;
}
