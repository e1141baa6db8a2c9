/* lp_rng: the device's pseudo-random generator for Poisson spikes.
 *
 * xoshiro128+ 1.0 (D. Blackman and S. Vigna, 2018, public domain reference
 * at prng.di.unimi.it): 128 bits of state, four 32-bit words, only 32-bit
 * adds, xors and shifts, so it costs a few cycles on any 32-bit core. Its
 * upper 24 bits are used as a uniform in [0, 1): u = (next >> 8) * 2^-24,
 * exact in float32 and float64, so the PC can compare it with the same
 * probabilities (lava_proprio.encoding.device_rng mirrors this file).
 *
 * Seeding: SplitMix64 (Steele, Lea and Flood 2014) of the 64-bit key
 * (seed << 32 | trial) gives two 64-bit words; their low then high halves are
 * s[0], s[1], s[2], s[3].
 */
#ifndef LP_RNG_H
#define LP_RNG_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    uint32_t s[4];
} lp_rng_t;

/* Start the generator of (seed, trial). */
void lp_rng_seed(lp_rng_t *rng, uint32_t seed, uint32_t trial);

/* Next 32-bit output of xoshiro128+. */
uint32_t lp_rng_next(lp_rng_t *rng);

/* Next uniform in [0, 1) with 24 random bits (exact in float32). */
float lp_rng_uniform(lp_rng_t *rng);

#ifdef __cplusplus
}
#endif

#endif /* LP_RNG_H */
