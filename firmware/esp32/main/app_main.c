/*
 * Entry point (ESP-IDF v5.3-v5.5). The node role is the Kconfig choice
 * SNAKE_ROLE (CONFIG_SNAKE_BODY: 1 = head, 2..5 = body nodes); see ../README.md.
 *
 * Tasks:
 *   snk_ctl   CPU1, priority CONFIG_SNAKE_CONTROL_TASK_PRIORITY (10): brings up
 *             the hardware (pins checked, valves vented first), then runs the
 *             node logic every CONFIG_SNAKE_CONTROL_PERIOD_MS (1 ms) with
 *             xTaskDelayUntil, feeding the task watchdog (1 s, panic) each pass.
 *             The TWAI and I2C interrupts are allocated on CPU1 with it.
 *   app_main  CPU0: starts snk_ctl, then (head) joins Wi-Fi and opens the UDP
 *             socket; the control task runs, vented, meanwhile.
 *   esp_timer CPU0 (ESP-IDF): runs the fail-safe one-shot that vents all
 *             valves 100 ms after the last fresh command, stalled loop or not.
 * Head sessions: the ESTOP latch comes back from NVS before the first pass; the
 * random epoch of this boot (esp_fill_random, components/esp_hw_support/include/
 * esp_random.h: true random once the radio is on) is drawn by the control task
 * once app_main reports the socket open, after Wi-Fi; until then nothing is
 * accepted (common/secoc.h).
 * API: freertos/task.h (xTaskCreatePinnedToCore, xTaskDelayUntil),
 * components/esp_system/include/esp_task_wdt.h (esp_task_wdt_add/reset).
 */
#include <inttypes.h>
#include <stdlib.h>
#include <string.h>

#include "esp_idf_version.h"
#include "esp_log.h"
#include "esp_task_wdt.h"
#include "freertos/FreeRTOS.h"
#include "freertos/task.h"
#include "hal_esp32.h"
#include "pin_map.h"
#include "sdkconfig.h"

#if ESP_IDF_VERSION < ESP_IDF_VERSION_VAL(5, 3, 0) || ESP_IDF_VERSION >= ESP_IDF_VERSION_VAL(6, 0, 0)
#error "snake firmware supports ESP-IDF v5.3 to v5.5 (firmware/esp32/README.md)"
#endif
#if (CONFIG_FREERTOS_HZ * CONFIG_SNAKE_CONTROL_PERIOD_MS) % 1000 != 0
#error "the control period must be a whole number of ticks: use sdkconfig.defaults (CONFIG_FREERTOS_HZ=1000)"
#endif
#if CONFIG_FREERTOS_UNICORE
#error "the control task needs CPU1"
#endif

#define SNK_BODY CONFIG_SNAKE_BODY
#if SNK_BODY < 1 || SNK_BODY > 5
#error "CONFIG_SNAKE_BODY must be 1..5 (menuconfig: Snake robot -> Node role)"
#endif

#if SNK_BODY == 1
#include "head_node.h"
#include "secoc.h"
#include "udp_link.h"
extern void snk_wifi_connect_blocking(void); /* wifi_esp32.c */
#else
#include "body_node.h"
#endif

#define SNK_CTL_STACK 6144
#define SNK_STATS_EVERY_MS 10000

static const char *TAG = "snk";

static snk_i2c_t s_i2c;
static snk_clock_t s_clk;
static snk_link_t s_bus;
#if SNK_BODY == 1
static snk_pwm_t s_pwm;
static snk_oneshot_t s_oneshot;
static snk_failsafe_t s_failsafe;
static snk_dgram_t s_dgram;
static snk_udp_link_t s_uplink;
static snk_store_t s_estop_store;
static volatile int s_key_ok;   /* set by the control task once the link key is loaded */
static volatile int s_udp_open; /* set by app_main once Wi-Fi is up and the socket bound */
static snk_head_node_t s_head;
#else
static snk_body_node_t s_body;
#endif

static const snk_pin_map_t s_pins = {
    {CONFIG_SNAKE_PIN_VALVE_L1_LEFT, CONFIG_SNAKE_PIN_VALVE_L1_RIGHT, CONFIG_SNAKE_PIN_VALVE_L2_LEFT,
     CONFIG_SNAKE_PIN_VALVE_L2_RIGHT, CONFIG_SNAKE_PIN_VALVE_L3_LEFT, CONFIG_SNAKE_PIN_VALVE_L3_RIGHT,
     CONFIG_SNAKE_PIN_VALVE_L4_LEFT, CONFIG_SNAKE_PIN_VALVE_L4_RIGHT},
    CONFIG_SNAKE_PIN_CAN_TX,
    CONFIG_SNAKE_PIN_CAN_RX,
    CONFIG_SNAKE_PIN_I2C_SDA,
    CONFIG_SNAKE_PIN_I2C_SCL,
};

