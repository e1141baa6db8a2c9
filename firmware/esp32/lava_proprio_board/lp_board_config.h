/* lp_board_config.h: the one place to configure the board (docs/hardware.md).
 * Everything the PC must agree on is here: channel count, rates, baud rate,
 * what the board sends, and, for device encoding, the calibration. */
#ifndef LP_BOARD_CONFIG_H
#define LP_BOARD_CONFIG_H

/* Sensors, in the dataset's channel order (the paper's hand: thumb, index, middle, ring). */
#define LP_N_SENSORS 4
/* 7-bit I2C addresses, set once per sensor with the library's setAddress()
 * (one sensor on the bus at a time; a new one-axis sensor answers at 0x12). */
#define LP_SENSOR_ADDRESSES {0x14, 0x15, 0x16, 0x17}
/* 1: read linear displacement (stretch, getStretchingData()); 0: bend angle (getX()). */
#define LP_READ_STRETCH 1

/* Pins of the I2C bus (ESP32 DevKitC defaults) and its clock. */
#define LP_I2C_SDA 21
#define LP_I2C_SCL 22
#define LP_I2C_HZ 400000

/* Sample rate of the readings (Hz, integer): record/run --rate must match. */
#define LP_SAMPLE_HZ 350

/* What the board sends:
 *   0 = readings only ($LP lines at LP_SAMPLE_HZ): the PC encodes (record/run, default);
 *   1 = readings and device-encoded spikes ($LS line every 1 ms): --encoding device. */
#define LP_DEVICE_ENCODING 0

/* UART baud rate (8N1): record/run --baudrate must match. 4 sensors need at
 * least 230400 for readings (15.8 kB/s) and 460800 with spikes (37 kB/s);
 * 921600 leaves room for 16 sensors of readings. */
#define LP_BAUD 921600
/* Transmit buffer (bytes); a line that does not fit is dropped, never waited for. */
#define LP_TX_BUFFER 1024

/* Device encoding only: (min, max) reading per sensor, mapped onto [0.95, 1.08] L0
 * (take them from a PC-encoded recording: lava-proprio info FILE), the fusimotor
 * drives (pps) and the seed of the spike generator (trial 0 from boot). */
#define LP_CALIBRATION {{0.0f, 10.0f}, {0.0f, 10.0f}, {0.0f, 10.0f}, {0.0f, 10.0f}}
#define LP_GAMMA_DYNAMIC 70.0f
#define LP_GAMMA_STATIC 70.0f
#define LP_SEED 0

#endif /* LP_BOARD_CONFIG_H */
