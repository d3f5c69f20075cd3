#include "head_node.h"

#include <string.h>

#include "link_drain.h"

void snk_head_default_config(snk_head_config_t *cfg) {
  for (int i = 0; i < SNK_NUM_LINKS; ++i) cfg->duty_clamp[i] = SNK_DUTY_MAX;
  cfg->watchdog_ms = SNK_WATCHDOG_MS;
  cfg->idle_report_ms = SNK_IDLE_REPORT_MS;
  cfg->sample_period_ms = SNK_NODE_DEFAULT_PERIOD_MS;
  cfg->forward_sensors = 1;
}

static uint32_t now(const snk_head_node_t *h) { return h->clock->now_ms(h->clock->ctx); }

/* Returns the number of failed channel writes. */
static unsigned write_pwm(snk_head_node_t *h) {
  unsigned failed = 0;
  for (int i = 0; i < SNK_NUM_LINKS; ++i) {
    int d = h->applied[i];
    if (h->pwm->set_duty(h->pwm->ctx, (unsigned)(2 * i), (uint16_t)(d > 0 ? d : 0)) != 0) ++failed;
    if (h->pwm->set_duty(h->pwm->ctx, (unsigned)(2 * i + 1), (uint16_t)(d < 0 ? -d : 0)) != 0)
      ++failed;
  }
  h->pwm_errors += failed;
  return failed;
}

static void enter_safe(snk_head_node_t *h) {
  memset(h->applied, 0, sizeof(h->applied));
  h->safe = 1;
  write_pwm(h); /* every channel is tried even when one fails */
}

static void apply_command(snk_head_node_t *h, const snk_valve_t *v) {
  /* no actuation without a running backstop */
  if (h->failsafe && snk_failsafe_feed(h->failsafe) != 0) {
    enter_safe(h);
    return;
  }
  for (int i = 0; i < SNK_NUM_LINKS; ++i) {
    int d = v->duty[i];
    int c = h->cfg.duty_clamp[i];
    h->applied[i] = (int16_t)(d > c ? c : (d < -c ? -c : d));
  }
  h->safe = 0;
  if (write_pwm(h) != 0) enter_safe(h); /* a valve we cannot drive: vent them all */
}

/* Frames of the local (B1) sensor node are captured here. */
static int local_send(void *ctx, const snk_frame_t *f) {
  snk_head_node_t *h = (snk_head_node_t *)ctx;
  if (f->id >= SNK_ID_STATUS_BASE) return 0; /* the head's own STATUS replaces it */
  int idx = f->id - SNK_ID_SENSOR_BASE;
  if (idx >= 0 && idx < SNK_NUM_SENSORS) {
    h->latest[idx] = *f;
    h->have[idx] = 1;
    h->fresh[idx] = 1;
  }
  /* on a CAN robot the PC reads sensor frames straight off the bus */
  if (!h->cfg.forward_sensors) return h->bus->send(h->bus->ctx, f);
  return 0;
}

static int null_recv(void *ctx, snk_frame_t *f) {
  (void)ctx;
  (void)f;
  return 0;
}

void snk_head_init(snk_head_node_t *h, const snk_head_config_t *cfg, const snk_i2c_t *i2c,
                   const snk_clock_t *clock, const snk_link_t *bus, const snk_link_t *uplink,
                   const snk_pwm_t *pwm) {
  memset(h, 0, sizeof(*h));
  h->cfg = *cfg;
  for (int i = 0; i < SNK_NUM_LINKS; ++i)
    if (h->cfg.duty_clamp[i] > SNK_DUTY_MAX) h->cfg.duty_clamp[i] = SNK_DUTY_MAX;
  h->clock = clock;
  h->bus = bus;
  h->uplink = uplink;
  h->pwm = pwm;
  h->local_link.ctx = h;
  h->local_link.send = local_send;
  h->local_link.recv = null_recv;
  snk_can_monitor_init(&h->can, bus, clock);
  enter_safe(h);
  snk_sensor_node_init(&h->local, 1, i2c, clock, &h->local_link, cfg->sample_period_ms);
  h->last_report_ms = now(h);
}

