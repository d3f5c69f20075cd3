/* ESP-IDF glue: fills the HAL tables; no protocol or safety logic here. */
#include "hal_esp32.h"

#include <string.h>

#include "driver/i2c.h"
#include "driver/ledc.h"
#include "driver/twai.h"
#include "esp_timer.h"
#include "freertos/FreeRTOS.h"
#include "freertos/task.h"
#include "lwip/sockets.h"

#define I2C_PORT I2C_NUM_0

static int i2c_transfer(void *ctx, uint8_t addr, const uint8_t *w, size_t wn, uint8_t *r, size_t rn) {
  (void)ctx;
  esp_err_t err = rn ? i2c_master_write_read_device(I2C_PORT, addr, w, wn, r, rn, pdMS_TO_TICKS(5))
                     : i2c_master_write_to_device(I2C_PORT, addr, w, wn, pdMS_TO_TICKS(5));
  return err == ESP_OK ? 0 : -1;
}

void snk_esp32_init_i2c(snk_i2c_t *out) {
  i2c_config_t c = {.mode = I2C_MODE_MASTER, .sda_io_num = 21, .scl_io_num = 22,
                    .sda_pullup_en = GPIO_PULLUP_ENABLE, .scl_pullup_en = GPIO_PULLUP_ENABLE,
                    .master.clk_speed = 400000};
  i2c_param_config(I2C_PORT, &c);
  i2c_driver_install(I2C_PORT, c.mode, 0, 0, 0);
  out->ctx = NULL;
  out->transfer = i2c_transfer;
}

static uint32_t clk_now(void *ctx) { (void)ctx; return (uint32_t)(esp_timer_get_time() / 1000); }
static void clk_delay(void *ctx, uint32_t ms) { (void)ctx; vTaskDelay(pdMS_TO_TICKS(ms ? ms : 1)); }

void snk_esp32_init_clock(snk_clock_t *out) {
  out->ctx = NULL;
  out->now_ms = clk_now;
  out->delay_ms = clk_delay;
}

static int pwm_set(void *ctx, unsigned ch, uint16_t permille) {
  (void)ctx;
  if (ch >= SNK_PWM_CHANNELS) return -1;
  uint32_t duty = (uint32_t)permille * 1023u / 1000u; /* 10-bit LEDC */
  ledc_set_duty(LEDC_LOW_SPEED_MODE, (ledc_channel_t)ch, duty);
  return ledc_update_duty(LEDC_LOW_SPEED_MODE, (ledc_channel_t)ch) == ESP_OK ? 0 : -1;
}

void snk_esp32_init_pwm(snk_pwm_t *out, const int gpio[SNK_PWM_CHANNELS]) {
  ledc_timer_config_t t = {.speed_mode = LEDC_LOW_SPEED_MODE, .duty_resolution = LEDC_TIMER_10_BIT,
                           .timer_num = LEDC_TIMER_0, .freq_hz = 1000, .clk_cfg = LEDC_AUTO_CLK};
  ledc_timer_config(&t);
  for (int ch = 0; ch < SNK_PWM_CHANNELS; ++ch) {
    ledc_channel_config_t c = {.gpio_num = gpio[ch], .speed_mode = LEDC_LOW_SPEED_MODE,
                               .channel = (ledc_channel_t)ch, .timer_sel = LEDC_TIMER_0, .duty = 0};
    ledc_channel_config(&c); /* duty 0: vented until the head says otherwise */
  }
  out->ctx = NULL;
  out->set_duty = pwm_set;
}

static int twai_send_f(void *ctx, const snk_frame_t *f) {
  (void)ctx;
  twai_message_t m = {0};
  m.identifier = f->id;
  m.data_length_code = f->len;
  memcpy(m.data, f->data, f->len);
  return twai_transmit(&m, 0) == ESP_OK ? 0 : -1;
}

static int twai_recv_f(void *ctx, snk_frame_t *f) {
  (void)ctx;
  twai_message_t m;
  if (twai_receive(&m, 0) != ESP_OK) return 0;
  if (m.extd || m.rtr || m.data_length_code > SNK_MAX_LEN) return 0;
  f->id = (uint16_t)m.identifier;
  f->len = m.data_length_code;
  memcpy(f->data, m.data, f->len);
  return 1;
}

