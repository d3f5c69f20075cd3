/*
 * Authenticated UDP datagrams (AUTOSAR SecOC pattern) for the head's Wi-Fi
 * link: the ONE definition, mirrored by python/snake/hw/secoc.py and checked
 * by both against firmware/common/golden_secoc.txt.
 *
 * Threat model: an attacker on the Wi-Fi LAN can read, drop, delay, replay and
 * forge datagrams. The CAN bus inside the robot is trusted (no MAC on CAN).
 *
 * Layout (all integers little-endian):
 *
 *     0   'S' 'K' SNK_UDP_VERSION_AUTH count           (as a plain datagram)
 *     4   sender      SNK_SENDER_HOST / SNK_SENDER_ROBOT (no reflection)
 *     5   flags       SNK_AUTH_FLAG_* (other bits must be zero)
 *     6   epoch       u64, the robot's session: drawn at random at every boot
 *                     (0 only in a host HELLO, which does not know it yet)
 *     14  session     u64, the host session (random per host run, never 0);
 *                     robot: the host session it serves (0 = none)
 *     22  freshness   u64, strictly increasing per sender within a session;
 *                     robot: max(last + 1, uptime_ms << SNK_AUTH_TIME_SHIFT),
 *                     so it also says when the robot sent it
 *     30  echo        u64, host: the newest robot freshness it accepted (what
 *                     makes a command expire); robot: the highest host
 *                     freshness it accepted in this session (a HELLO reply:
 *                     the HELLO's freshness)
 *     38  count records  id_lo id_hi len data[len]
 *     end-16  MAC  = HMAC-SHA256(psk, bytes[0 .. end-16])[0..15]
 *
 * Sessions. The robot knows no host after boot. The host sends a HELLO (flag
 * HELLO, epoch 0, no records); the robot answers it straight to its sender
 * (without making it the reply address; at most one answer per
 * SNK_AUTH_HELLO_MIN_MS) with a record-less datagram: flag HELLO, its epoch,
 * the host session it serves if that one was heard from in the last
 * SNK_AUTH_SESSION_IDLE_MS (else 0), echo = the HELLO's freshness and the
 * STALE / BUSY flags of refusals since its last datagram. Every
 * later robot datagram (the head's reports, STATUS included) carries the epoch
 * under the MAC.
 *
 * The robot applies a host datagram only when its MAC is valid, the sender is
 * HOST, the epoch is this boot's, its echo is a robot freshness sent at most
 * max_age_ms ago (the vent timeout: held-back traffic expires), its session is
 * the one served (another session takes over only with flag TAKEOVER or when
 * the served one has been silent for SNK_AUTH_SESSION_IDLE_MS), and its
 * freshness is new in a 64-value sliding window of that session (RFC 4303-style
 * bitmap). Only a datagram that raises the window's high-water mark may move
 * the reply address. Robot datagrams report refusals since the previous one in
 * flags STALE and BUSY.
 *
 * The host accepts robot datagrams only with a valid MAC, sender ROBOT, its
 * bound epoch and session and a strictly increasing freshness; a HELLO reply
 * only when it echoes a HELLO it sent and has not seen answered.
 *
 * The MAC uses mbedTLS (ESP-IDF's copy on the ESP32, Debian's libmbedtls-dev on
 * the host build).
 */
#ifndef SNAKE_FIRMWARE_SECOC_H
#define SNAKE_FIRMWARE_SECOC_H

#include <stddef.h>
#include <stdint.h>

#include "protocol.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SNK_UDP_VERSION_AUTH 4 /* 4: epoch, session, flags; commands expire */
#define SNK_SENDER_HOST 0x01
#define SNK_SENDER_ROBOT 0x02
#define SNK_AUTH_HEADER_LEN 38
#define SNK_AUTH_MAC_LEN 16
#define SNK_AUTH_KEY_LEN 32
#define SNK_AUTH_WINDOW 64
#define SNK_AUTH_MAX_LEN (SNK_AUTH_HEADER_LEN + SNK_UDP_MAX_FRAMES * (3 + SNK_MAX_LEN) + SNK_AUTH_MAC_LEN)
#define SNK_AUTH_TIME_SHIFT 16         /* robot freshness >> 16 = its uptime in ms when sent */
#define SNK_AUTH_SESSION_IDLE_MS 1000  /* a host session silent this long may be replaced */
#define SNK_AUTH_HELLO_MIN_MS 10       /* at most one HELLO answer per this many ms */
#define SNK_KEY_FILE_MAX 4096          /* bytes: a longer file is not a key file */

