/*
 * snk_fw_sim: the host build of the robot firmware (head + 4 body nodes, see
 * sim_robot.h) reachable over UDP, as the real head ESP32 is over Wi-Fi. The
 * datagrams go through the same runtime/udp_link.c (batched packer,
 * authentication, sessions, reply address) as on the ESP32. POSIX only (host tool).
 *
 *   snk_fw_sim [--listen HOST:PORT] (--key FILE | --insecure) [--state FILE]
 *              [--max-seconds S]
 *
 * HOST is an IPv4/IPv6 address or name (default 127.0.0.1; IPv6 as [::1]:PORT),
 * PORT 0 picks a free port. Prints "port N" and "epoch HEX" on stdout, then
 * runs the firmware on the real monotonic clock. Every start is a new boot: a
 * new random epoch from the OS (/dev/urandom). With --key only authenticated
 * datagrams (common/secoc.h) are accepted; --insecure accepts plain ones (local
 * tests). --state keeps the ESTOP latch in FILE across restarts (the ESP32
 * keeps it in NVS). Exits on SIGTERM/SIGINT or after S seconds (default 120:
 * every network loop is bounded in time), printing counters to stderr.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "protocol.h"
#include "secoc.h"
#include "sim_robot.h"
#include "head_node.h"
#include "udp_link.h"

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

/* ---- POSIX datagram socket as a snk_dgram_t ---- */
typedef struct {
  int fd;
  struct sockaddr_storage last, peer;
  socklen_t last_len, peer_len;
} posix_dgram_t;

static int pd_recv(void *ctx, uint8_t *buf, size_t cap) {
  posix_dgram_t *d = (posix_dgram_t *)ctx;
  d->last_len = sizeof(d->last);
  ssize_t n = recvfrom(d->fd, buf, cap, MSG_DONTWAIT, (struct sockaddr *)&d->last, &d->last_len);
  if (n < 0) return (errno == EAGAIN || errno == EWOULDBLOCK) ? SNK_DGRAM_NONE : -2;
  return (int)n;
}

static void pd_keep(void *ctx) {
  posix_dgram_t *d = (posix_dgram_t *)ctx;
  d->peer = d->last;
  d->peer_len = d->last_len;
}

static int pd_send(void *ctx, const uint8_t *buf, size_t n) {
  posix_dgram_t *d = (posix_dgram_t *)ctx;
  if (d->peer_len == 0) return -1;
  return sendto(d->fd, buf, n, 0, (struct sockaddr *)&d->peer, d->peer_len) == (ssize_t)n ? 0 : -1;
}

static int pd_reply(void *ctx, const uint8_t *buf, size_t n) {
  posix_dgram_t *d = (posix_dgram_t *)ctx;
  return sendto(d->fd, buf, n, 0, (struct sockaddr *)&d->last, d->last_len) == (ssize_t)n ? 0 : -1;
}

/* ---- clock, random source and state file for the HAL ---- */
static uint64_t t0_ms;
static uint32_t clock_now(void *ctx) {
  (void)ctx;
  return (uint32_t)(mono_ms() - t0_ms);
}

static int urandom_fill(void *ctx, uint8_t *buf, size_t n) {
  (void)ctx;
  int fd = open("/dev/urandom", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return -1;
  size_t got = 0;
  while (got < n) {
    ssize_t r = read(fd, buf + got, n - got);
    if (r <= 0) break;
    got += (size_t)r;
  }
  close(fd);
  return got == n ? 0 : -1;
}

/* The ESTOP latch as one character '0' / '1' in a file, replaced atomically. */
static int state_load(void *ctx, uint8_t *value) {
  const char *path = (const char *)ctx;
  int fd = open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return errno == ENOENT ? SNK_STORE_EMPTY : -1;
  char c[2];
  ssize_t r = read(fd, c, sizeof(c));
  close(fd);
  if (r < 1 || (c[0] != '0' && c[0] != '1')) return -1;
  *value = (uint8_t)(c[0] - '0');
  return SNK_OK;
}

static int state_store(void *ctx, uint8_t value) {
  const char *path = (const char *)ctx;
  char tmp[4096];
  if (snprintf(tmp, sizeof(tmp), "%s.tmp", path) >= (int)sizeof(tmp)) return -1;
  int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0) return -1;
  char c = value ? '1' : '0';
  int ok = write(fd, &c, 1) == 1 && fsync(fd) == 0;
  ok = close(fd) == 0 && ok;
  if (!ok || rename(tmp, path) != 0) {
    unlink(tmp);
    return -1;
  }
  return 0;
}

