#include "body_node.h"

#include <string.h>

#include "link_drain.h"

static int body_send(void *ctx, const snk_frame_t *f) {
  snk_body_node_t *b = (snk_body_node_t *)ctx;
  if (!b->can.up) {
    ++b->held_while_down; /* a stopped driver rejects it anyway; the sample is stale by recovery */
    return -1;
  }
  snk_frame_t out = *f;
  snk_msg_t m;
  if ((b->can.off_seen || b->can.passive_seen) && f->id >= SNK_ID_STATUS_BASE &&
      snk_decode(f, &m) == SNK_OK && m.type == SNK_MSG_STATUS) {
    if (b->can.off_seen) m.u.status.flags |= SNK_STATUS_BUS_OFF;
    if (b->can.passive_seen) m.u.status.flags |= SNK_STATUS_BUS_PASSIVE;
    snk_encode_status(&m.u.status, &out);
  }
  return b->bus->send(b->bus->ctx, &out);
}

static int body_recv(void *ctx, snk_frame_t *f) {
  snk_body_node_t *b = (snk_body_node_t *)ctx;
  return b->bus->recv(b->bus->ctx, f);
}

static void handle(void *ctx, const snk_frame_t *f) {
  snk_body_node_t *b = (snk_body_node_t *)ctx;
  ++b->frames_handled;
  snk_sensor_node_handle(&b->node, f);
}

int snk_body_init(snk_body_node_t *b, uint8_t body, const snk_i2c_t *i2c, const snk_clock_t *clock,
                  const snk_link_t *bus, uint32_t period_ms) {
  memset(b, 0, sizeof(*b));
  b->bus = bus;
  b->out.ctx = b;
  b->out.send = body_send;
  b->out.recv = body_recv;
  snk_can_monitor_init(&b->can, bus, clock);
  return snk_sensor_node_init(&b->node, body, i2c, clock, &b->out, period_ms);
}

unsigned snk_body_poll(snk_body_node_t *b) {
  unsigned ev = snk_can_monitor_poll(&b->can);
  snk_link_drain(b->bus, SNK_DRAIN_MAX_FRAMES, handle, b, NULL);
  snk_sensor_node_poll(&b->node);
  return ev;
}
