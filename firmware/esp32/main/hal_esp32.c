/*
 * ESP-IDF glue: fills the HAL tables (hal_esp32.h). Every call below was read
 * against the ESP-IDF v5.3.3 and v5.5.1 headers named at each block; the
 * decisions they serve are in firmware/runtime/ (host-tested).
 */
#include "hal_esp32.h"

#include <errno.h>
#include <string.h>

#include "delay_plan.h"
#include "driver/i2c_master.h" /* components/esp_driver_i2c/include/driver/i2c_master.h */
#include "driver/ledc.h"       /* components/esp_driver_ledc/include/driver/ledc.h */
#include "driver/twai.h"       /* components/driver/twai/include/driver/twai.h (legacy, v5.x) */
#include "esp_log.h"
#include "esp_random.h"        /* components/esp_hw_support/include/esp_random.h */
#include "esp_rom_sys.h"       /* components/esp_rom/include/esp_rom_sys.h: esp_rom_delay_us */
#include "esp_timer.h"         /* components/esp_timer/include/esp_timer.h */
#include "freertos/FreeRTOS.h"
#include "freertos/semphr.h"
#include "freertos/task.h"
#include "lwip/sockets.h"
#include "valve_pwm.h"

static const char *TAG = "snk_hal";

/* ---- clock ---- */

static uint32_t clk_now(void *ctx) {
  (void)ctx;
  return (uint32_t)(esp_timer_get_time() / 1000); /* int64_t us since boot */
}

static void clk_delay_us(void *ctx, uint32_t us) {
  (void)ctx;
  esp_rom_delay_us(us);
}

static void clk_delay_ms(void *ctx, uint32_t ms) {
  (void)ctx;
  snk_delay_plan_t p = snk_delay_plan_ms(ms, configTICK_RATE_HZ);
  if (p.busy_us) esp_rom_delay_us(p.busy_us);
  if (p.ticks) vTaskDelay((TickType_t)p.ticks);
}

void snk_esp32_init_clock(snk_clock_t *out) {
  out->ctx = NULL;
  out->now_ms = clk_now;
  out->delay_ms = clk_delay_ms;
  out->delay_us = clk_delay_us;
}

/* ---- I2C: i2c_new_master_bus / i2c_master_bus_add_device / i2c_master_transmit(_receive),
 * timeouts in ms (int xfer_timeout_ms), independent of the tick. ---- */

#define SNK_I2C_HZ 400000
#define SNK_I2C_TIMEOUT_MS 10 /* a 10-byte MLX burst read takes ~0.3 ms at 400 kHz */
#define SNK_I2C_MAX_DEVICES 8

static i2c_master_bus_handle_t s_i2c_bus;
static struct {
  uint8_t addr;
  i2c_master_dev_handle_t dev;
} s_i2c_dev[SNK_I2C_MAX_DEVICES];
static int s_i2c_ndev;

static i2c_master_dev_handle_t i2c_dev_for(uint8_t addr) {
  for (int i = 0; i < s_i2c_ndev; ++i)
    if (s_i2c_dev[i].addr == addr) return s_i2c_dev[i].dev;
  if (!s_i2c_bus || s_i2c_ndev == SNK_I2C_MAX_DEVICES) return NULL;
  i2c_device_config_t cfg = {
      .dev_addr_length = I2C_ADDR_BIT_LEN_7,
      .device_address = addr,
      .scl_speed_hz = SNK_I2C_HZ,
  };
  i2c_master_dev_handle_t dev;
  if (i2c_master_bus_add_device(s_i2c_bus, &cfg, &dev) != ESP_OK) return NULL;
  s_i2c_dev[s_i2c_ndev].addr = addr;
  s_i2c_dev[s_i2c_ndev].dev = dev;
  ++s_i2c_ndev;
  return dev;
}

