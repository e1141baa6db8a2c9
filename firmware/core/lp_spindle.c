/* lp_spindle: see lp_spindle.h. Mirrors lava_proprio/encoding/kernel.py. */
#include "lp_spindle.h"

#include <math.h>

static void fibre(lp_fibre_params_t *f, double freq, double beta0, double beta_gamma,
                  double force_gamma, double g_primary, double g_secondary)
{
    f->freq = freq;
    f->p = 2.0;
    f->k_sr = 10.4649;
    f->k_pr = 0.15;
    f->m = 0.0002;
    f->beta0 = beta0;
    f->beta_gamma = beta_gamma;
    f->force_gamma = force_gamma;
    f->c_l = 1.0;
    f->c_s = 0.42;
    f->r = 0.46;
    f->a = 0.3;
    f->l0_sr = 0.04;
    f->l0_pr = 0.76;
    f->ln_sr = 0.0423;
    f->ln_pr = 0.89;
    f->g_primary = g_primary;
    f->g_secondary = g_secondary;
    f->x = 0.7;
    f->l_sec = 0.04;
}

void lp_spindle_default_params(lp_spindle_params_t *p)
{
    /* Table 1 of Mileusnic et al. (2006): bag1, bag2, chain. */
    fibre(&p->fibre[0], 60.0, 0.0605, 0.2592, 0.0289, 20000.0, 0.0);
    fibre(&p->fibre[1], 60.0, 0.0822, -0.046, 0.0636, 10000.0, 7250.0);
    fibre(&p->fibre[2], 90.0, 0.0822, -0.069, 0.0954, 10000.0, 7250.0);
    p->tau_bag1 = 0.149;
    p->tau_bag2 = 0.205;
    p->occlusion = 0.156;
    p->substeps = 4;
    p->filter_tau = 0.005;
    p->length_lo = 0.95;
    p->length_hi = 1.08;
}

static float activation(double g, const lp_fibre_params_t *f)
{
    double gp = pow(g, f->p);
    return (float)(gp / (gp + pow(f->freq, f->p)));
}

int lp_spindle_init(lp_spindle_t *enc, const lp_spindle_params_t *p, int n_channels,
                    const float (*cal)[2], const float *gamma_dyn, const float *gamma_stat)
{
    const double dt = 1e-3;
    if (n_channels < 1 || n_channels > LP_MAX_CHANNELS || p->substeps < 1)
        return -1;
    double h = dt / p->substeps;
    enc->n_channels = n_channels;
    enc->substeps = p->substeps;
    enc->dt = (float)dt;
    enc->h = (float)h;
    enc->alpha = p->filter_tau > 0 ? (float)(1.0 - exp(-dt / p->filter_tau)) : 1.0f;
    enc->decay1 = (float)(1.0 - exp(-h / p->tau_bag1));
    enc->decay2 = (float)(1.0 - exp(-h / p->tau_bag2));
    enc->occlusion = (float)p->occlusion;
    enc->d_lo = (float)(p->length_lo - 1.0);
    enc->d_hi = (float)(p->length_hi - 1.0);
    enc->clipped = 0;
    for (int k = 0; k < 3; ++k) {
        const lp_fibre_params_t *f = &p->fibre[k];
        lp_fibre_k_t *c = &enc->fk[k];
        double q = 1.0 + h * h * (f->k_sr + f->k_pr) / f->m;
        c->k_sr = (float)f->k_sr;
        c->inv_ksr = (float)(1.0 / f->k_sr);
        c->k_pr = (float)f->k_pr;
        c->m = (float)f->m;
        c->h_over_m = (float)(h / f->m);
        c->inv_q = (float)(1.0 / q);
        c->damp_l = (float)(h * f->c_l / (f->m * q));
        c->damp_s = (float)(h * f->c_s / (f->m * q));
        c->lever_c = (float)(1.0 - (f->l0_sr + f->r));
        c->rest_c = (float)(1.0 - (f->l0_sr + f->l0_pr));
        c->inv_a = (float)(1.0 / f->a);
        c->beta0 = (float)f->beta0;
        c->beta_gamma = (float)f->beta_gamma;
        c->force_gamma = (float)f->force_gamma;
        c->g_primary = (float)f->g_primary;
        c->sr_off = (float)(f->ln_sr - f->l0_sr);
        c->sec_a = (float)(f->g_secondary * f->x * (f->l_sec / f->l0_sr));
        c->sec_b = (float)(f->g_secondary * (1.0 - f->x) * (f->l_sec / f->l0_pr));
        c->sec_c = (float)(1.0 - f->l0_sr - f->ln_pr);
    }
    for (int i = 0; i < n_channels; ++i) {
        lp_spindle_state_t *s = &enc->ch[i];
        double lo = cal[i][0], hi = cal[i][1];
        if (!(hi > lo) || gamma_dyn[i] < 0 || gamma_stat[i] < 0)
            return -1;
        s->cal_min = cal[i][0];
        s->cal_scale = (float)((p->length_hi - p->length_lo) / (hi - lo));
        s->fd_inf = activation(gamma_dyn[i], &p->fibre[0]);
        s->fs_inf = activation(gamma_stat[i], &p->fibre[1]);
        s->f_chain = activation(gamma_stat[i], &p->fibre[2]);
    }
    return 0;
}

