/*
 * snk_fw_sim: the host build of the robot firmware (head + 4 body nodes, see
 * sim_robot.h) reachable over UDP on the loopback interface, as the real head
 * ESP32 is over WiFi. POSIX only (host tool, not firmware).
 *
 *   snk_fw_sim [--port N] [--max-seconds S]
 *
 * Binds 127.0.0.1:N (N = 0 picks a free port), prints "port N" on stdout, then
 * runs the firmware on the real monotonic clock, answering the address of the
 * latest valid datagram. Exits on SIGTERM/SIGINT or after S seconds (default
 * 120: every network loop is bounded in time), printing counters to stderr.
 */
#define _POSIX_C_SOURCE 200809L
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "protocol.h"
#include "sim_robot.h"

static volatile sig_atomic_t stop_requested;
static void on_signal(int sig) {
  (void)sig;
  stop_requested = 1;
}

static uint64_t mono_ms(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (uint64_t)ts.tv_sec * 1000u + (uint64_t)ts.tv_nsec / 1000000u;
}

int main(int argc, char **argv) {
  int port = 0;
  double max_seconds = 120.0;
  for (int i = 1; i < argc; ++i) {
    if (!strcmp(argv[i], "--port") && i + 1 < argc) port = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--max-seconds") && i + 1 < argc) max_seconds = atof(argv[++i]);
    else {
      fprintf(stderr, "usage: %s [--port N] [--max-seconds S]\n", argv[0]);
      return 2;
    }
  }
  struct sigaction sa;
  memset(&sa, 0, sizeof(sa));
  sa.sa_handler = on_signal;
  sigaction(SIGTERM, &sa, NULL);
  sigaction(SIGINT, &sa, NULL);

  int fd = socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) { perror("socket"); return 1; }
  struct sockaddr_in addr;
  memset(&addr, 0, sizeof(addr));
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons((uint16_t)port);
  if (bind(fd, (struct sockaddr *)&addr, sizeof(addr)) != 0) { perror("bind"); return 1; }
  socklen_t alen = sizeof(addr);
  getsockname(fd, (struct sockaddr *)&addr, &alen);
  printf("port %d\n", ntohs(addr.sin_port));
  fflush(stdout);

  uint64_t t0 = mono_ms();
  snk_sim_t *sim = snk_sim_create(1, 0);
  struct sockaddr_in peer;
  int have_peer = 0;
  unsigned long datagrams_in = 0, datagrams_bad = 0, datagrams_out = 0;
  uint8_t buf[2048];
  snk_frame_t frames[SNK_UDP_MAX_FRAMES];

  while (!stop_requested && (double)(mono_ms() - t0) < max_seconds * 1000.0) {
    struct pollfd pfd = {fd, POLLIN, 0};
    poll(&pfd, 1, 1); /* 1 ms scheduler tick */
    for (int k = 0; k < 64; ++k) {
      struct sockaddr_in from;
      socklen_t flen = sizeof(from);
      ssize_t n = recvfrom(fd, buf, sizeof(buf), MSG_DONTWAIT, (struct sockaddr *)&from, &flen);
      if (n < 0) break;
      ++datagrams_in;
      int count = snk_udp_unpack(buf, (size_t)n, frames, SNK_UDP_MAX_FRAMES);
      if (count < 0) {
        ++datagrams_bad; /* frames inside are CRC-checked by the head itself */
        continue;
      }
      peer = from;
      have_peer = 1;
      for (int i = 0; i < count; ++i) snk_sim_push(sim, frames[i].id, frames[i].len, frames[i].data);
    }
    snk_sim_step(sim, (uint32_t)(mono_ms() - t0));
    size_t nf = 0;
    uint16_t id;
    uint8_t len;
    uint8_t data[SNK_MAX_LEN];
    for (;;) {
      int got = snk_sim_pop(sim, &id, &len, data);
      if (got) {
        frames[nf].id = id;
        frames[nf].len = len;
        memcpy(frames[nf].data, data, SNK_MAX_LEN);
        ++nf;
      }
      if ((!got && nf > 0) || nf == SNK_UDP_MAX_FRAMES) {
        int n = snk_udp_pack(frames, nf, buf, sizeof(buf));
        if (have_peer && n > 0) {
          sendto(fd, buf, (size_t)n, 0, (struct sockaddr *)&peer, sizeof(peer));
          ++datagrams_out;
        }
        nf = 0;
      }
      if (!got) break;
    }
  }
  uint32_t c[8];
  snk_sim_head_counters(sim, c);
  fprintf(stderr,
          "snk_fw_sim: datagrams in %lu (bad %lu) out %lu; accepted %u seq_rejects %u bad_frames %u "
          "wdt_trips %u\n",
          datagrams_in, datagrams_bad, datagrams_out, c[0], c[1], c[2], c[3]);
  snk_sim_destroy(sim);
  close(fd);
  return 0;
}