static int i2c_transfer(void *ctx, uint8_t addr, const uint8_t *w, size_t wn, uint8_t *r, size_t rn) {
  (void)ctx;
  i2c_master_dev_handle_t dev = i2c_dev_for(addr);
  if (!dev) return -1;
  esp_err_t err;
  if (wn && rn) err = i2c_master_transmit_receive(dev, w, wn, r, rn, SNK_I2C_TIMEOUT_MS);
  else if (wn) err = i2c_master_transmit(dev, w, wn, SNK_I2C_TIMEOUT_MS);
  else if (rn) err = i2c_master_receive(dev, r, rn, SNK_I2C_TIMEOUT_MS);
  else return -1;
  return err == ESP_OK ? 0 : -1;
}

esp_err_t snk_esp32_init_i2c(snk_i2c_t *out, int sda_gpio, int scl_gpio) {
  out->ctx = NULL;
  out->transfer = i2c_transfer;
  i2c_master_bus_config_t cfg = {
      .i2c_port = I2C_NUM_0,
      .sda_io_num = (gpio_num_t)sda_gpio,
      .scl_io_num = (gpio_num_t)scl_gpio,
      .clk_source = I2C_CLK_SRC_DEFAULT,
      .glitch_ignore_cnt = 7, /* the header's typical value */
      .flags.enable_internal_pullup = 0, /* ~45 kOhm is too weak at 400 kHz: 2.2-4.7 kOhm on the board */
  };
  esp_err_t err = i2c_new_master_bus(&cfg, &s_i2c_bus);
  if (err != ESP_OK) {
    s_i2c_bus = NULL;
    ESP_LOGE(TAG, "i2c_new_master_bus: %s", esp_err_to_name(err));
  }
  return err;
}

/* ---- valve PWM: ledc_timer_config / ledc_channel_config / ledc_set_duty_with_hpoint /
 * ledc_update_duty. ledc.h: duty in [0, 2^res] (2^res = full on), hpoint in
 * [0, 2^res - 1]; set_duty and update_duty are not thread-safe, hence the mutex
 * (the fail-safe timer task and the control task both write duties). ---- */

#define SNK_LEDC_MODE LEDC_LOW_SPEED_MODE
#define SNK_LEDC_TIMER LEDC_TIMER_0
#define SNK_APB_HZ 80000000u /* LEDC_USE_APB_CLK: APB is 80 MHz on the ESP32 */

static SemaphoreHandle_t s_pwm_lock;
static unsigned s_pwm_res;
static uint32_t s_pwm_unlocked_vents;

static int pwm_set(void *ctx, unsigned ch, uint16_t permille) {
  (void)ctx;
  if (ch >= SNK_PWM_CHANNELS || !s_pwm_lock) return -1;
  uint32_t duty = snk_pwm_duty_counts(permille, s_pwm_res);
  uint32_t hpoint = snk_pwm_hpoint(ch, SNK_PWM_CHANNELS, duty, s_pwm_res);
  int locked = xSemaphoreTake(s_pwm_lock, (TickType_t)snk_timeout_ticks(2, configTICK_RATE_HZ)) == pdTRUE;
  if (!locked) {
    if (duty != 0) return -1; /* never drive a valve without the lock ... */
    ++s_pwm_unlocked_vents;   /* ... but always vent */
  }
  esp_err_t err = ledc_set_duty_with_hpoint(SNK_LEDC_MODE, (ledc_channel_t)ch, duty, hpoint);
  if (err == ESP_OK) err = ledc_update_duty(SNK_LEDC_MODE, (ledc_channel_t)ch);
  if (locked) xSemaphoreGive(s_pwm_lock);
  return err == ESP_OK ? 0 : -1;
}