/* Calibrated, clipped length of a reading, as L - 1 (conditioning.calibrate). */
static float length_dev(lp_spindle_t *enc, const lp_spindle_state_t *s, float x)
{
    float d = (x - s->cal_min) * s->cal_scale + enc->d_lo;
    if (d < enc->d_lo) {
        enc->clipped++;
        return enc->d_lo;
    }
    if (d > enc->d_hi) {
        enc->clipped++;
        return enc->d_hi;
    }
    return d;
}

void lp_spindle_reset(lp_spindle_t *enc, const float *reading, uint32_t seed, uint32_t trial)
{
    for (int i = 0; i < enc->n_channels; ++i) {
        lp_spindle_state_t *s = &enc->ch[i];
        float d = length_dev(enc, s, reading[i]);
        const float f[3] = {s->fd_inf, s->fs_inf, s->f_chain};
        s->y1 = d;
        s->y2 = d;
        s->v_prev = 0.0f;
        s->f_dyn = s->fd_inf;
        s->f_stat = s->fs_inf;
        for (int k = 0; k < 3; ++k) {
            const lp_fibre_k_t *c = &enc->fk[k];
            /* kernel.steady_state: T = (K_PR (L - L0_SR - L0_PR) + Gamma f) / (1 + K_PR/K_SR) */
            s->tension[k] = (c->k_pr * (d + c->rest_c) + c->force_gamma * f[k])
                            / (1.0f + c->k_pr * c->inv_ksr);
            s->dtension[k] = 0.0f;
            s->w_e[k] = 0.0f;
            s->r_e[k] = 0.0f;
            s->s_e[k] = 0.0f;
        }
    }
    enc->clipped = 0;
    lp_rng_seed(&enc->rng, seed, trial);
}

