# Node role: the Kconfig choice SNAKE_ROLE (idf.py menuconfig -> Snake robot ->
# Node role, or an sdkconfig.defaults line per role, README.md) sets
# CONFIG_SNAKE_BODY, which app_main.c reads from sdkconfig.h.
set(fw ../..)
idf_component_register(
  SRCS "app_main.c" "hal_esp32.c" "wifi_esp32.c" "link_key_esp32.c"
       "${fw}/common/protocol.c" "${fw}/common/secoc.c"
       "${fw}/sensor_node/mlx90393_driver.c" "${fw}/sensor_node/sensor_node.c"
       "${fw}/head_node/head_node.c" "${fw}/body_node/body_node.c"
       "${fw}/runtime/can_monitor.c" "${fw}/runtime/failsafe.c" "${fw}/runtime/link_drain.c"
       "${fw}/runtime/udp_link.c" "${fw}/runtime/delay_plan.c" "${fw}/runtime/valve_pwm.c"
       "${fw}/runtime/pin_map.c"
  INCLUDE_DIRS "." "${fw}/common" "${fw}/hal" "${fw}/sensor_node" "${fw}/head_node"
               "${fw}/body_node" "${fw}/runtime"
  # driver: legacy TWAI (driver/twai.h) in v5.3-v5.5; esp_driver_*: I2C master,
  # LEDC and GPIO; esp_system: esp_task_wdt.h; esp_rom: esp_rom_delay_us;
  # mbedtls: HMAC-SHA256 of common/secoc.c (mbedtls/md.h). espressif/mdns comes
  # from idf_component.yml (the component manager adds it to the requirements).
  # esp_hw_support: esp_random.h (the session epoch).
  REQUIRES driver esp_driver_i2c esp_driver_ledc esp_driver_gpio esp_timer esp_system esp_rom
           esp_hw_support
           esp_wifi esp_netif esp_event nvs_flash lwip freertos log mbedtls)
