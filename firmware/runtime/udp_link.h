/*
 * Frame link over a datagram socket (the head's Wi-Fi uplink): presents a
 * snk_dgram_t as a snk_link_t, with the batched packer/unpacker of the UDP
 * transport (the ESP32 glue and the UDP firmware simulator both use it).
 *
 * recv hands out the frames of the queued datagrams one by one and reads the
 * next datagram when the current one is used up; empty, malformed,
 * unauthenticated, replayed, expired and other sessions' datagrams are counted
 * and skipped inside the same call, so they neither end the caller's drain
 * pass nor hide the valid datagrams queued behind them (at most
 * SNK_UDP_SKIP_MAX are skipped per call so a flood of junk cannot hold the
 * loop). Frames are not CRC-checked here: the node decodes each.
 *
 * With a key (the robot always has one) the rules of common/secoc.h apply:
 * nothing is accepted before snk_udp_link_begin drew this boot's epoch; a
 * HELLO is answered to its sender; a host datagram is applied only when it is
 * of this epoch, echoes a robot freshness at most `max_age_ms` old, belongs
 * to the session served (or takes it over) and is new in that session's
 * window; only one that raises the window's high-water mark moves the reply
 * address. Without a key (host simulators run with --insecure) plain
 * datagrams are accepted and sent instead.
 *
 * send queues frames; flush (or a full batch of SNK_UDP_MAX_FRAMES) sends them
 * as one datagram, so one head report is one datagram.
 */
#ifndef SNAKE_FIRMWARE_UDP_LINK_H
#define SNAKE_FIRMWARE_UDP_LINK_H

#include "hal.h"
#include "protocol.h"
#include "secoc.h"

#ifdef __cplusplus
extern "C" {
#endif

/* lwIP's UDP receive mailbox holds 6 datagrams by default
 * (CONFIG_LWIP_UDP_RECVMBOX_SIZE); 16 skips per call drain it several times over. */
#define SNK_UDP_SKIP_MAX 16

typedef struct {
  const snk_dgram_t *sock;
  const snk_clock_t *clock;
  int authenticated;               /* 1: key set, only authenticated datagrams */
  uint8_t key[SNK_AUTH_KEY_LEN];
  uint32_t max_age_ms;             /* a host datagram echoing an older robot one expired */
  uint64_t epoch;                  /* this boot's session (0: not begun, nothing accepted) */
  uint64_t session;                /* host session served (0: none) */
  snk_replay_t replay;             /* that session's freshness window */
  uint64_t tx_freshness;           /* last freshness sent */
  uint64_t uptime_ms;              /* 64-bit extension of the HAL clock */
  uint32_t clock_last;
  uint64_t host_heard_ms;          /* uptime of the last accepted host datagram */
  uint64_t hello_ms;               /* uptime of the last HELLO answer */
  uint8_t hello_answered;
  uint8_t tx_flags;                /* STALE / BUSY refusals since the last datagram sent */
  snk_frame_t rx[SNK_UDP_MAX_FRAMES];
  int rx_n, rx_i;
  snk_frame_t tx[SNK_UDP_MAX_FRAMES];
  size_t tx_n;
  snk_link_t link; /* the frame link to hand to the node */
  /* counters */
  uint32_t datagrams;    /* accepted, non-empty datagrams read */
  uint32_t empty;        /* zero-length or zero-record datagrams */
  uint32_t malformed;    /* rejected by the unpacker (format) */
  uint32_t unauthenticated; /* bad MAC, wrong sender, or plain datagram when a key is set */
  uint32_t replayed;     /* authenticated but not fresh (duplicate, too old for the window) */
  uint32_t stale;        /* authenticated, but another epoch or an expired echo */
  uint32_t busy;         /* authenticated and fresh, but another host session's */
  uint32_t takeovers;    /* sessions replaced (TAKEOVER flag or the served one idle) */
  uint32_t hellos;       /* HELLOs answered */
  uint32_t hellos_limited; /* HELLOs not answered: within SNK_AUTH_HELLO_MIN_MS of the last */
  uint32_t addr_moves;   /* datagrams that set the reply address */
  uint32_t sent;         /* datagrams sent */
  uint32_t sock_errors;  /* recv/send errors of the socket */
} snk_udp_link_t;

/* key: SNK_AUTH_KEY_LEN bytes, or NULL for plain datagrams (host simulators
 * only). clock: the robot's monotonic clock. max_age_ms: the vent timeout. */
void snk_udp_link_init(snk_udp_link_t *u, const snk_dgram_t *sock, const uint8_t *key,
                       const snk_clock_t *clock, uint32_t max_age_ms);

/* Draw this boot's epoch (nonzero) from `rng` and start accepting host
 * datagrams; 0, or negative when the source failed (nothing is accepted). */
int snk_udp_link_begin(snk_udp_link_t *u, const snk_rng_t *rng);

/* Send the queued frames as one datagram; 0, or negative (no reply address
 * yet, socket error); the queue is emptied either way. */
int snk_udp_link_flush(snk_udp_link_t *u);

#ifdef __cplusplus
}
#endif

#endif /* SNAKE_FIRMWARE_UDP_LINK_H */
