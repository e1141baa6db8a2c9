#include "lp_rng.h"

static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

void lp_rng_seed(lp_rng_t *rng, uint32_t seed, uint32_t trial)
{
    uint64_t key = ((uint64_t)seed << 32) | trial;
    uint64_t a = splitmix64(&key);
    uint64_t b = splitmix64(&key);
    rng->s[0] = (uint32_t)a;
    rng->s[1] = (uint32_t)(a >> 32);
    rng->s[2] = (uint32_t)b;
    rng->s[3] = (uint32_t)(b >> 32);
}

static inline uint32_t rotl(uint32_t x, int k)
{
    return (x << k) | (x >> (32 - k));
}

uint32_t lp_rng_next(lp_rng_t *rng)
{
    uint32_t *s = rng->s;
    const uint32_t result = s[0] + s[3];
    const uint32_t t = s[1] << 9;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 11);
    return result;
}

float lp_rng_uniform(lp_rng_t *rng)
{
    return (float)(lp_rng_next(rng) >> 8) * (1.0f / 16777216.0f);
}
