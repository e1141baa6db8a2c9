/* lp_spindle: the muscle-spindle encoder of lava_proprio.encoding, in float32.
 *
 * The same model (Mileusnic et al. 2006, Table 1), the same conditioning
 * (calibration onto [0.95, 1.08] L0 with clipping, two causal low-pass stages
 * of tau = 5 ms before velocity and acceleration) and the same integration
 * (4 implicit sub-steps per 1 ms step, the damping term solved by Newton's
 * method on w = sign(u)|u|^a, warm-started) as lava_proprio/encoding/kernel.py,
 * line for line. Two differences, both numerical:
 *   - float32 instead of float64 (the FPU of an ESP32 is single precision);
 *   - lengths are held as d = L - 1 (deviation from L0): the model only ever
 *     uses L minus constants near 1, and float32 has 16x finer steps near 0.05
 *     than near 1.05, which keeps the velocity and acceleration differences
 *     exact to ~1e-8 L0.
 * tests/firmware/test_firmware_core.py checks the rates against the Python
 * encoder over whole grasp trials (bound stated there and in docs/hardware.md).
 *
 * Spikes: one Bernoulli draw per afferent and 1 ms step, spike if u < rate*dt,
 * drawn in the order Ia_0, II_0, Ia_1, II_1, ... (the PC's channel layout:
 * bit 2c = Ia of sensor c, bit 2c+1 = II).
 */
#ifndef LP_SPINDLE_H
#define LP_SPINDLE_H

#include <stdint.h>

#include "lp_rng.h"

#ifdef __cplusplus
extern "C" {
#endif

#ifndef LP_MAX_CHANNELS
#define LP_MAX_CHANNELS 16
#endif

/* One intrafusal fibre: the columns of params.FIBRE_COLUMNS, in that order. */
typedef struct {
    double freq, p, k_sr, k_pr, m, beta0, beta_gamma, force_gamma, c_l, c_s, r, a,
           l0_sr, l0_pr, ln_sr, ln_pr, g_primary, g_secondary, x, l_sec;
} lp_fibre_params_t;

#define LP_FIBRE_COLUMNS 20

/* SpindleParams: bag1, bag2, chain, tau of bag1/bag2, occlusion, numerics. */
typedef struct {
    lp_fibre_params_t fibre[3];
    double tau_bag1, tau_bag2, occlusion;
    int substeps;
    double filter_tau;      /* s; 0 = no smoothing */
    double length_lo, length_hi;
} lp_spindle_params_t;

/* Table 1 defaults, equal to lava_proprio.encoding.SpindleParams(). */
void lp_spindle_default_params(lp_spindle_params_t *p);

/* Per-fibre constants of one sub-step, precomputed (in double, then rounded). */
typedef struct {
    float k_sr, inv_ksr, k_pr, m, h_over_m, inv_q, damp_l, damp_s, lever_c, rest_c, inv_a,
          beta0, beta_gamma, force_gamma, g_primary, sr_off, sec_a, sec_b, sec_c;
} lp_fibre_k_t;

/* State of one spindle (see kernel.py's STATE layout); lengths as L - 1. */
typedef struct {
    float y1, y2, v_prev, f_dyn, f_stat;
    float tension[3], dtension[3], w_e[3], r_e[3], s_e[3];
    float fd_inf, fs_inf, f_chain;        /* activation targets of the drives */
    float cal_min, cal_scale;             /* d = lo - 1 + (x - cal_min) * cal_scale */
} lp_spindle_state_t;

typedef struct {
    int n_channels;
    int substeps;
    float dt, h, alpha, decay1, decay2, occlusion, d_lo, d_hi;
    lp_fibre_k_t fk[3];
    lp_spindle_state_t ch[LP_MAX_CHANNELS];
    lp_rng_t rng;
    uint32_t clipped;                     /* readings clipped to the length range so far */
} lp_spindle_t;

/* Set up n_channels spindles (1..LP_MAX_CHANNELS). cal holds (min, max)
 * reading per channel, gamma_* the fusimotor drives per channel (pps).
 * Returns 0, or -1 for invalid arguments (max <= min, n out of range). */
int lp_spindle_init(lp_spindle_t *enc, const lp_spindle_params_t *p, int n_channels,
                    const float (*cal)[2], const float *gamma_dyn, const float *gamma_stat);

/* Start a trial: steady state of the first reading; seed the generator. */
void lp_spindle_reset(lp_spindle_t *enc, const float *reading, uint32_t seed, uint32_t trial);

/* Advance one 1 ms step with the reading held for it; writes the rates (pps). */
void lp_spindle_step(lp_spindle_t *enc, const float *reading, float *ia, float *ii);

/* Poisson spikes of one step from its rates: bit 2c = Ia_c, 2c+1 = II_c. */
uint32_t lp_spindle_spikes(lp_spindle_t *enc, const float *ia, const float *ii);

#ifdef __cplusplus
}
#endif

#endif /* LP_SPINDLE_H */