static void step_one(const lp_spindle_t *enc, lp_spindle_state_t *s, float x, float *out_ia,
                     float *out_ii)
{
    const float dt = enc->dt, h = enc->h;
    const int substeps = enc->substeps;
    /* Causal smoothing: two first-order stages, then differences. */
    float l_prev = s->y2;
    s->y1 = s->y1 + enc->alpha * (x - s->y1);
    s->y2 = s->y2 + enc->alpha * (s->y1 - s->y2);
    float vel = (s->y2 - l_prev) / dt;
    float acc = (vel - s->v_prev) / dt;
    s->v_prev = vel;
    for (int j = 1; j <= substeps; ++j) {
        float l_sub = l_prev + (s->y2 - l_prev) * ((float)j / (float)substeps);
        s->f_dyn = s->f_dyn + (s->fd_inf - s->f_dyn) * enc->decay1;
        s->f_stat = s->f_stat + (s->fs_inf - s->f_stat) * enc->decay2;
        for (int k = 0; k < 3; ++k) {
            const lp_fibre_k_t *c = &enc->fk[k];
            float f = k == 0 ? s->f_dyn : (k == 1 ? s->f_stat : s->f_chain);
            float beta = c->beta0 + c->beta_gamma * f;
            float tension = s->tension[k];
            float stretch = tension * c->inv_ksr;
            float lever = l_sub + c->lever_c - stretch;
            if (lever < 0.0f)
                lever = 0.0f;
            float f0 = c->k_pr * (l_sub + c->rest_c - stretch) + c->m * acc
                       + c->force_gamma * f - tension;
            float y = vel - (s->dtension[k] * c->inv_ksr + c->h_over_m * f0) * c->inv_q;
            float damp = (y > 0.0f ? c->damp_l : c->damp_s) * beta * lever;
            float u;
            if (damp <= 0.0f) {
                u = y;
            } else {
                /* u + damp*sign(u)|u|^a = y by Newton on w = sign(u)|u|^a (kernel.py). */
                const float p_k = c->inv_a;
                float w_e = s->w_e[k], r_e = s->r_e[k], s_e = s->s_e[k], w = w_e;
                for (int it = 0; it < 60; ++it) {
                    float stp = (r_e + damp * w_e - y) / (p_k * s_e + damp);
                    w = w_e - stp;
                    if (fabsf(stp) <= 1e-2f * fabsf(w))
                        break;
                    w_e = w;
                    float aw = fabsf(w);
                    s_e = aw > 0.0f ? expf((p_k - 1.0f) * logf(aw)) : 0.0f;
                    r_e = w >= 0.0f ? s_e * aw : -s_e * aw;
                }
                s->w_e[k] = w_e;
                s->r_e[k] = r_e;
                s->s_e[k] = s_e;
                u = y - damp * w;
            }
            float dtension = c->k_sr * (vel - u);
            s->dtension[k] = dtension;
            s->tension[k] = tension + h * dtension;
        }
    }
    /* Afferents (Eqs. 7-8) from the tension at the end of the step. */
    float ap_dyn = 0.0f, ap_stat = 0.0f, ii = 0.0f;
    for (int k = 0; k < 3; ++k) {
        const lp_fibre_k_t *c = &enc->fk[k];
        float stretch = s->tension[k] * c->inv_ksr;
        float sr = stretch - c->sr_off;
        float ap = c->g_primary * sr;
        if (ap < 0.0f)
            ap = 0.0f;
        if (k == 0) {
            ap_dyn = ap;
        } else {
            ap_stat += ap;
            float sec = c->sec_a * sr + c->sec_b * (s->y2 + c->sec_c - stretch);
            if (sec > 0.0f)
                ii += sec;
        }
    }
    *out_ia = ap_dyn > ap_stat ? ap_dyn + enc->occlusion * ap_stat
                               : ap_stat + enc->occlusion * ap_dyn;
    *out_ii = ii;
}

void lp_spindle_step(lp_spindle_t *enc, const float *reading, float *ia, float *ii)
{
    for (int i = 0; i < enc->n_channels; ++i) {
        lp_spindle_state_t *s = &enc->ch[i];
        step_one(enc, s, length_dev(enc, s, reading[i]), &ia[i], &ii[i]);
    }
}

uint32_t lp_spindle_spikes(lp_spindle_t *enc, const float *ia, const float *ii)
{
    uint32_t mask = 0;
    for (int i = 0; i < enc->n_channels; ++i) {
        if (lp_rng_uniform(&enc->rng) < ia[i] * enc->dt)
            mask |= 1u << (2 * i);
        if (lp_rng_uniform(&enc->rng) < ii[i] * enc->dt)
            mask |= 1u << (2 * i + 1);
    }
    return mask;
}
