/* lp_host: the board's core on a PC (POSIX).
 *
 *   lp_host [params | encode | bench N | lines] < input     test vectors (lp_vectors.h)
 *   lp_host bench-time STEPS [C]                             ns per 1 ms step of C (4) sensors
 *   lp_host stream --input TRIAL [--out PATH | --fd N] [--format readings|spikes]
 *                  [--baud B] [--seconds S] [--t0 US] [--log FILE]
 *
 * stream plays a trial (the "encode" input format) in real time, as the board
 * would: on lp_schedule's events it sends $LP lines at fs and, with
 * --format spikes, the device encoder's $LS line every 1 ms, to PATH (a
 * pseudo-terminal, a file, or - for stdout; --fd: an inherited descriptor, e.g. a
 * pty master). The input's samples repeat until
 * --seconds of board time have been sent. --baud emulates the UART: bytes leave
 * at B / 10 per second (8N1) from a 256-byte transmit buffer, and a line that
 * does not fit is dropped, as the sketch does (never blocking the schedule).
 * --log FILE gets every line that was sent, --t0 the board clock at the start.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "lp_protocol.h"
#include "lp_schedule.h"
#include "lp_spindle.h"
#include "lp_vectors.h"

#define TX_BUFFER 256

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void sleep_until(double t)
{
    double d = t - now_s();
    if (d <= 0)
        return;
    struct timespec ts = {(time_t)d, (long)((d - (double)(time_t)d) * 1e9)};
    while (nanosleep(&ts, &ts) && errno == EINTR) {
    }
}

static int write_all(int fd, const char *buf, size_t n)
{
    while (n) {
        ssize_t w = write(fd, buf, n);
        if (w < 0) {
            if (errno == EINTR || errno == EAGAIN)
                continue;
            return -1;
        }
        buf += w;
        n -= (size_t)w;
    }
    return 0;
}

static int stream(int argc, char **argv)
{
    const char *input = NULL, *outp = "-", *format = "readings", *logp = NULL;
    double seconds = 0, baud = 0;
    unsigned long long t0 = 0;
    int out_fd = -1;
    for (int i = 2; i < argc; ++i) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!v) {
            fprintf(stderr, "lp_host stream: %s needs a value\n", a);
            return 2;
        }
        if (!strcmp(a, "--input")) input = v;
        else if (!strcmp(a, "--out")) outp = v;
        else if (!strcmp(a, "--format")) format = v;
        else if (!strcmp(a, "--log")) logp = v;
        else if (!strcmp(a, "--seconds")) seconds = atof(v);
        else if (!strcmp(a, "--baud")) baud = atof(v);
        else if (!strcmp(a, "--t0")) t0 = strtoull(v, NULL, 10);
        else if (!strcmp(a, "--fd")) out_fd = atoi(v);
        else {
            fprintf(stderr, "lp_host stream: unknown option %s\n", a);
            return 2;
        }
        ++i;
    }
    int spikes = !strcmp(format, "spikes");
    if (!input || (!spikes && strcmp(format, "readings"))) {
        fprintf(stderr, "lp_host stream: --input TRIAL and --format readings|spikes needed\n");
        return 2;
    }
    FILE *in = fopen(input, "r");
    if (!in) {
        fprintf(stderr, "lp_host stream: cannot open %s: %s\n", input, strerror(errno));
        return 2;
    }
    lp_trial_t t;
    if (lp_read_trial(in, &t, stderr))
        return 2;
    fclose(in);
    int fd = out_fd >= 0 ? out_fd : (strcmp(outp, "-") ? open(outp, O_WRONLY | O_NOCTTY) : 1);
    if (fd < 0) {
        fprintf(stderr, "lp_host stream: cannot open %s: %s\n", outp, strerror(errno));
        return 2;
    }
    FILE *log = logp ? fopen(logp, "w") : NULL;
    if (log)
        setvbuf(log, NULL, _IOLBF, 0); /* complete lines on disk, also if the process is killed */
    lp_spindle_t enc;
    if (lp_trial_encoder(&t, &enc, stderr))
        return 2;
    lp_schedule_t sch;
    lp_schedule_init(&sch, t.fs_hz, spikes);
    uint64_t end_us = seconds > 0 ? (uint64_t)(seconds * 1e6) : lp_sample_time_us(t.fs_hz, (uint64_t)t.n_samples);
    const float *held = t.samples;
    float ia[LP_MAX_CHANNELS], ii[LP_MAX_CHANNELS];
    char line[LP_LINE_MAX];
    double start = now_s(), tx_free_at = start; /* when the emulated UART has sent all queued bytes */
    unsigned long sent = 0, dropped = 0;
    for (;;) {
        lp_event_t e = lp_schedule_pop(&sch);
        if (e.time_us >= end_us)
            break;
        size_t n;
        uint32_t stamp = (uint32_t)(t0 + e.time_us);
        if (e.kind == LP_EVENT_SAMPLE) {
            held = &t.samples[(e.index % (uint64_t)t.n_samples) * (unsigned)t.n_channels];
            n = lp_format_readings(line, sizeof line, stamp, held, t.n_channels, 3);
        } else {
            lp_spindle_step(&enc, held, ia, ii);
            n = lp_format_spikes(line, sizeof line, stamp, lp_spindle_spikes(&enc, ia, ii),
                                 t.n_channels);
        }
        double due = start + 1e-6 * (double)e.time_us;
        sleep_until(due);
        if (baud > 0) {
            /* on the board's clock: bytes still queued when this line is made */
            double queued = (tx_free_at - due) * baud / 10.0;
            if (queued < 0)
                queued = 0, tx_free_at = due;
            if (queued + (double)n > TX_BUFFER) {
                dropped++;
                continue;
            }
            tx_free_at += (double)n * 10.0 / baud;
        }
        if (write_all(fd, line, n)) {
            fprintf(stderr, "lp_host stream: write failed: %s\n", strerror(errno));
            return 1;
        }
        if (log)
            fwrite(line, 1, n, log);
        sent++;
    }
    if (log)
        fclose(log);
    fprintf(stderr, "lp_host stream: %lu lines sent, %lu dropped (UART full)\n", sent, dropped);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc > 1 && !strcmp(argv[1], "stream"))
        return stream(argc, argv);
    if (argc > 2 && !strcmp(argv[1], "bench-time")) {
        long steps = atol(argv[2]);
        int channels = argc > 3 ? atoi(argv[3]) : 4;
        lp_bench_steps(steps / 10, channels); /* warm up */
        double t = now_s();
        unsigned long d = (unsigned long)lp_bench_steps(steps, channels);
        t = now_s() - t;
        printf("ns_per_step %.1f digest %lx\n", 1e9 * t / (double)steps, d);
        return 0;
    }
    return lp_vectors_main(stdin, stdout, stderr);
}
