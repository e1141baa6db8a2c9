/* lp_schedule: when to sample and when to step the encoder.
 *
 * Sample k is taken at k / fs s (floor(k * 10^6 / fs) us after the start) and
 * encoder step n runs at n ms. Step n holds sample floor(n * fs / 1000), the
 * latest one whose time is not after the step: the causal zero-order hold of
 * lava_proprio.encoding.conditioning.resample_indices. Events come in time
 * order, a sample due at the same instant as a step first (so the step sees
 * it); the order is decided on the exact rationals k / fs and n / 1000, not on
 * the rounded microseconds. All integer arithmetic, no clock: the caller
 * (the board's hardware timer, or the host emulator) waits until the time of
 * the next event and then calls lp_schedule_pop().
 */
#ifndef LP_SCHEDULE_H
#define LP_SCHEDULE_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum { LP_EVENT_SAMPLE = 0, LP_EVENT_STEP = 1 } lp_event_kind_t;

typedef struct {
    lp_event_kind_t kind;
    uint64_t index;   /* sample k or step n */
    uint64_t time_us; /* since the start of the schedule */
} lp_event_t;

typedef struct {
    uint32_t fs_hz;
    int steps;        /* 0: readings only (no encoder steps) */
    uint64_t next_sample, next_step;
} lp_schedule_t;

/* fs_hz: sample rate (1..1000000); steps: run encoder steps too. */
void lp_schedule_init(lp_schedule_t *s, uint32_t fs_hz, int steps);

/* Time (us) of sample k. */
uint64_t lp_sample_time_us(uint32_t fs_hz, uint64_t k);

/* Sample held by step n: floor(n * fs / 1000). */
uint64_t lp_step_sample(uint32_t fs_hz, uint64_t n);

/* The next event, without taking it. */
lp_event_t lp_schedule_peek(const lp_schedule_t *s);

/* Take the next event. */
lp_event_t lp_schedule_pop(lp_schedule_t *s);

#ifdef __cplusplus
}
#endif

#endif /* LP_SCHEDULE_H */