/* Key file (snake keygen): opened first, then checked on the open descriptor:
 * a regular file of this user that neither group nor others may access; its
 * text parsed by snk_auth_key_file_parse (the format python/snake/hw/secoc.py
 * reads). Returns 0 or prints why. */
static int load_key(const char *path, uint8_t key[SNK_AUTH_KEY_LEN]) {
  int fd = open(path, O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
  if (fd < 0) { fprintf(stderr, "snk_fw_sim: %s: %s\n", path, strerror(errno)); return -1; }
  struct stat st;
  const char *why = NULL;
  if (fstat(fd, &st) != 0) why = strerror(errno);
  else if (!S_ISREG(st.st_mode)) why = "not a regular file";
  else if (st.st_uid != geteuid()) why = "key file owned by another user";
  else if (st.st_mode & 077) why = "key file readable by others (chmod 600 it)";
  else if (st.st_size > SNK_KEY_FILE_MAX) why = "too large for a key file";
  char text[SNK_KEY_FILE_MAX + 1];
  ssize_t n = 0;
  if (!why) {
    n = read(fd, text, sizeof(text));
    if (n < 0) why = strerror(errno);
  }
  close(fd);
  if (!why && snk_auth_key_file_parse(text, (size_t)n, key) != SNK_OK)
    why = "not a key file (expected one line of 64 hex digits, not all zero)";
  memset(text, 0, sizeof(text));
  if (why) {
    fprintf(stderr, "snk_fw_sim: %s: %s\n", path, why);
    return -1;
  }
  return 0;
}

static int open_socket(const char *listen, int *port_out) {
  char host[256] = "127.0.0.1";
  const char *port = "0";
  if (listen) {
    const char *colon = strrchr(listen, ':');
    if (!colon || strlen(listen) >= sizeof(host)) return -1;
    size_t hl = (size_t)(colon - listen);
    const char *h = listen;
    if (hl >= 2 && listen[0] == '[' && listen[hl - 1] == ']') { h = listen + 1; hl -= 2; }
    memcpy(host, h, hl);
    host[hl] = 0;
    port = colon + 1;
  }
  struct addrinfo hints, *res = NULL;
  memset(&hints, 0, sizeof(hints));
  hints.ai_socktype = SOCK_DGRAM;
  hints.ai_flags = AI_PASSIVE;
  int g = getaddrinfo(host[0] ? host : NULL, port, &hints, &res);
  if (g != 0) { fprintf(stderr, "snk_fw_sim: %s: %s\n", listen, gai_strerror(g)); return -1; }
  int fd = socket(res->ai_family, SOCK_DGRAM, 0);
  if (fd < 0 || bind(fd, res->ai_addr, res->ai_addrlen) != 0) {
    perror("snk_fw_sim: bind");
    freeaddrinfo(res);
    if (fd >= 0) close(fd);
    return -1;
  }
  freeaddrinfo(res);
  struct sockaddr_storage a;
  socklen_t alen = sizeof(a);
  getsockname(fd, (struct sockaddr *)&a, &alen);
  *port_out = a.ss_family == AF_INET6 ? ntohs(((struct sockaddr_in6 *)&a)->sin6_port)
                                      : ntohs(((struct sockaddr_in *)&a)->sin_port);
  return fd;
}

int main(int argc, char **argv) {
  const char *listen = NULL, *key_path = NULL, *state_path = NULL;
  int insecure = 0;
  double max_seconds = 120.0;
  for (int i = 1; i < argc; ++i) {
    if (!strcmp(argv[i], "--listen") && i + 1 < argc) listen = argv[++i];
    else if (!strcmp(argv[i], "--port") && i + 1 < argc) {
      static char buf[32];
      snprintf(buf, sizeof(buf), "127.0.0.1:%s", argv[++i]);
      listen = buf;
    } else if (!strcmp(argv[i], "--key") && i + 1 < argc) key_path = argv[++i];
    else if (!strcmp(argv[i], "--insecure")) insecure = 1;
    else if (!strcmp(argv[i], "--state") && i + 1 < argc) state_path = argv[++i];
    else if (!strcmp(argv[i], "--max-seconds") && i + 1 < argc) max_seconds = atof(argv[++i]);
    else {
      fprintf(stderr, "usage: %s [--listen HOST:PORT] (--key FILE | --insecure) [--state FILE] "
                      "[--max-seconds S]\n",
              argv[0]);
      return 2;
    }
  }
  if (!!key_path == !!insecure) {
    fprintf(stderr, "snk_fw_sim: give exactly one of --key FILE and --insecure\n");
    return 2;
  }
  uint8_t key[SNK_AUTH_KEY_LEN];
  if (key_path && load_key(key_path, key) != 0) return 2;
  struct sigaction sa;
  memset(&sa, 0, sizeof(sa));
  sa.sa_handler = on_signal;
  sigaction(SIGTERM, &sa, NULL);
  sigaction(SIGINT, &sa, NULL);

  int port = 0;
  posix_dgram_t pd;
  memset(&pd, 0, sizeof(pd));
  pd.fd = open_socket(listen, &port);
  if (pd.fd < 0) return 1;
  t0_ms = mono_ms();
  snk_clock_t clock = {NULL, clock_now, NULL, NULL};
  snk_dgram_t dgram = {&pd, pd_recv, pd_keep, pd_send, pd_reply};
  static snk_udp_link_t u;
  snk_udp_link_init(&u, &dgram, key_path ? key : NULL, &clock, SNK_WATCHDOG_MS);
  memset(key, 0, sizeof(key));
  snk_rng_t rng = {NULL, urandom_fill};
  if (key_path && snk_udp_link_begin(&u, &rng) != 0) {
    fprintf(stderr, "snk_fw_sim: no random source for the session epoch\n");
    return 1;
  }
  printf("port %d\nepoch %016llx\n", port, (unsigned long long)u.epoch);
  fflush(stdout);

  uint64_t t0 = t0_ms;
  snk_sim_t *sim = snk_sim_create(1, 0);
  snk_store_t store = {(void *)state_path, state_load, state_store};
  if (state_path && snk_sim_attach_estop_store(sim, &store) != SNK_OK && !snk_sim_head_estop(sim))
    fprintf(stderr, "snk_fw_sim: %s: no ESTOP latch stored yet\n", state_path);
  while (!stop_requested && (double)(mono_ms() - t0) < max_seconds * 1000.0) {
    struct pollfd pfd = {pd.fd, POLLIN, 0};
    poll(&pfd, 1, 1); /* 1 ms scheduler tick */
    snk_frame_t f;
    for (int k = 0; k < 256 && u.link.recv(u.link.ctx, &f) == 1; ++k)
      snk_sim_push(sim, f.id, f.len, f.data);
    snk_sim_step(sim, (uint32_t)(mono_ms() - t0));
    /* the head's report for this pass, batched into one datagram (as on the ESP32) */
    while (snk_sim_pop(sim, &f.id, &f.len, f.data)) u.link.send(u.link.ctx, &f);
    snk_udp_link_flush(&u);
  }
  uint32_t c[8];
  snk_sim_head_counters(sim, c);
  fprintf(stderr,
          "snk_fw_sim: datagrams in %u (malformed %u, unauthenticated %u, replayed %u, stale %u, "
          "busy %u) out %u; hellos %u takeovers %u addr_moves %u; accepted %u seq_rejects %u "
          "bad_frames %u wdt_trips %u estop %d\n",
          u.datagrams, u.malformed, u.unauthenticated, u.replayed, u.stale, u.busy, u.sent,
          u.hellos, u.takeovers, u.addr_moves, c[0], c[1], c[2], c[3], snk_sim_head_estop(sim));
  snk_sim_destroy(sim);
  close(pd.fd);
  return 0;
}