/* header flags */
#define SNK_AUTH_FLAG_HELLO 0x01    /* host: session request; robot: its answer */
#define SNK_AUTH_FLAG_TAKEOVER 0x02 /* host: replace the session the robot serves */
#define SNK_AUTH_FLAG_STALE 0x04    /* robot: refused host datagrams whose echo expired */
#define SNK_AUTH_FLAG_BUSY 0x08     /* robot: refused host datagrams of another session */
#define SNK_AUTH_FLAGS_HOST (SNK_AUTH_FLAG_HELLO | SNK_AUTH_FLAG_TAKEOVER)
#define SNK_AUTH_FLAGS_ROBOT (SNK_AUTH_FLAG_HELLO | SNK_AUTH_FLAG_STALE | SNK_AUTH_FLAG_BUSY)

/* result codes beyond protocol.h's */
#define SNK_ERR_MAC (-7)    /* MAC mismatch, wrong sender or no key */
#define SNK_ERR_REPLAY (-8) /* freshness already seen or older than the window */
#define SNK_ERR_STALE (-9)  /* another epoch, or an echo older than the age limit */
#define SNK_ERR_BUSY (-10)  /* another host session is being served */

/* The authenticated header. */
typedef struct {
  uint8_t sender;
  uint8_t flags;
  uint64_t epoch;
  uint64_t session;
  uint64_t freshness;
  uint64_t echo;
} snk_auth_hdr_t;

/* Truncated HMAC-SHA256 of buf[0..n-1] into mac[SNK_AUTH_MAC_LEN]; 0 or negative. */
int snk_auth_mac(const uint8_t key[SNK_AUTH_KEY_LEN], const uint8_t *buf, size_t n,
                 uint8_t mac[SNK_AUTH_MAC_LEN]);

/* Pack frames into an authenticated datagram; returns its length or SNK_ERR_ARG
 * (freshness 0, flags not allowed for the sender, too many frames, buffer). */
int snk_auth_pack(const uint8_t key[SNK_AUTH_KEY_LEN], const snk_auth_hdr_t *hdr,
                  const snk_frame_t *frames, size_t n, uint8_t *buf, size_t cap);

/* Check format, sender and MAC (constant-time compare) and split the records
 * (not yet CRC-checked). Returns the number of frames, SNK_ERR_FORMAT (also
 * flags not allowed for the sender) or SNK_ERR_MAC (also for a plain,
 * unauthenticated datagram). Epoch, session, freshness and echo are NOT
 * checked here (runtime/udp_link.c, snk_replay_*). */
int snk_auth_unpack(const uint8_t key[SNK_AUTH_KEY_LEN], uint8_t sender, const uint8_t *buf,
                    size_t n, snk_frame_t *frames, size_t cap, snk_auth_hdr_t *hdr);

/* Parse a key given as exactly 64 hex digits (Kconfig SNAKE_LINK_KEY):
 * SNK_OK, or SNK_ERR_ARG for anything else (wrong length, non-hex, all-zero key). */
int snk_auth_key_from_hex(const char *hex, uint8_t key[SNK_AUTH_KEY_LEN]);

/* Parse the text of a key file (`snake keygen`; python/snake/hw/secoc.py reads
 * the same format the same way): lines end in LF; blanks (space, tab, CR) at
 * either end of a line are ignored; blank lines and lines starting with '#'
 * are skipped; exactly one other line, of exactly 64 hex digits, not all zero.
 * Any other byte than printable ASCII, tab, CR and LF, or more than
 * SNK_KEY_FILE_MAX bytes: refused. SNK_OK or SNK_ERR_ARG. */
int snk_auth_key_file_parse(const char *text, size_t n, uint8_t key[SNK_AUTH_KEY_LEN]);

/* Sliding replay window over a peer's freshness values. */
typedef struct {
  uint64_t high; /* highest accepted freshness (0 = none yet) */
  uint64_t seen; /* bit i: high - i accepted */
} snk_replay_t;

void snk_replay_init(snk_replay_t *w, uint64_t floor);
/* SNK_OK when `freshness` is new and inside the window (does not record it). */
int snk_replay_check(const snk_replay_t *w, uint64_t freshness);
/* Record an accepted freshness (call only after snk_replay_check said OK). */
void snk_replay_accept(snk_replay_t *w, uint64_t freshness);

#ifdef __cplusplus
}
#endif

#endif /* SNAKE_FIRMWARE_SECOC_H */
