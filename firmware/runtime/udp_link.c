#include "udp_link.h"

#include <string.h>

static int udp_recv(void *ctx, snk_frame_t *f) {
  snk_udp_link_t *u = (snk_udp_link_t *)ctx;
  for (int skipped = 0; u->rx_i >= u->rx_n; ) {
    if (skipped >= SNK_UDP_SKIP_MAX) return 0; /* the rest waits for the next pass */
    /* one spare byte: a datagram longer than the protocol allows arrives
     * truncated to SNK_UDP_MAX_LEN + 1 and fails the unpacker's length check */
    uint8_t buf[SNK_UDP_MAX_LEN + 1];
    int n = u->sock->recv(u->sock->ctx, buf, sizeof(buf));
    if (n == SNK_DGRAM_NONE) return 0;
    if (n < 0) {
      ++u->sock_errors;
      return n;
    }
    int count = n == 0 ? 0 : snk_udp_unpack(buf, (size_t)n, u->rx, SNK_UDP_MAX_FRAMES);
    if (count < 0) {
      ++u->malformed;
      ++skipped;
      continue;
    }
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

static int udp_send(void *ctx, const snk_frame_t *f) {
  snk_udp_link_t *u = (snk_udp_link_t *)ctx;
  uint8_t buf[SNK_UDP_HEADER_LEN + 3 + SNK_MAX_LEN];
  int n = snk_udp_pack(f, 1, buf, sizeof(buf));
  if (n < 0) return n;
  if (u->sock->send(u->sock->ctx, buf, (size_t)n) != 0) {
    ++u->sock_errors;
    return -1;
  }
  return 0;
}

void snk_udp_link_init(snk_udp_link_t *u, const snk_dgram_t *sock) {
  memset(u, 0, sizeof(*u));
  u->sock = sock;
  u->link.ctx = u;
  u->link.send = udp_send;
  u->link.recv = udp_recv;
}