void snk_head_attach_failsafe(snk_head_node_t *h, snk_failsafe_t *fs) { h->failsafe = fs; }

int snk_head_attach_estop_store(snk_head_node_t *h, const snk_store_t *store) {
  h->estop_store = store;
  uint8_t v = 0;
  int rc = store->load(store->ctx, &v);
  if (rc == SNK_STORE_EMPTY) return rc;
  if (rc != SNK_OK) ++h->store_errors;
  if (rc != SNK_OK || v != 0) { /* latched, or unknown: stay stopped */
    h->estop = 1;
    h->estop_seq_known = 0;
    enter_safe(h);
  }
  return rc;
}

static void engage_estop(snk_head_node_t *h, uint8_t seq) {
  /* engaging is always safe, whatever its sequence number */
  int was = h->estop;
  h->estop = 1;
  h->estop_seq = seq;
  h->estop_seq_known = 1;
  enter_safe(h);
  if (!was && h->estop_store && h->estop_store->store(h->estop_store->ctx, 1) != 0)
    ++h->store_errors;
}

static void release_estop(snk_head_node_t *h, uint8_t seq) {
  /* only a release newer than the engage that latched it: a delayed,
   * duplicated or replayed release is refused (protocol.h sequence rule) */
  if (h->estop_seq_known && !snk_seq_advances(h->estop_seq, seq)) {
    ++h->estop_rejects;
    return;
  }
  if (h->estop_store && h->estop_store->store(h->estop_store->ctx, 0) != 0) {
    ++h->store_errors; /* the latch would come back at the next boot: keep it now too */
    ++h->estop_rejects;
    return;
  }
  h->estop = 0;
  h->synced = 0;
}

static void handle_valve(snk_head_node_t *h, const snk_valve_t *v) {
  if (!h->synced) {
    h->synced = 1;
    h->last_seq = v->seq;
    h->reply_due = 1;
    return;
  }
  if (!snk_seq_advances(h->last_seq, v->seq)) {
    ++h->seq_rejects; /* stale or replayed: does not feed the watchdog */
    return;
  }
  h->last_seq = v->seq;
  h->last_cmd_ms = now(h);
  ++h->cmds_accepted;
  h->reply_due = 1;
  if (h->estop || !h->can.up) return;
  h->wdt_tripped = 0;
  apply_command(h, v);
}

void snk_head_handle(snk_head_node_t *h, const snk_frame_t *f) {
  snk_msg_t m;
  if (snk_decode(f, &m) != SNK_OK) {
    ++h->bad_frames;
    return;
  }
  switch (m.type) {
    case SNK_MSG_VALVE_CMD: handle_valve(h, &m.u.valve); break;
    case SNK_MSG_ESTOP:
      if (m.u.estop.engage) engage_estop(h, m.u.estop.seq);
      else if (h->estop) release_estop(h, m.u.estop.seq);
      h->reply_due = 1;
      break;
    case SNK_MSG_SENSOR_CONFIG:
      snk_sensor_node_handle(&h->local, f);
      /* forward to the bodies when the PC is on a separate uplink */
      if (h->uplink != h->bus) h->bus->send(h->bus->ctx, f);
      break;
    case SNK_MSG_SENSOR_DATA:
      h->latest[m.u.sensor.sensor] = *f;
      h->have[m.u.sensor.sensor] = 1;
      h->fresh[m.u.sensor.sensor] = 1;
      break;
    case SNK_MSG_STATUS:
      if (m.u.status.body >= 2) {
        h->body_status[m.u.status.body - 1] = *f;
        h->body_status_fresh[m.u.status.body - 1] = 1;
      }
      break;
    case SNK_MSG_VALVE_STATE: break; /* our own echo on a shared bus */
  }
}