esp_err_t snk_esp32_init_pwm(snk_pwm_t *out, const int gpio[SNK_PWM_CHANNELS], uint32_t freq_hz) {
  out->ctx = NULL;
  out->set_duty = pwm_set;
  int res = snk_pwm_resolution(SNK_APB_HZ, freq_hz);
  if (res < 0) return ESP_ERR_INVALID_ARG;
  s_pwm_res = (unsigned)res;
  ledc_timer_config_t t = {
      .speed_mode = SNK_LEDC_MODE,
      .duty_resolution = (ledc_timer_bit_t)res,
      .timer_num = SNK_LEDC_TIMER,
      .freq_hz = freq_hz,
      .clk_cfg = LEDC_USE_APB_CLK,
  };
  esp_err_t err = ledc_timer_config(&t);
  if (err != ESP_OK) {
    ESP_LOGE(TAG, "ledc_timer_config(%u Hz, %d bit): %s", (unsigned)freq_hz, res, esp_err_to_name(err));
    return err;
  }
  for (unsigned ch = 0; ch < SNK_PWM_CHANNELS; ++ch) {
    ledc_channel_config_t c = {
        .gpio_num = gpio[ch],
        .speed_mode = SNK_LEDC_MODE,
        .channel = (ledc_channel_t)ch,
        .intr_type = LEDC_INTR_DISABLE,
        .timer_sel = SNK_LEDC_TIMER,
        .duty = 0, /* vented */
        .hpoint = (int)snk_pwm_hpoint(ch, SNK_PWM_CHANNELS, 0, s_pwm_res),
    };
    err = ledc_channel_config(&c);
    if (err != ESP_OK) {
      ESP_LOGE(TAG, "ledc_channel_config(ch %u, GPIO%d): %s", ch, gpio[ch], esp_err_to_name(err));
      return err;
    }
  }
  s_pwm_lock = xSemaphoreCreateMutex();
  return s_pwm_lock ? ESP_OK : ESP_ERR_NO_MEM;
}

/* ---- TWAI: twai_driver_install / twai_start / twai_initiate_recovery /
 * twai_get_status_info / twai_read_alerts / twai_transmit / twai_receive
 * (driver/twai.h, v5.3-v5.5). Recovery ends in TWAI_STATE_STOPPED: the CAN
 * monitor then calls start(). ---- */

#define SNK_TWAI_RX_QUEUE 32 /* >= 8 ms of a saturated 500 kbit/s bus at the 1 ms loop */
#define SNK_TWAI_TX_QUEUE 16 /* one head report pass is <= 2 frames on CAN */
#define SNK_TWAI_ALERTS                                                                        \
  (TWAI_ALERT_ERR_PASS | TWAI_ALERT_BUS_ERROR | TWAI_ALERT_BUS_OFF | TWAI_ALERT_BUS_RECOVERED | \
   TWAI_ALERT_RX_QUEUE_FULL | TWAI_ALERT_RX_FIFO_OVERRUN | TWAI_ALERT_ABOVE_ERR_WARN |          \
   TWAI_ALERT_ERR_ACTIVE)

static struct {
  int tx_gpio, rx_gpio;
  int installed;
  uint32_t rx_lost;     /* rx_missed_count + rx_overrun_count of the last status read */
  uint32_t bus_errors;  /* bus_error_count */
  uint32_t alerts_seen; /* OR of every alert read */
} s_twai;

static esp_err_t twai_install(void) {
  twai_general_config_t g =
      TWAI_GENERAL_CONFIG_DEFAULT((gpio_num_t)s_twai.tx_gpio, (gpio_num_t)s_twai.rx_gpio, TWAI_MODE_NORMAL);
  g.rx_queue_len = SNK_TWAI_RX_QUEUE;
  g.tx_queue_len = SNK_TWAI_TX_QUEUE;
  g.alerts_enabled = SNK_TWAI_ALERTS;
  twai_timing_config_t t = TWAI_TIMING_CONFIG_500KBITS();
  twai_filter_config_t f = TWAI_FILTER_CONFIG_ACCEPT_ALL();
  esp_err_t err = twai_driver_install(&g, &t, &f);
  s_twai.installed = err == ESP_OK;
  return err;
}

static int twai_send_f(void *ctx, const snk_frame_t *f) {
  (void)ctx;
  if (f->len > SNK_MAX_LEN) return -1;
  twai_message_t m;
  memset(&m, 0, sizeof(m)); /* standard 11-bit data frame */
  m.identifier = f->id;
  m.data_length_code = f->len;
  memcpy(m.data, f->data, f->len);
  return twai_transmit(&m, 0) == ESP_OK ? 0 : -1; /* never block the loop on a full queue */
}

