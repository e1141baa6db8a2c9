/* lp_vectors: see lp_vectors.h.
 *
 * Input of "encode" (whitespace separated numbers after the command line):
 *   C fs seed trial n_samples
 *   min_0 max_0 ... min_{C-1} max_{C-1}        calibration per channel
 *   gamma_dynamic_0 ... gamma_dynamic_{C-1}
 *   gamma_static_0 ... gamma_static_{C-1}
 *   n_samples rows of C readings
 * The encoder starts in the steady state of sample 0 with the generator of
 * (seed, trial), then runs floor(n_samples * 1000 / fs) steps, step n holding
 * sample floor(n * fs / 1000) (lp_schedule).
 */
#include "lp_vectors.h"

#include <stdlib.h>
#include <string.h>

#include "lp_protocol.h"
#include "lp_schedule.h"

static int read_float(FILE *in, float *v)
{
    char tok[64];
    if (fscanf(in, "%63s", tok) != 1)
        return -1;
    char *end;
    *v = strtof(tok, &end);
    return *end == '\0' ? 0 : -1;
}

/* A decimal integer; long long so that 32-bit timestamps fit on rv32 too. */
static int read_ll(FILE *in, long long *v)
{
    char tok[32];
    if (fscanf(in, "%31s", tok) != 1)
        return -1;
    char *end;
    *v = strtoll(tok, &end, 10);
    return *end == '\0' ? 0 : -1;
}

static int read_long(FILE *in, long *v)
{
    long long x;
    if (read_ll(in, &x) || x < -2147483647LL || x > 2147483647LL)
        return -1;
    *v = (long)x;
    return 0;
}

int lp_read_trial(FILE *in, lp_trial_t *t, FILE *err)
{
    long c, fs, seed, trial, n;
    if (read_long(in, &c) || read_long(in, &fs) || read_long(in, &seed) || read_long(in, &trial)
        || read_long(in, &n)) {
        fprintf(err, "trial header must be: C fs seed trial n_samples\n");
        return -1;
    }
    if (c < 1 || c > LP_MAX_CHANNELS || fs < 1 || fs > 1000000 || n < 1 || seed < 0 || trial < 0) {
        fprintf(err, "trial header out of range: C=%ld fs=%ld n_samples=%ld\n", c, fs, n);
        return -1;
    }
    t->n_channels = (int)c;
    t->fs_hz = (unsigned)fs;
    t->seed = (unsigned)seed;
    t->trial = (unsigned)trial;
    t->n_samples = n;
    for (int i = 0; i < t->n_channels; ++i)
        if (read_float(in, &t->cal[i][0]) || read_float(in, &t->cal[i][1])) {
            fprintf(err, "calibration of channel %d missing\n", i);
            return -1;
        }
    for (int i = 0; i < t->n_channels; ++i)
        if (read_float(in, &t->gamma_dyn[i])) {
            fprintf(err, "gamma_dynamic of channel %d missing\n", i);
            return -1;
        }
    for (int i = 0; i < t->n_channels; ++i)
        if (read_float(in, &t->gamma_stat[i])) {
            fprintf(err, "gamma_static of channel %d missing\n", i);
            return -1;
        }
    /* a static pool, not malloc: QEMU user mode maps no heap for a bare-metal image */
    static float pool[LP_SAMPLE_POOL];
    if (n * c > LP_SAMPLE_POOL) {
        fprintf(err, "%ld samples of %ld channels are more than the %d values the pool holds\n",
                n, c, LP_SAMPLE_POOL);
        return -1;
    }
    t->samples = pool;
    for (long k = 0; k < n * c; ++k)
        if (read_float(in, &t->samples[k])) {
            fprintf(err, "sample %ld channel %ld missing or not a number\n", k / c, k % c);
            return -1;
        }
    return 0;
}

static unsigned bits(float v)
{
    unsigned u;
    memcpy(&u, &v, sizeof u);
    return u;
}

int lp_trial_encoder(const lp_trial_t *t, lp_spindle_t *enc, FILE *err)
{
    lp_spindle_params_t p;
    lp_spindle_default_params(&p);
    if (lp_spindle_init(enc, &p, t->n_channels, (const float (*)[2])t->cal, t->gamma_dyn,
                        t->gamma_stat)) {
        fprintf(err, "invalid calibration (max must be above min) or drives (>= 0)\n");
        return -1;
    }
    lp_spindle_reset(enc, &t->samples[0], t->seed, t->trial);
    return 0;
}

static int cmd_encode(FILE *in, FILE *out, FILE *err)
{
    lp_trial_t t;
    lp_spindle_t enc;
    if (lp_read_trial(in, &t, err) || lp_trial_encoder(&t, &enc, err))
        return 2;
    long steps = (long)((unsigned long long)t.n_samples * 1000u / t.fs_hz);
    lp_schedule_t sch;
    lp_schedule_init(&sch, t.fs_hz, 1);
    const float *held = &t.samples[0];
    float ia[LP_MAX_CHANNELS], ii[LP_MAX_CHANNELS];
    for (;;) {
        lp_event_t e = lp_schedule_pop(&sch);
        if (e.kind == LP_EVENT_SAMPLE) {
            if ((long)e.index < t.n_samples)
                held = &t.samples[e.index * (unsigned long)t.n_channels];
            continue;
        }
        if ((long)e.index >= steps)
            break;
        lp_spindle_step(&enc, held, ia, ii);
        uint32_t mask = lp_spindle_spikes(&enc, ia, ii);
        fprintf(out, "%lu %lu", (unsigned long)e.index,
                (unsigned long)((held - t.samples) / t.n_channels));
        for (int i = 0; i < t.n_channels; ++i)
            fprintf(out, " %08x %08x", bits(ia[i]), bits(ii[i]));
        fprintf(out, " %lx\n", (unsigned long)mask);
    }
    fprintf(out, "clipped %lu\n", (unsigned long)enc.clipped);
    return 0;
}

