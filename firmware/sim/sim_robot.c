#include "sim_robot.h"

#include <stdlib.h>
#include <string.h>

#include "body_node.h"
#include "hal.h"
#include "head_node.h"
#include "mlx90393_model.h"
#include "sensor_node.h"

#define QCAP 512
#define N_NODES SNK_NUM_BODIES /* node 0 = head (B1), 1..4 = B2..B5 */

typedef struct {
  snk_frame_t buf[QCAP];
  unsigned head, tail;
} queue_t;

static int q_push(queue_t *q, const snk_frame_t *f) {
  if (q->tail - q->head >= QCAP) return -1;
  q->buf[q->tail++ % QCAP] = *f;
  return 0;
}

static int q_pop(queue_t *q, snk_frame_t *f) {
  if (q->head == q->tail) return 0;
  *f = q->buf[q->head++ % QCAP];
  return 1;
}

struct snk_sim;

typedef struct {
  struct snk_sim *sim;
  int node;
} port_t;

typedef struct {
  mlx_model_t chip[SNK_NODE_MAX_SENSORS];
} i2c_bus_t;

struct snk_sim {
  int forward;
  uint32_t now;
  int bus_state;
  queue_t rx[N_NODES];   /* CAN receive queue of each node */
  queue_t uplink_rx;     /* host -> head over UDP */
  queue_t to_host;
  port_t bus_port[N_NODES];
  snk_link_t bus_link[N_NODES];
  snk_link_t uplink;
  i2c_bus_t i2c_bus[N_NODES];
  snk_i2c_t i2c[N_NODES];
  snk_clock_t clock;
  snk_pwm_t pwm;
  uint16_t pwm_duty[SNK_PWM_CHANNELS];
  snk_head_node_t head;
  snk_body_node_t body[N_NODES - 1]; /* B2..B5: the robot's body-node logic */
};

static uint32_t clk_now(void *ctx) { return ((snk_sim_t *)ctx)->now; }
static void clk_delay(void *ctx, uint32_t ms) {
  /* a blocking delay lets simulated time pass, as on the robot: the chip models
   * check the waits the driver must keep (1 ms from EX to RT, conversion times);
   * step() never moves the clock back (snk_sim_step) */
  ((snk_sim_t *)ctx)->now += ms;
}

static int pwm_set(void *ctx, unsigned ch, uint16_t permille) {
  snk_sim_t *s = (snk_sim_t *)ctx;
  if (ch >= SNK_PWM_CHANNELS) return -1;
  s->pwm_duty[ch] = permille;
  return 0;
}

static int i2c_transfer(void *ctx, uint8_t addr, const uint8_t *w, size_t wn, uint8_t *r,
                        size_t rn) {
  i2c_bus_t *bus = (i2c_bus_t *)ctx;
  int k = addr - SNK_MLX_BASE_ADDR;
  if (k < 0 || k >= SNK_NODE_MAX_SENSORS) return -1; /* no device: NACK */
  return mlx_model_transfer(&bus->chip[k], w, wn, r, rn);
}

static int bus_send(void *ctx, const snk_frame_t *f) {
  port_t *p = (port_t *)ctx;
  snk_sim_t *s = p->sim;
  if (s->bus_state == SNK_BUS_OFF) return -1;
  for (int n = 0; n < N_NODES; ++n)
    if (n != p->node) q_push(&s->rx[n], f);
  if (!s->forward) q_push(&s->to_host, f);
  return 0;
}

static int bus_recv(void *ctx, snk_frame_t *f) {
  port_t *p = (port_t *)ctx;
  return q_pop(&p->sim->rx[p->node], f);
}

static snk_bus_state_t bus_state(void *ctx) {
  return (snk_bus_state_t)((port_t *)ctx)->sim->bus_state;
}

static int bus_recover(void *ctx) {
  (void)ctx; /* the test decides when the bus comes back */
  return 0;
}

static int up_send(void *ctx, const snk_frame_t *f) { return q_push(&((snk_sim_t *)ctx)->to_host, f); }
static int up_recv(void *ctx, snk_frame_t *f) { return q_pop(&((snk_sim_t *)ctx)->uplink_rx, f); }

static void update_fields(snk_sim_t *s) {
  for (int node = 0; node < N_NODES; ++node) {
    int body = node + 1;
    int link = body <= 2 ? 0 : body - 2;
    int duty = (int)s->pwm_duty[2 * link] - (int)s->pwm_duty[2 * link + 1];
    int n = body == 1 ? 4 : 2;
    for (int k = 0; k < n; ++k) {
      int i = snk_sensor_index_of((uint8_t)body, (uint8_t)k);
      mlx_model_t *m = &s->i2c_bus[node].chip[k];
      m->field[0] = 100 - 10 * i;
      m->field[1] = -7 * i;
      m->field[2] = 1500 + 40 * i + duty / 4;
    }
  }
}

