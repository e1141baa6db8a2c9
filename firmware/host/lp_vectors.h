/* lp_vectors: the test-vector and benchmark commands, built from the core with
 * nothing but <stdio.h>, so the same file runs on the host and on rv32 under
 * QEMU (rv32_main.c). Commands, one per run, on the first line of the input:
 *
 *   params              print the encoder's parameters (name and bag1, bag2, chain values)
 *   encode              encode the trial that follows (format in lp_vectors.c);
 *                       one output line per 1 ms step: "n k ia_0 ii_0 ... mask",
 *                       rates as the hex bits of their float32, mask as on the wire
 *   bench <steps> [C]   encode <steps> steps of C (default 4) synthetic sensors, print a digest
 *   lines               format the readings / spike lines that follow (protocol check)
 */
#ifndef LP_VECTORS_H
#define LP_VECTORS_H

#include <stdio.h>

#include "lp_spindle.h"

/* Readings (samples x channels) one trial may hold. */
#ifndef LP_SAMPLE_POOL
#define LP_SAMPLE_POOL (1 << 18)
#endif

/* A trial's set-up as read by "encode" (and by the host streamer). */
typedef struct {
    int n_channels;
    unsigned fs_hz, seed, trial;
    long n_samples;
    float cal[LP_MAX_CHANNELS][2];
    float gamma_dyn[LP_MAX_CHANNELS], gamma_stat[LP_MAX_CHANNELS];
    float *samples; /* n_samples x n_channels, row major (a static pool: one trial at a time) */
} lp_trial_t;

/* Read a trial (header, calibration, drives, samples); 0 or -1 with a message on err. */
int lp_read_trial(FILE *in, lp_trial_t *t, FILE *err);

/* The trial's encoder: default parameters, its calibration and drives, started in the
 * steady state of sample 0 with the generator of (seed, trial). 0, or -1 with a message. */
int lp_trial_encoder(const lp_trial_t *t, lp_spindle_t *enc, FILE *err);

/* Run one command from `in`; returns the process exit status. */
int lp_vectors_main(FILE *in, FILE *out, FILE *err);

/* The bench command's work: `steps` steps of C sensors; returns a digest of the spikes. */
uint32_t lp_bench_steps(long steps, int n_channels);

#endif /* LP_VECTORS_H */
