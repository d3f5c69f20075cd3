#include "can_monitor.h"

#include <string.h>

void snk_can_monitor_init(snk_can_monitor_t *m, const snk_link_t *link, const snk_clock_t *clock) {
  memset(m, 0, sizeof(*m));
  m->link = link;
  m->clock = clock;
  m->retry_ms = SNK_CAN_RETRY_MS;
  m->state = SNK_BUS_ACTIVE;
  m->up = 1;
  m->action_pending = 1; /* act on the first non-running state at once */
  if (link->rx_lost) m->last_rx_lost = link->rx_lost(link->ctx);
}

/* recover()/start() once now, then at most every retry_ms while it keeps failing
 * or the state does not move. */
static void act(snk_can_monitor_t *m, int (*fn)(void *ctx), uint32_t now) {
  if (!m->action_pending && (uint32_t)(now - m->last_action_ms) < m->retry_ms) return;
  m->action_pending = 0;
  m->last_action_ms = now;
  if (!fn || fn(m->link->ctx) != 0) ++m->action_errors;
}

unsigned snk_can_monitor_poll(snk_can_monitor_t *m) {
  const snk_link_t *l = m->link;
  if (!l->state) return 0;
  unsigned ev = 0;
  uint32_t now = m->clock->now_ms(m->clock->ctx);
  snk_bus_state_t s = l->state(l->ctx);
  int up = s == SNK_BUS_ACTIVE || s == SNK_BUS_PASSIVE;
  if (!up && m->up) {
    ev |= SNK_CAN_EV_WENT_OFF;
    m->off_seen = 1;
    ++m->off_events;
  } else if (up && !m->up) {
    ev |= SNK_CAN_EV_RECOVERED;
    ++m->recoveries;
  }
  if (s != m->state) m->action_pending = 1; /* a new state gets its action at once */
  if (s == SNK_BUS_PASSIVE) m->passive_seen = 1;
  if (s == SNK_BUS_PASSIVE && !m->passive) {
    ev |= SNK_CAN_EV_PASSIVE;
    ++m->passive_events;
  }
  m->passive = s == SNK_BUS_PASSIVE;
  if (s == SNK_BUS_OFF) act(m, l->recover, now);
  else if (s == SNK_BUS_STOPPED) act(m, l->start, now);
  /* RECOVERING: the driver is counting recessive bits; nothing to do but wait */
  m->state = s;
  m->up = (uint8_t)up;
  if (l->rx_lost) {
    uint32_t lost = l->rx_lost(l->ctx);
    m->rx_lost += lost - m->last_rx_lost; /* unsigned: survives the counter wrapping */
    m->last_rx_lost = lost;
  }
  return ev;
}