/* Nothing is driven: pins unfit or valves not drivable. Stay here (the task is
 * not subscribed to the watchdog, so this is a visible halt, not a reboot loop). */
static void halt(const char *why) {
  ESP_LOGE(TAG, "halted, nothing driven: %s", why);
  for (;;) vTaskDelay(pdMS_TO_TICKS(1000));
}

static void log_events(unsigned ev, const snk_can_monitor_t *can) {
  if (ev & SNK_CAN_EV_WENT_OFF) ESP_LOGW(TAG, "CAN lost (state %d), recovering", (int)can->state);
  if (ev & SNK_CAN_EV_RECOVERED) ESP_LOGW(TAG, "CAN back after %" PRIu32 " outage(s)", can->off_events);
  if (ev & SNK_CAN_EV_PASSIVE) ESP_LOGW(TAG, "CAN error-passive (%" PRIu32 " times)", can->passive_events);
}

static void control_task(void *arg) {
  (void)arg;
  char why[96];
  if (snk_pin_map_check(&s_pins, why, sizeof(why)) != 0) halt(why);
  snk_esp32_init_clock(&s_clk);
#if SNK_BODY == 1
  /* valves first: every channel at duty 0 before anything else runs */
  esp_err_t err = snk_esp32_init_pwm(&s_pwm, s_pins.valve, CONFIG_SNAKE_VALVE_PWM_HZ);
  if (err != ESP_OK) halt("valve PWM init failed");
  err = snk_esp32_init_oneshot(&s_oneshot, &s_failsafe);
  if (err != ESP_OK) halt("fail-safe timer init failed");
  if (snk_failsafe_init(&s_failsafe, &s_pwm, &s_oneshot, CONFIG_SNAKE_VALVE_TIMEOUT_MS) != 0)
    halt("could not vent every valve");
#endif
  (void)snk_esp32_init_i2c(&s_i2c, s_pins.i2c_sda, s_pins.i2c_scl); /* failure: sensors FAULT */
  (void)snk_esp32_init_twai(&s_bus, s_pins.can_tx, s_pins.can_rx);  /* failure: retried by start() */
#if SNK_BODY == 1
  {
    /* authenticated only: without a key the valves stay vented and no socket opens */
    uint8_t key[SNK_AUTH_KEY_LEN];
    if (snk_esp32_load_link_key(key) != ESP_OK) halt("no link key provisioned (docs/robot.md)");
    snk_esp32_init_dgram(&s_dgram);
    /* commands expire after the vent timeout; nothing is accepted before the epoch */
    snk_udp_link_init(&s_uplink, &s_dgram, key, &s_clk, CONFIG_SNAKE_VALVE_TIMEOUT_MS);
    memset(key, 0, sizeof(key));
    s_key_ok = 1;
  }
  snk_head_config_t cfg;
  snk_head_default_config(&cfg);
  cfg.watchdog_ms = CONFIG_SNAKE_VALVE_TIMEOUT_MS;
  snk_head_init(&s_head, &cfg, &s_i2c, &s_clk, &s_bus, &s_uplink.link, &s_pwm);
  snk_head_attach_failsafe(&s_head, &s_failsafe);
  /* the ESTOP latch of the last boot (an unreadable one keeps the stop latched) */
  snk_esp32_init_estop_store(&s_estop_store);
  int latch = snk_head_attach_estop_store(&s_head, &s_estop_store);
  if (s_head.estop) ESP_LOGW(TAG, "ESTOP latched from before this boot (load %d): release it", latch);
  int session_begun = 0;
  const snk_can_monitor_t *can = &s_head.can;
#else
  snk_body_init(&s_body, SNK_BODY, &s_i2c, &s_clk, &s_bus, SNK_NODE_DEFAULT_PERIOD_MS);
  const snk_can_monitor_t *can = &s_body.can;
#endif
  esp_err_t wdt = esp_task_wdt_add(NULL);
  if (wdt != ESP_OK) ESP_LOGE(TAG, "esp_task_wdt_add: %s", esp_err_to_name(wdt));
  ESP_LOGI(TAG, "body %d: control loop every %d ms on CPU%d, priority %d", SNK_BODY,
           CONFIG_SNAKE_CONTROL_PERIOD_MS, xPortGetCoreID(), CONFIG_SNAKE_CONTROL_TASK_PRIORITY);
  const TickType_t period = pdMS_TO_TICKS(CONFIG_SNAKE_CONTROL_PERIOD_MS);
  TickType_t last = xTaskGetTickCount();
  uint32_t overruns = 0, stats_at = s_clk.now_ms(NULL);
  for (;;) {
#if SNK_BODY == 1
    if (!session_begun && s_udp_open) {
      /* this boot's epoch, from the hardware RNG now that the radio is on; drawn in
       * this task, the only one that touches s_uplink */
      snk_rng_t rng;
      snk_esp32_init_rng(&rng);
      /* a failed draw leaves the link refusing everything (vented) and is retried */
      session_begun = snk_udp_link_begin(&s_uplink, &rng) == 0;
      if (session_begun)
        ESP_LOGI(TAG, "robot session %08" PRIx32 "%08" PRIx32, (uint32_t)(s_uplink.epoch >> 32),
                 (uint32_t)s_uplink.epoch);
      else
        ESP_LOGE(TAG, "no session epoch from the RNG: retrying");
    }
    unsigned ev = snk_head_poll(&s_head);
#else
    unsigned ev = snk_body_poll(&s_body);
#endif
    if (ev) log_events(ev, can);
    if (wdt == ESP_OK && esp_task_wdt_reset() != ESP_OK) wdt = ESP_FAIL; /* the watchdog then fires */
    uint32_t now = s_clk.now_ms(NULL);
    if ((uint32_t)(now - stats_at) >= SNK_STATS_EVERY_MS) {
      stats_at = now;
#if SNK_BODY == 1
      ESP_LOGI(TAG, "cmds %" PRIu32 " wdt %" PRIu32 " failsafe %" PRIu32 " bad %" PRIu32 " lost %" PRIu32
                    " pwm_err %" PRIu32 " udp junk %" PRIu32 " forged %" PRIu32 " replayed %" PRIu32
                    " expired %" PRIu32 " busy %" PRIu32 " takeovers %" PRIu32 " nvs_err %" PRIu32
                    " overruns %" PRIu32,
               s_head.cmds_accepted, s_head.wdt_trips, s_head.failsafe_trips, s_head.bad_frames,
               can->rx_lost, s_head.pwm_errors, s_uplink.malformed + s_uplink.empty,
               s_uplink.unauthenticated, s_uplink.replayed, s_uplink.stale, s_uplink.busy,
               s_uplink.takeovers, s_head.store_errors, overruns);
#else
      ESP_LOGI(TAG, "samples %" PRIu32 " i2c err %" PRIu32 " held %" PRIu32 " lost %" PRIu32
                    " overruns %" PRIu32,
               s_body.node.samples, snk_sensor_node_errors(&s_body.node), s_body.held_while_down,
               can->rx_lost, overruns);
#endif
    }
    if (xTaskDelayUntil(&last, period) == pdFALSE) ++overruns; /* the pass took longer than a period */
  }
}

