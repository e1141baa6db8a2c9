#include "lp_protocol.h"

static const char HEX[] = "0123456789ABCDEF";

uint8_t lp_checksum(const char *payload, size_t n)
{
    uint8_t c = 0;
    for (size_t i = 0; i < n; ++i)
        c ^= (uint8_t)payload[i];
    return c;
}

/* Append the decimal digits of v; returns the new position. */
static char *put_u64(char *p, uint64_t v)
{
    char tmp[20];
    int n = 0;
    do {
        tmp[n++] = (char)('0' + (int)(v % 10u));
        v /= 10u;
    } while (v);
    while (n)
        *p++ = tmp[--n];
    return p;
}

/* v rounded to `decimals` digits after the point, e.g. -12.345. */
static char *put_fixed(char *p, float v, int decimals)
{
    static const double scale[] = {1, 10, 100, 1000, 10000, 100000, 1000000};
    double x = (double)v * scale[decimals];
    if (x != x)
        x = 0;  /* NaN: the sensor library never returns one; keep the line valid */
    if (x > 2e15)
        x = 2e15;
    if (x < -2e15)
        x = -2e15;
    int neg = x < 0;
    uint64_t q = (uint64_t)((neg ? -x : x) + 0.5);
    if (neg && q)
        *p++ = '-';
    uint64_t ip = q, frac = 0;
    for (int i = 0; i < decimals; ++i) {
        frac += (ip % 10u) * (uint64_t)scale[i];
        ip /= 10u;
    }
    p = put_u64(p, ip);
    if (decimals) {
        *p++ = '.';
        for (int i = decimals - 1; i >= 0; --i)
            *p++ = (char)('0' + (int)((frac / (uint64_t)scale[i]) % 10u));
    }
    return p;
}

static size_t finish(char *buf, char *p)
{
    uint8_t c = lp_checksum(buf + 1, (size_t)(p - buf - 1));
    *p++ = '*';
    *p++ = HEX[c >> 4];
    *p++ = HEX[c & 15];
    *p++ = '\r';
    *p++ = '\n';
    return (size_t)(p - buf);
}

size_t lp_format_readings(char *buf, size_t size, uint32_t timestamp_us, const float *values,
                          int n_channels, int decimals)
{
    if (decimals < 0)
        decimals = 0;
    if (decimals > 6)
        decimals = 6;
    /* worst case: tag 4 + stamp 10 + per value (',' '-' 16 digits '.' 6) + '*XX\r\n' */
    size_t worst = 15 + (size_t)n_channels * 25 + 5;
    if (size < worst || worst > LP_LINE_MAX)
        return 0;
    char *p = buf;
    *p++ = '$';
    *p++ = 'L';
    *p++ = 'P';
    *p++ = ',';
    p = put_u64(p, timestamp_us);
    for (int i = 0; i < n_channels; ++i) {
        *p++ = ',';
        p = put_fixed(p, values[i], decimals);
    }
    return finish(buf, p);
}

int lp_mask_digits(int n_channels)
{
    return (2 * n_channels + 3) / 4;
}

size_t lp_format_spikes(char *buf, size_t size, uint32_t timestamp_us, uint32_t mask,
                        int n_channels)
{
    int digits = lp_mask_digits(n_channels);
    if (size < (size_t)(15 + digits + 5))
        return 0;
    char *p = buf;
    *p++ = '$';
    *p++ = 'L';
    *p++ = 'S';
    *p++ = ',';
    p = put_u64(p, timestamp_us);
    *p++ = ',';
    for (int i = digits - 1; i >= 0; --i)
        *p++ = HEX[(mask >> (4 * i)) & 15u];
    return finish(buf, p);
}
