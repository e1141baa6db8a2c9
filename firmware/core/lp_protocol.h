/* lp_protocol: the serial line formats of docs/serial-protocol.md.
 *
 * Readings, one line per sample:   $LP,<timestamp_us>,<v_0>,...,<v_{C-1}>*XX\r\n
 * Spikes, one line per 1 ms step:  $LS,<timestamp_us>,<mask>*XX\r\n
 *
 * XX is the XOR of the bytes between '$' and '*' (NMEA 0183), two upper-case
 * hex digits. <mask> is the step's spikes as ceil(2C / 4) upper-case hex
 * digits, most significant first: bit 2c is the Ia afferent of sensor c,
 * bit 2c + 1 its II afferent. Formatting uses no printf (so no float printf
 * support is needed on the board) and writes at most LP_LINE_MAX bytes.
 */
#ifndef LP_PROTOCOL_H
#define LP_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Longest line the PC accepts (lava_proprio.sensors.protocol.MAX_LINE). */
#define LP_LINE_MAX 512

/* XOR of n bytes. */
uint8_t lp_checksum(const char *payload, size_t n);

/* A readings line for C values with `decimals` digits after the point
 * (0..6; values beyond +-2e9 / 10^decimals are clamped). Returns its length
 * with "\r\n" (not NUL-terminated beyond it), or 0 if buf is too small. */
size_t lp_format_readings(char *buf, size_t size, uint32_t timestamp_us, const float *values,
                          int n_channels, int decimals);

/* A spike line for a step of 2 * n_channels afferents (mask bits as above). */
size_t lp_format_spikes(char *buf, size_t size, uint32_t timestamp_us, uint32_t mask,
                        int n_channels);

/* Hex digits of a spike mask for n_channels sensors: ceil(2 n / 4). */
int lp_mask_digits(int n_channels);

#ifdef __cplusplus
}
#endif

#endif /* LP_PROTOCOL_H */
