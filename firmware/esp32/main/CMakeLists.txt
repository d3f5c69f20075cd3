idf_component_register(
  SRCS "app_main.c" "hal_esp32.c" "wifi_esp32.c"
       "../../common/protocol.c" "../../sensor_node/mlx90393_driver.c"
       "../../sensor_node/sensor_node.c" "../../head_node/head_node.c"
  INCLUDE_DIRS "." "../../common" "../../hal" "../../sensor_node" "../../head_node"
  REQUIRES driver esp_timer esp_wifi nvs_flash lwip)
