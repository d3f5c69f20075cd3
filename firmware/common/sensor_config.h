/*
 * The ONE MLX90393 configuration of the robot's tactile sensors. The sensor
 * nodes boot with it (mlx_default_config), the C++ core's Mlx90393Config
 * defaults to it (so the host, the Python simulator and the calibration tools
 * convert counts with exactly these settings), and the host sends it as
 * SENSOR_CONFIG at start and checks every node's echo against it.
 *
 * Why these values (derivation in docs/tactile.md, "Sensor configuration"):
 * the dipole/elastomer model of python/snake/tactile/dipole.py puts the resting
 * field at Bz ~ 14.0 mT and, at the design load (3 N normal with a shear of up
 * to 0.5 x normal), |Bx|,|By| <= 14.0 mT and Bz <= 36.6 mT.
 *   GAIN_SEL 3, HALLCONF 0xC, RES 2: 1.502 / 2.420 uT/LSB (datasheet rev. 011
 *   Table 17, 25 degC), usable +-22000 LSB = +-33.0 mT (XY) / +-53.2 mT (Z):
 *   margins 2.4x (XY) and 1.45x (Z) over the design load.
 *   RES 2 (unsigned, 0x8000 = 0 field) rather than RES 0/1: its output does
 *   not wrap, so a field beyond the usable range is detected and flagged
 *   (SNK_SENSOR_FLAG_SATURATED) instead of turning into a wrong value.
 *   OSR 2, DIG_FILT 2: T_CONVM = 67 + 64*4*(2+4) = 1603 us per axis (rev. 011
 *   Table 8; Table 19: 5.30 ms typical for TXYZ); one XYZ burst period <= 5.57 ms
 *   at the Max column and the main oscillator's +10 %, well inside the nodes'
 *   20 ms sample period. (OSR, DIG_FILT) = (2, 2) is a permitted pair.
 *   BURST_DATA_RATE 0: back-to-back conversions, so every 20 ms read finds a
 *   fresh sample (data-ready high).
 */
#ifndef SNAKE_FIRMWARE_SENSOR_CONFIG_H
#define SNAKE_FIRMWARE_SENSOR_CONFIG_H

#define SNK_MLX_GAIN_SEL 3
#define SNK_MLX_HALLCONF 0xC
#define SNK_MLX_RES_XYZ 2 /* RES_X = RES_Y = RES_Z */
#define SNK_MLX_OSR 2
#define SNK_MLX_OSR2 0
#define SNK_MLX_DIG_FILT 2
#define SNK_MLX_BURST_DATA_RATE 0

/* Chip facts both the nodes (clip + flag) and the core (conversion, saturation)
 * use: the usable output range at RES 2 and RES 3 (datasheet rev. 011 Table 21,
 * TCMP_EN = 0); RES 0/1 use the whole int16. */
#define SNK_MLX_USABLE_RES2 22000
#define SNK_MLX_USABLE_RES3 11000

#endif /* SNAKE_FIRMWARE_SENSOR_CONFIG_H */