static int twai_recv_f(void *ctx, snk_frame_t *f) {
  (void)ctx;
  for (int i = 0; i <= SNK_TWAI_RX_QUEUE; ++i) {
    twai_message_t m;
    esp_err_t err = twai_receive(&m, 0);
    if (err == ESP_ERR_TIMEOUT) return 0; /* queue empty */
    if (err != ESP_OK) return -1;
    /* not ours (extended/remote/oversized): skip it, keep draining */
    if (m.extd || m.rtr || m.data_length_code > SNK_MAX_LEN) continue;
    f->id = (uint16_t)m.identifier;
    f->len = m.data_length_code;
    memcpy(f->data, m.data, f->len);
    return 1;
  }
  return 0;
}

static snk_bus_state_t twai_state_f(void *ctx) {
  (void)ctx;
  if (!s_twai.installed) return SNK_BUS_STOPPED;
  uint32_t alerts = 0;
  if (twai_read_alerts(&alerts, 0) == ESP_OK) s_twai.alerts_seen |= alerts; /* ESP_ERR_TIMEOUT: none */
  twai_status_info_t s;
  if (twai_get_status_info(&s) != ESP_OK) return SNK_BUS_STOPPED;
  s_twai.rx_lost = s.rx_missed_count + s.rx_overrun_count;
  s_twai.bus_errors = s.bus_error_count;
  switch (s.state) {
    case TWAI_STATE_STOPPED: return SNK_BUS_STOPPED;
    case TWAI_STATE_BUS_OFF: return SNK_BUS_OFF;
    case TWAI_STATE_RECOVERING: return SNK_BUS_RECOVERING;
    case TWAI_STATE_RUNNING: break;
  }
  /* ISO 11898-1: error passive at TEC or REC >= 128; the alert catches a
   * passive episode that ended between two passes */
  if (s.tx_error_counter >= 128 || s.rx_error_counter >= 128 || (alerts & TWAI_ALERT_ERR_PASS))
    return SNK_BUS_PASSIVE;
  return SNK_BUS_ACTIVE;
}

static int twai_recover_f(void *ctx) {
  (void)ctx;
  return twai_initiate_recovery() == ESP_OK ? 0 : -1;
}

static int twai_start_f(void *ctx) {
  (void)ctx;
  if (!s_twai.installed && twai_install() != ESP_OK) return -1;
  return twai_start() == ESP_OK ? 0 : -1;
}

static uint32_t twai_lost_f(void *ctx) {
  (void)ctx;
  return s_twai.rx_lost;
}

esp_err_t snk_esp32_init_twai(snk_link_t *out, int tx_gpio, int rx_gpio) {
  s_twai.tx_gpio = tx_gpio;
  s_twai.rx_gpio = rx_gpio;
  out->ctx = NULL;
  out->send = twai_send_f;
  out->recv = twai_recv_f;
  out->state = twai_state_f;
  out->recover = twai_recover_f;
  out->start = twai_start_f;
  out->rx_lost = twai_lost_f;
  esp_err_t err = twai_install();
  if (err == ESP_OK) err = twai_start();
  if (err != ESP_OK) ESP_LOGE(TAG, "TWAI install/start: %s (retried)", esp_err_to_name(err));
  return err;
}

/* ---- fail-safe one-shot: esp_timer_create / esp_timer_restart /
 * esp_timer_start_once (ESP_ERR_INVALID_STATE: restart of a timer that is not
 * running, start_once of one that is). The callback runs in the esp_timer task
 * (dispatch ESP_TIMER_TASK), pinned to CPU0 by sdkconfig.defaults. ---- */

static esp_timer_handle_t s_vent_timer;

static void vent_cb(void *arg) { snk_failsafe_expire((snk_failsafe_t *)arg); }

static int oneshot_arm(void *ctx, uint32_t ms) {
  (void)ctx;
  uint64_t us = (uint64_t)ms * 1000u;
  esp_err_t err = esp_timer_restart(s_vent_timer, us);
  if (err == ESP_ERR_INVALID_STATE) err = esp_timer_start_once(s_vent_timer, us);
  return err == ESP_OK ? 0 : -1;
}

