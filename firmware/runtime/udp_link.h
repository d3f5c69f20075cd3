/*
 * Frame link over a datagram socket (the head's Wi-Fi uplink): presents a
 * snk_dgram_t as a snk_link_t. recv hands out the frames of the queued
 * datagrams one by one and reads the next datagram when the current one is
 * used up; empty and malformed datagrams are counted and skipped inside the
 * same call, so they neither end the caller's drain pass nor hide the valid
 * datagrams queued behind them (at most SNK_UDP_SKIP_MAX are skipped per call
 * so a flood of junk cannot hold the loop). Frames are not CRC-checked here:
 * the node decodes each. send puts one frame per datagram (the batched packer
 * is issue 17).
 */
#ifndef SNAKE_FIRMWARE_UDP_LINK_H
#define SNAKE_FIRMWARE_UDP_LINK_H

#include "hal.h"
#include "protocol.h"

#ifdef __cplusplus
extern "C" {
#endif

/* lwIP's UDP receive mailbox holds 6 datagrams by default
 * (CONFIG_LWIP_UDP_RECVMBOX_SIZE); 16 skips per call drain it several times over. */
#define SNK_UDP_SKIP_MAX 16

typedef struct {
  const snk_dgram_t *sock;
  snk_frame_t rx[SNK_UDP_MAX_FRAMES];
  int rx_n, rx_i;
  snk_link_t link; /* the frame link to hand to the node */
  /* counters */
  uint32_t datagrams;    /* well-formed, non-empty datagrams read */
  uint32_t empty;        /* zero-length or zero-record datagrams */
  uint32_t malformed;    /* rejected by snk_udp_unpack */
  uint32_t sock_errors;  /* recv/send errors of the socket */
} snk_udp_link_t;

void snk_udp_link_init(snk_udp_link_t *u, const snk_dgram_t *sock);

#ifdef __cplusplus
}
#endif

#endif /* SNAKE_FIRMWARE_UDP_LINK_H */