void app_main(void) {
#if SNK_BODY == 1
  /* before the control task (which reads the link key) and Wi-Fi (calibration data) */
  esp_err_t nvs = snk_esp32_init_nvs();
  if (nvs != ESP_OK) ESP_LOGE(TAG, "nvs_flash_init: %s (the key can only come from sdkconfig)",
                              esp_err_to_name(nvs));
#endif
  /* xTaskCreatePinnedToCore returns pdPASS or errCOULD_NOT_ALLOCATE_REQUIRED_MEMORY */
  if (xTaskCreatePinnedToCore(control_task, "snk_ctl", SNK_CTL_STACK, NULL,
                              CONFIG_SNAKE_CONTROL_TASK_PRIORITY, NULL, 1) != pdPASS) {
    ESP_LOGE(TAG, "cannot create the control task; rebooting");
    abort(); /* reboot: valves come up vented */
  }
#if SNK_BODY == 1
  snk_wifi_connect_blocking();
  while (!s_key_ok) vTaskDelay(pdMS_TO_TICKS(100)); /* no key: the control task halted */
  while (snk_esp32_open_udp(CONFIG_SNAKE_UDP_PORT) != ESP_OK) vTaskDelay(pdMS_TO_TICKS(1000));
  s_udp_open = 1; /* the control task draws the session epoch now (radio on: true random) */
  ESP_LOGI(TAG, "UDP port %d open", CONFIG_SNAKE_UDP_PORT);
#endif
}