static uint8_t status_flags(const snk_head_node_t *h) {
  return (uint8_t)((h->safe ? SNK_STATUS_SAFE : 0) | (h->wdt_tripped ? SNK_STATUS_WDT_TRIPPED : 0) |
                   (h->estop ? SNK_STATUS_ESTOP : 0) | (h->bus_off_seen ? SNK_STATUS_BUS_OFF : 0) |
                   (h->can.passive_seen ? SNK_STATUS_BUS_PASSIVE : 0) |
                   (h->local.sensor_fault ? SNK_STATUS_SENSOR_FAULT : 0) |
                   (h->local.config_rejected ? SNK_STATUS_CONFIG_REJECTED : 0));
}

static void report(snk_head_node_t *h) {
  snk_frame_t frames[2 + SNK_NUM_SENSORS + SNK_NUM_BODIES];
  size_t n = 0;
  snk_valve_t vs;
  memcpy(vs.duty, h->applied, sizeof(vs.duty));
  vs.seq = h->last_seq;
  snk_encode_valve_state(&vs, &frames[n++]);
  uint32_t trips = h->wdt_trips > UINT16_MAX ? UINT16_MAX : h->wdt_trips;
  uint32_t bad = h->bad_frames + h->seq_rejects + h->estop_rejects + h->can.rx_lost;
  snk_status_t st = {1,
                     status_flags(h),
                     h->last_seq,
                     (uint16_t)(bad > UINT16_MAX ? UINT16_MAX : bad),
                     (uint16_t)trips,
                     h->status_seq++};
  snk_encode_status(&st, &frames[n++]);
  if (h->cfg.forward_sensors) {
    for (int i = 0; i < SNK_NUM_SENSORS; ++i) {
      if (!h->have[i]) continue;
      snk_frame_t f = h->latest[i];
      if (!h->fresh[i]) {
        /* re-encode with the STALE flag so the PC knows the value is repeated */
        snk_msg_t m;
        if (snk_decode(&f, &m) == SNK_OK) {
          m.u.sensor.flags |= SNK_SENSOR_FLAG_STALE;
          snk_encode_sensor_data(&m.u.sensor, &f);
        }
      }
      h->fresh[i] = 0;
      frames[n++] = f;
    }
    for (int b = 1; b < SNK_NUM_BODIES; ++b) {
      if (!h->body_status_fresh[b]) continue;
      h->body_status_fresh[b] = 0;
      frames[n++] = h->body_status[b];
    }
  }
  for (size_t i = 0; i < n; ++i) h->uplink->send(h->uplink->ctx, &frames[i]);
  if (h->uplink->flush) h->uplink->flush(h->uplink->ctx); /* one report, one datagram */
  h->last_report_ms = now(h);
  h->reply_due = 0;
  ++h->reports_sent;
}

static void handle_cb(void *ctx, const snk_frame_t *f) { snk_head_handle((snk_head_node_t *)ctx, f); }

static void trip(snk_head_node_t *h) {
  enter_safe(h);
  h->wdt_tripped = 1;
  h->synced = 0;
  ++h->wdt_trips;
  h->reply_due = 1;
}

unsigned snk_head_poll(snk_head_node_t *h) {
  unsigned ev = snk_can_monitor_poll(&h->can);
  if (ev & SNK_CAN_EV_WENT_OFF) {
    enter_safe(h);
    h->synced = 0;
    h->bus_off_seen = 1;
    ++h->bus_off_events;
    h->reply_due = 1;
  }
  if (h->failsafe && snk_failsafe_take_fired(h->failsafe)) {
    ++h->failsafe_trips;
    /* the timer already vented the valves; make the state say so */
    if (!h->safe) trip(h);
    else enter_safe(h);
  }
  snk_link_drain(h->bus, SNK_DRAIN_MAX_FRAMES, handle_cb, h, NULL);
  if (h->uplink != h->bus) snk_link_drain(h->uplink, SNK_DRAIN_MAX_FRAMES, handle_cb, h, NULL);
  snk_sensor_node_poll(&h->local);
  uint32_t t = now(h);
  if (!h->safe && (uint32_t)(t - h->last_cmd_ms) > h->cfg.watchdog_ms) trip(h);
  if (h->reply_due || (uint32_t)(t - h->last_report_ms) >= h->cfg.idle_report_ms) report(h);
  return ev;
}