static snk_bus_state_t twai_state_f(void *ctx) {
  (void)ctx;
  twai_status_info_t s;
  if (twai_get_status_info(&s) != ESP_OK) return SNK_BUS_OFF;
  if (s.state == TWAI_STATE_BUS_OFF || s.state == TWAI_STATE_RECOVERING) return SNK_BUS_OFF;
  return s.state == TWAI_STATE_RUNNING ? SNK_BUS_ACTIVE : SNK_BUS_PASSIVE;
}

static int twai_recover_f(void *ctx) {
  (void)ctx;
  twai_status_info_t s;
  if (twai_get_status_info(&s) == ESP_OK && s.state == TWAI_STATE_STOPPED) return twai_start();
  return twai_initiate_recovery() == ESP_OK ? 0 : -1;
}

void snk_esp32_init_twai(snk_link_t *out, int tx_gpio, int rx_gpio) {
  twai_general_config_t g = TWAI_GENERAL_CONFIG_DEFAULT(tx_gpio, rx_gpio, TWAI_MODE_NORMAL);
  twai_timing_config_t t = TWAI_TIMING_CONFIG_500KBITS();
  twai_filter_config_t f = TWAI_FILTER_CONFIG_ACCEPT_ALL();
  twai_driver_install(&g, &t, &f);
  twai_start();
  out->ctx = NULL;
  out->send = twai_send_f;
  out->recv = twai_recv_f;
  out->state = twai_state_f;
  out->recover = twai_recover_f;
}

/* UDP uplink: datagrams are buffered per poll (one frame per recv call). */
typedef struct {
  int sock;
  struct sockaddr_in peer;
  int have_peer;
  snk_frame_t rx[SNK_UDP_MAX_FRAMES];
  int rx_n, rx_i;
} udp_ctx_t;
static udp_ctx_t g_udp;

static int udp_send_f(void *ctx, const snk_frame_t *f) {
  udp_ctx_t *u = (udp_ctx_t *)ctx;
  uint8_t buf[SNK_UDP_HEADER_LEN + 3 + SNK_MAX_LEN];
  int n = snk_udp_pack(f, 1, buf, sizeof(buf)); /* one frame per datagram keeps the glue trivial */
  if (n < 0 || !u->have_peer) return -1;
  return sendto(u->sock, buf, (size_t)n, 0, (struct sockaddr *)&u->peer, sizeof(u->peer)) == n ? 0 : -1;
}

static int udp_recv_f(void *ctx, snk_frame_t *f) {
  udp_ctx_t *u = (udp_ctx_t *)ctx;
  if (u->rx_i >= u->rx_n) {
    uint8_t buf[SNK_UDP_MAX_LEN];
    struct sockaddr_in from;
    socklen_t flen = sizeof(from);
    int n = recvfrom(u->sock, buf, sizeof(buf), MSG_DONTWAIT, (struct sockaddr *)&from, &flen);
    if (n <= 0) return 0;
    int count = snk_udp_unpack(buf, (size_t)n, u->rx, SNK_UDP_MAX_FRAMES);
    if (count < 0) return 0; /* malformed datagram: dropped (frames are CRC-checked later) */
    u->peer = from;
    u->have_peer = 1;
    u->rx_n = count;
    u->rx_i = 0;
    if (count == 0) return 0;
  }
  *f = u->rx[u->rx_i++];
  return 1;
}

void snk_esp32_init_udp(snk_link_t *out, int port) {
  memset(&g_udp, 0, sizeof(g_udp));
  g_udp.sock = socket(AF_INET, SOCK_DGRAM, IPPROTO_UDP);
  struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port),
                          .sin_addr.s_addr = htonl(INADDR_ANY)};
  bind(g_udp.sock, (struct sockaddr *)&a, sizeof(a));
  out->ctx = &g_udp;
  out->send = udp_send_f;
  out->recv = udp_recv_f;
  out->state = NULL;
  out->recover = NULL;
}