snk_sim_t *snk_sim_create(int forward_sensors, uint32_t now_ms) {
  snk_sim_t *s = (snk_sim_t *)calloc(1, sizeof(snk_sim_t));
  if (!s) return NULL;
  s->forward = forward_sensors;
  s->now = now_ms;
  s->clock.ctx = s;
  s->clock.now_ms = clk_now;
  s->clock.delay_ms = clk_delay;
  s->pwm.ctx = s;
  s->pwm.set_duty = pwm_set;
  for (int n = 0; n < N_NODES; ++n) {
    for (int k = 0; k < SNK_NODE_MAX_SENSORS; ++k) {
      mlx_model_init(&s->i2c_bus[n].chip[k]);
      s->i2c_bus[n].chip[k].clock = &s->clock; /* datasheet burst timing */
    }
    s->i2c[n].ctx = &s->i2c_bus[n];
    s->i2c[n].transfer = i2c_transfer;
    s->bus_port[n].sim = s;
    s->bus_port[n].node = n;
    s->bus_link[n].ctx = &s->bus_port[n];
    s->bus_link[n].send = bus_send;
    s->bus_link[n].recv = bus_recv;
    s->bus_link[n].state = bus_state;
    s->bus_link[n].recover = bus_recover;
  }
  s->uplink.ctx = s;
  s->uplink.send = up_send;
  s->uplink.recv = up_recv;
  update_fields(s);
  snk_head_config_t cfg;
  snk_head_default_config(&cfg);
  cfg.forward_sensors = forward_sensors;
  snk_head_init(&s->head, &cfg, &s->i2c[0], &s->clock, &s->bus_link[0],
                forward_sensors ? &s->uplink : &s->bus_link[0], &s->pwm);
  for (int n = 1; n < N_NODES; ++n)
    snk_body_init(&s->body[n - 1], (uint8_t)(n + 1), &s->i2c[n], &s->clock, &s->bus_link[n],
                  SNK_NODE_DEFAULT_PERIOD_MS);
  return s;
}

void snk_sim_destroy(snk_sim_t *s) { free(s); }

void snk_sim_step(snk_sim_t *s, uint32_t now_ms) {
  /* monotonic: the delays of the last pass may have run ahead of the caller's clock */
  if ((int32_t)(now_ms - s->now) > 0) s->now = now_ms;
  update_fields(s);
  for (int n = 1; n < N_NODES; ++n) snk_body_poll(&s->body[n - 1]);
  snk_head_poll(&s->head);
}

int snk_sim_push(snk_sim_t *s, uint16_t id, uint8_t len, const uint8_t *data) {
  snk_frame_t f;
  memset(&f, 0, sizeof(f));
  f.id = id;
  f.len = len > SNK_MAX_LEN ? SNK_MAX_LEN + 1 : len; /* over-long: kept invalid */
  memcpy(f.data, data, len > SNK_MAX_LEN ? SNK_MAX_LEN : len);
  if (s->forward) return q_push(&s->uplink_rx, &f);
  int rc = 0;
  for (int n = 0; n < N_NODES; ++n) rc |= q_push(&s->rx[n], &f);
  return rc;
}

int snk_sim_pop(snk_sim_t *s, uint16_t *id, uint8_t *len, uint8_t *data) {
  snk_frame_t f;
  if (!q_pop(&s->to_host, &f)) return 0;
  *id = f.id;
  *len = f.len;
  memcpy(data, f.data, SNK_MAX_LEN);
  return 1;
}

void snk_sim_pwm(const snk_sim_t *s, uint16_t out[8]) { memcpy(out, s->pwm_duty, sizeof(s->pwm_duty)); }

void snk_sim_head_counters(const snk_sim_t *s, uint32_t out[8]) {
  const snk_head_node_t *h = &s->head;
  out[0] = h->cmds_accepted;
  out[1] = h->seq_rejects;
  out[2] = h->bad_frames;
  out[3] = h->wdt_trips;
  out[4] = h->bus_off_events;
  out[5] = h->reports_sent;
  out[6] = h->safe;
  out[7] = h->synced;
}

int snk_sim_attach_estop_store(snk_sim_t *s, const snk_store_t *store) {
  return snk_head_attach_estop_store(&s->head, store);
}

int snk_sim_head_estop(const snk_sim_t *s) { return s->head.estop; }

void snk_sim_set_bus_state(snk_sim_t *s, int state) { s->bus_state = state; }

void snk_sim_inject_i2c_failures(snk_sim_t *s, int body, int k, uint32_t n) {
  if (body < 1 || body > N_NODES || k < 0 || k >= SNK_NODE_MAX_SENSORS) return;
  s->i2c_bus[body - 1].chip[k].fail_next = n;
}
