/* WiFi station bring-up for the head node (ESP-IDF; not built on the host).
 *
 * Joins the access point set in menuconfig (Kconfig.projbuild: SNAKE_WIFI_SSID /
 * SNAKE_WIFI_PASSWORD) and blocks until DHCP gives an address, retrying forever.
 * It runs in app_main on CPU0 while the control task already runs on CPU1 with
 * the valves vented: nothing can actuate before valid commands from the PC.
 * A failing Wi-Fi/NVS/netif call aborts (ESP_ERROR_CHECK) and the chip reboots,
 * which is safe: the valves come up vented.
 * API: components/esp_wifi/include/esp_wifi.h, esp_wifi_types_generic.h (v5.5;
 * esp_wifi_types.h in v5.3): wifi_sta_config_t.ssid[32], .password[64], not
 * necessarily NUL-terminated when full.
 */
#include "sdkconfig.h"
#if CONFIG_SNAKE_ROLE_HEAD /* head only: body nodes have no Wi-Fi link */
#include <stdlib.h>
#include <string.h>

#include "esp_event.h"
#include "esp_log.h"
#include "esp_netif.h"
#include "esp_wifi.h"
#include "freertos/FreeRTOS.h"
#include "freertos/event_groups.h"
#include "mdns.h"
#include "sdkconfig.h"

#define SNK_WIFI_CONNECTED_BIT BIT0

static const char *TAG = "snk_wifi";
static EventGroupHandle_t s_wifi_events;

static void on_wifi_event(void *arg, esp_event_base_t base, int32_t id, void *data) {
  (void)arg;
  (void)data;
  if (base == WIFI_EVENT && id == WIFI_EVENT_STA_START) {
    esp_err_t err = esp_wifi_connect();
    if (err != ESP_OK) ESP_LOGW(TAG, "esp_wifi_connect: %s", esp_err_to_name(err));
  } else if (base == WIFI_EVENT && id == WIFI_EVENT_STA_DISCONNECTED) {
    xEventGroupClearBits(s_wifi_events, SNK_WIFI_CONNECTED_BIT);
    ESP_LOGW(TAG, "disconnected, retrying");
    /* keep retrying: the robot is useless without the PC link */
    esp_err_t err = esp_wifi_connect();
    if (err != ESP_OK) ESP_LOGW(TAG, "esp_wifi_connect: %s", esp_err_to_name(err));
  } else if (base == IP_EVENT && id == IP_EVENT_STA_GOT_IP) {
    const ip_event_got_ip_t *ev = (const ip_event_got_ip_t *)data;
    ESP_LOGI(TAG, "got ip " IPSTR, IP2STR(&ev->ip_info.ip));
    xEventGroupSetBits(s_wifi_events, SNK_WIFI_CONNECTED_BIT);
  }
}

/* Announce NAME.local and the _snake._udp service (espressif/mdns, see
 * idf_component.yml). A failure is logged, not fatal: the head still answers at
 * its DHCP address (serial log "got ip"). API: mdns.h of espressif/mdns 1.x:
 * mdns_init, mdns_hostname_set, mdns_instance_name_set, mdns_service_add
 * return esp_err_t. */
static void announce_mdns(void) {
  esp_err_t err = mdns_init();
  if (err == ESP_OK) err = mdns_hostname_set(CONFIG_SNAKE_MDNS_HOSTNAME);
  if (err == ESP_OK) err = mdns_instance_name_set("snake robot head node");
  mdns_txt_item_t txt[] = {{"proto", "secoc-hmac-sha256-16"}};
  if (err == ESP_OK)
    err = mdns_service_add(NULL, "_snake", "_udp", CONFIG_SNAKE_UDP_PORT, txt, sizeof(txt) / sizeof(txt[0]));
  if (err == ESP_OK)
    ESP_LOGI(TAG, "mDNS: %s.local, _snake._udp port %d", CONFIG_SNAKE_MDNS_HOSTNAME, CONFIG_SNAKE_UDP_PORT);
  else
    ESP_LOGW(TAG, "mDNS announcement failed (%s): use the address above", esp_err_to_name(err));
}

/* NVS is initialised by app_main (snk_esp32_init_nvs) before this runs. */
void snk_wifi_connect_blocking(void) {
  s_wifi_events = xEventGroupCreate();
  if (!s_wifi_events) abort();
  ESP_ERROR_CHECK(esp_netif_init());
  ESP_ERROR_CHECK(esp_event_loop_create_default());
  if (!esp_netif_create_default_wifi_sta()) abort(); /* returns NULL on failure */
  wifi_init_config_t init = WIFI_INIT_CONFIG_DEFAULT();
  ESP_ERROR_CHECK(esp_wifi_init(&init));
  ESP_ERROR_CHECK(esp_event_handler_instance_register(WIFI_EVENT, ESP_EVENT_ANY_ID, on_wifi_event,
                                                      NULL, NULL));
  ESP_ERROR_CHECK(esp_event_handler_instance_register(IP_EVENT, IP_EVENT_STA_GOT_IP,
                                                      on_wifi_event, NULL, NULL));
  wifi_config_t sta;
  memset(&sta, 0, sizeof(sta));
  /* a 32-byte SSID fills the field exactly (802.11 allows it): copy the bytes,
   * no terminator; longer credentials stop the build here, not at run time */
  _Static_assert(sizeof(CONFIG_SNAKE_WIFI_SSID) - 1 <= sizeof(sta.sta.ssid), "SSID longer than 32 bytes");
  _Static_assert(sizeof(CONFIG_SNAKE_WIFI_PASSWORD) - 1 < sizeof(sta.sta.password),
                 "Wi-Fi password longer than 63 characters");
  memcpy(sta.sta.ssid, CONFIG_SNAKE_WIFI_SSID, sizeof(CONFIG_SNAKE_WIFI_SSID) - 1);
  memcpy(sta.sta.password, CONFIG_SNAKE_WIFI_PASSWORD, sizeof(CONFIG_SNAKE_WIFI_PASSWORD) - 1);
  ESP_ERROR_CHECK(esp_wifi_set_mode(WIFI_MODE_STA));
  ESP_ERROR_CHECK(esp_wifi_set_config(WIFI_IF_STA, &sta));
  /* no modem sleep: power save adds 100+ ms of latency, more than the watchdog allows */
  ESP_ERROR_CHECK(esp_wifi_set_ps(WIFI_PS_NONE));
  ESP_ERROR_CHECK(esp_wifi_start());
  xEventGroupWaitBits(s_wifi_events, SNK_WIFI_CONNECTED_BIT, pdFALSE, pdTRUE, portMAX_DELAY);
  announce_mdns();
}
#endif /* CONFIG_SNAKE_ROLE_HEAD */