esp_err_t snk_esp32_init_oneshot(snk_oneshot_t *out, snk_failsafe_t *fs) {
  esp_timer_create_args_t a = {
      .callback = vent_cb,
      .arg = fs,
      .dispatch_method = ESP_TIMER_TASK,
      .name = "snk_vent",
  };
  out->ctx = NULL;
  out->arm = oneshot_arm;
  return esp_timer_create(&a, &s_vent_timer);
}

/* ---- UDP socket (lwIP BSD sockets): non-blocking recvfrom (MSG_DONTWAIT), the
 * reply address is the sender of the last authentic, fresh datagram
 * (runtime/udp_link.c calls keep_sender only for those). ---- */

static struct {
  volatile int sock; /* -1 until snk_esp32_open_udp */
  struct sockaddr_in from, peer;
  int have_peer;
} s_udp = {.sock = -1};

static int dgram_recv(void *ctx, uint8_t *buf, size_t cap) {
  (void)ctx;
  int sock = s_udp.sock;
  if (sock < 0) return SNK_DGRAM_NONE;
  socklen_t flen = sizeof(s_udp.from);
  int n = recvfrom(sock, buf, cap, MSG_DONTWAIT, (struct sockaddr *)&s_udp.from, &flen);
  if (n >= 0) return n;
  return (errno == EAGAIN || errno == EWOULDBLOCK) ? SNK_DGRAM_NONE : -2;
}

static void dgram_keep_sender(void *ctx) {
  (void)ctx;
  s_udp.peer = s_udp.from;
  s_udp.have_peer = 1;
}

static int dgram_send(void *ctx, const uint8_t *buf, size_t n) {
  (void)ctx;
  int sock = s_udp.sock;
  if (sock < 0 || !s_udp.have_peer) return -1;
  int sent = sendto(sock, buf, n, 0, (const struct sockaddr *)&s_udp.peer, sizeof(s_udp.peer));
  return sent == (int)n ? 0 : -1;
}

/* a session HELLO's answer: to its sender, which does not become the peer */
static int dgram_reply(void *ctx, const uint8_t *buf, size_t n) {
  (void)ctx;
  int sock = s_udp.sock;
  if (sock < 0) return -1;
  int sent = sendto(sock, buf, n, 0, (const struct sockaddr *)&s_udp.from, sizeof(s_udp.from));
  return sent == (int)n ? 0 : -1;
}

void snk_esp32_init_dgram(snk_dgram_t *out) {
  out->ctx = NULL;
  out->recv = dgram_recv;
  out->keep_sender = dgram_keep_sender;
  out->send = dgram_send;
  out->reply = dgram_reply;
}

/* ---- hardware RNG (components/esp_hw_support/include/esp_random.h): true random
 * with the radio on, which the caller waits for (the epoch is drawn after Wi-Fi
 * is up); esp_fill_random returns nothing, so this cannot fail. ---- */
static int rng_fill(void *ctx, uint8_t *buf, size_t n) {
  (void)ctx;
  esp_fill_random(buf, n);
  return 0;
}

void snk_esp32_init_rng(snk_rng_t *out) {
  out->ctx = NULL;
  out->fill = rng_fill;
}

esp_err_t snk_esp32_open_udp(int port) {
  int sock = socket(AF_INET, SOCK_DGRAM, IPPROTO_UDP);
  if (sock < 0) {
    ESP_LOGE(TAG, "socket: errno %d", errno);
    return ESP_FAIL;
  }
  struct sockaddr_in a;
  memset(&a, 0, sizeof(a));
  a.sin_family = AF_INET;
  a.sin_port = htons((uint16_t)port);
  a.sin_addr.s_addr = htonl(INADDR_ANY);
  if (bind(sock, (struct sockaddr *)&a, sizeof(a)) != 0) {
    ESP_LOGE(TAG, "bind(%d): errno %d", port, errno);
    close(sock);
    return ESP_FAIL;
  }
  s_udp.sock = sock; /* published last: the control task starts reading now */
  return ESP_OK;
}
