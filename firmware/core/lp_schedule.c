#include "lp_schedule.h"

void lp_schedule_init(lp_schedule_t *s, uint32_t fs_hz, int steps)
{
    s->fs_hz = fs_hz ? fs_hz : 1;
    s->steps = steps;
    s->next_sample = 0;
    s->next_step = 0;
}

uint64_t lp_sample_time_us(uint32_t fs_hz, uint64_t k)
{
    return k * 1000000u / fs_hz;
}

uint64_t lp_step_sample(uint32_t fs_hz, uint64_t n)
{
    return n * fs_hz / 1000u;
}

lp_event_t lp_schedule_peek(const lp_schedule_t *s)
{
    lp_event_t e;
    /* sample k first iff k / fs <= n / 1000, i.e. k * 1000 <= n * fs */
    if (!s->steps || s->next_sample * 1000u <= s->next_step * s->fs_hz) {
        e.kind = LP_EVENT_SAMPLE;
        e.index = s->next_sample;
        e.time_us = lp_sample_time_us(s->fs_hz, s->next_sample);
    } else {
        e.kind = LP_EVENT_STEP;
        e.index = s->next_step;
        e.time_us = s->next_step * 1000u;
    }
    return e;
}

lp_event_t lp_schedule_pop(lp_schedule_t *s)
{
    lp_event_t e = lp_schedule_peek(s);
    if (e.kind == LP_EVENT_SAMPLE)
        s->next_sample++;
    else
        s->next_step++;
    return e;
}