static int cmd_params(FILE *out)
{
    static const char *names[LP_FIBRE_COLUMNS] = {
        "freq", "p", "k_sr", "k_pr", "m", "beta0", "beta_gamma", "force_gamma", "c_l", "c_s",
        "r", "a", "l0_sr", "l0_pr", "ln_sr", "ln_pr", "g_primary", "g_secondary", "x", "l_sec"};
    lp_spindle_params_t p;
    lp_spindle_default_params(&p);
    for (int j = 0; j < LP_FIBRE_COLUMNS; ++j) {
        fprintf(out, "%s", names[j]);
        for (int k = 0; k < 3; ++k)
            fprintf(out, " %.17g", ((const double *)&p.fibre[k])[j]);
        fprintf(out, "\n");
    }
    fprintf(out, "tau_bag1 %.17g\ntau_bag2 %.17g\nocclusion %.17g\nsubsteps %d\n"
                 "filter_tau %.17g\nlength_range %.17g %.17g\n",
            p.tau_bag1, p.tau_bag2, p.occlusion, p.substeps, p.filter_tau, p.length_lo,
            p.length_hi);
    return 0;
}

/* "lines": rows of "LP t v_0 ... v_{C-1}" or "LS t C mask" (hex); prints each line. */
static int cmd_lines(FILE *in, FILE *out, FILE *err)
{
    char kind[8];
    char buf[LP_LINE_MAX];
    while (fscanf(in, "%7s", kind) == 1) {
        long long t;
        long c;
        size_t n;
        if (read_ll(in, &t) || read_long(in, &c) || c < 1 || c > LP_MAX_CHANNELS) {
            fprintf(err, "lines: bad row\n");
            return 2;
        }
        if (strcmp(kind, "LP") == 0) {
            float v[LP_MAX_CHANNELS];
            for (int i = 0; i < c; ++i)
                if (read_float(in, &v[i]))
                    return 2;
            n = lp_format_readings(buf, sizeof buf, (uint32_t)t, v, (int)c, 3);
        } else {
            unsigned long mask;
            if (fscanf(in, "%lx", &mask) != 1)
                return 2;
            n = lp_format_spikes(buf, sizeof buf, (uint32_t)t, (uint32_t)mask, (int)c);
        }
        fwrite(buf, 1, n, out);
    }
    return 0;
}

uint32_t lp_bench_steps(long steps, int n_channels)
{
    /* Sensors at 350 Hz, grasp-like: a slow ramp up and down and a ripple, from a table. */
    enum { FS = 350, TABLE = 700 };
    static float table[TABLE][LP_MAX_CHANNELS];
    float cal[LP_MAX_CHANNELS][2], gamma[LP_MAX_CHANNELS];
    int C = n_channels < 1 ? 1 : (n_channels > LP_MAX_CHANNELS ? LP_MAX_CHANNELS : n_channels);
    for (int c = 0; c < C; ++c) {
        cal[c][0] = 0.0f;
        cal[c][1] = 1.0f;
        gamma[c] = 70.0f;
    }
    for (int k = 0; k < TABLE; ++k)
        for (int c = 0; c < C; ++c) {
            float ph = (float)k / TABLE;
            float tri = ph < 0.5f ? 2 * ph : 2 - 2 * ph;
            table[k][c] = tri * (0.8f + 0.01f * c) + 0.01f * (float)((k * 7 + c * 13) % 11) / 11.0f;
        }
    lp_spindle_params_t p;
    lp_spindle_t enc;
    lp_spindle_default_params(&p);
    lp_spindle_init(&enc, &p, C, (const float (*)[2])cal, gamma, gamma);
    lp_spindle_reset(&enc, table[0], 0, 0);
    float ia[LP_MAX_CHANNELS], ii[LP_MAX_CHANNELS];
    uint32_t digest = 0;
    for (long n = 0; n < steps; ++n) {
        const float *held = table[lp_step_sample(FS, (uint64_t)n) % TABLE];
        lp_spindle_step(&enc, held, ia, ii);
        digest = digest * 31u + lp_spindle_spikes(&enc, ia, ii);
    }
    return digest;
}

int lp_vectors_main(FILE *in, FILE *out, FILE *err)
{
    char cmd[16];
    if (fscanf(in, "%15s", cmd) != 1) {
        fprintf(err, "no command (params, encode, bench N, lines)\n");
        return 2;
    }
    if (strcmp(cmd, "params") == 0)
        return cmd_params(out);
    if (strcmp(cmd, "encode") == 0)
        return cmd_encode(in, out, err);
    if (strcmp(cmd, "lines") == 0)
        return cmd_lines(in, out, err);
    if (strcmp(cmd, "bench") == 0) {
        long steps, channels = 4;
        if (read_long(in, &steps) || steps < 0)
            return 2;
        if (read_long(in, &channels))
            channels = 4;  /* optional */
        fprintf(out, "digest %08lx\n", (unsigned long)lp_bench_steps(steps, (int)channels));
        return 0;
    }
    fprintf(err, "unknown command '%s' (params, encode, bench N, lines)\n", cmd);
    return 2;
}
