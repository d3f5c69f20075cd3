/* Entry point: build with -DSNK_BODY=1 (head) or 2..5 (body nodes). */
#include "freertos/FreeRTOS.h"
#include "freertos/task.h"
#include "hal_esp32.h"
#include "head_node.h"
#include "sensor_node.h"

#ifndef SNK_BODY
#define SNK_BODY 1
#endif

static snk_i2c_t i2c;
static snk_clock_t clk;
static snk_link_t bus;

#if SNK_BODY == 1
static snk_link_t uplink;
static snk_pwm_t pwm;
static snk_head_node_t head;
static const int valve_gpio[SNK_PWM_CHANNELS] = {25, 26, 27, 14, 12, 13, 32, 33};
extern void snk_wifi_connect_blocking(void); /* wifi_esp32.c: join the AP set in menuconfig */
#else
static snk_sensor_node_t node;
#endif

void app_main(void) {
  snk_esp32_init_i2c(&i2c);
  snk_esp32_init_clock(&clk);
  snk_esp32_init_twai(&bus, 5, 4);
#if SNK_BODY == 1
  snk_esp32_init_pwm(&pwm, valve_gpio); /* all channels start at duty 0 (vented) */
  snk_wifi_connect_blocking();
  snk_esp32_init_udp(&uplink, 9750);
  snk_head_config_t cfg;
  snk_head_default_config(&cfg);
  snk_head_init(&head, &cfg, &i2c, &clk, &bus, &uplink, &pwm);
  for (;;) {
    snk_head_poll(&head);
    vTaskDelay(1); /* 1 tick (1 ms at CONFIG_FREERTOS_HZ=1000) scheduler period */
  }
#else
  snk_sensor_node_init(&node, SNK_BODY, &i2c, &clk, &bus, SNK_NODE_DEFAULT_PERIOD_MS);
  snk_frame_t f;
  for (;;) {
    while (bus.recv(bus.ctx, &f) > 0) snk_sensor_node_handle(&node, &f);
    snk_sensor_node_poll(&node);
    vTaskDelay(1);
  }
#endif
}
