/* i2sl: Li et al. 2020's relative EKF, one observer's step (see relative_ekf.h).
 *
 * Line for line the algorithm of i2sl/estimation/relative_ekf.py (its docstring cites the
 * sources: the authors' relativeEKF.py, relative_localization.c and lpsTwrTag.c), in float32.
 * The 3 x 3 products are dense, as there (and as i2sl/estimation/flops.py counts them).
 * Two scalar differences from the batched numpy code, neither changing a result: a pair that is
 * not received skips the range update instead of computing and discarding it, and the range
 * count saturates at 3 (numpy's count % 3 is kept as next_slot).
 */
#include "relative_ekf.h"

#include <math.h>

#define PI_F 3.14159265358979f
#define TWO_PI_F 6.28318530717959f

/* Angles wrapped to [-pi, pi) (relative_ekf.wrap_pi): the identity inside, floor-modulo outside. */
static float wrap_pi(float a) {
    float t, q;
    if (a >= -PI_F && a < PI_F) return a;
    t = (a + PI_F) / TWO_PI_F;
    if (!(t > -1.0e9f && t < 1.0e9f)) return a; /* NaN or out of int32's reach: nothing to wrap to */
    q = (float)(int32_t)t;
    if (q > t) q -= 1.0f; /* floor for a negative t */
    return (a + PI_F) - TWO_PI_F * q - PI_F;
}

static float abs_f(float v) { return v < 0.0f ? -v : v; }

/* The middle one of three (numpy.median of 3 values). */
static float median3(const float h[I2SL_EKF_HISTORY]) {
    float lo = h[0] < h[1] ? h[0] : h[1], hi = h[0] < h[1] ? h[1] : h[0];
    float m = hi < h[2] ? hi : h[2];
    return lo > m ? lo : m;
}

/* (Not const: ISO C before C2x cannot pass a float[3][3] as const float (*)[3].)
 * out = a b^T (a and b 3 x 3): out[i][j] = sum_k a[i][k] b[j][k]. */
static void mul_abt(float a[3][3], float b[3][3], float out[3][3]) {
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) out[i][j] = a[i][0] * b[j][0] + a[i][1] * b[j][1] + a[i][2] * b[j][2];
    }
}

/* out = a b (a and b 3 x 3). */
static void mul_ab(float a[3][3], float b[3][3], float out[3][3]) {
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) out[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
    }
}

/* relative_ekf.predict for one pair: Euler step of the mean, F P F^T + B Q B^T. */
static void predict(const i2sl_ekf_params *p, i2sl_ekf_pair *s, const i2sl_ekf_own *own, float dt) {
    const float use_yaw = p->estimate_yaw ? 1.0f : 0.0f; /* fixed yaw: the yaw rates are known to be 0 */
    const float x = s->mean[0], y = s->mean[1], psi = s->mean[2];
    const float ri = use_yaw * own->yaw_rate_radps, rj = use_yaw * s->msg_yaw_rate_radps;
    const float vjx = s->msg_vel_mps[0], vjy = s->msg_vel_mps[1];
    const float c = cosf(psi), sn = sinf(psi);
    const float rot_x = c * vjx - sn * vjy, rot_y = sn * vjx + c * vjy; /* R(psi) v_j */
    const float sv = p->vel_sigma_mps * p->vel_sigma_mps, sr = p->yaw_rate_sigma_radps * p->yaw_rate_sigma_radps;
    const float dt2 = dt * dt, rdt = ri * dt;
    float f[3][3], fp[3][3], fpf[3][3], q[3][3];
    int i, j;
    s->mean[0] = x + (rot_x - own->vel_mps[0] + ri * y) * dt; /* dx/dt = R(psi) v_j - v_i + r_i y */
    s->mean[1] = y + (rot_y - own->vel_mps[1] - ri * x) * dt; /* dy/dt = ... - r_i x */
    s->mean[2] = wrap_pi(psi + (rj - ri) * dt);               /* dpsi/dt = r_j - r_i */
    f[0][0] = 1.0f, f[0][1] = rdt, f[0][2] = -rot_y * dt;     /* jacoF: d(s + f dt)/ds */
    f[1][0] = -rdt, f[1][1] = 1.0f, f[1][2] = rot_x * dt;
    f[2][0] = 0.0f, f[2][1] = 0.0f, f[2][2] = 1.0f;
    /* B Q B^T in relative_localization.c's closed form, on the mean before the step */
    q[0][0] = (2.0f * sv + sr * y * y) * dt2;
    q[1][1] = (2.0f * sv + sr * x * x) * dt2;
    q[0][1] = q[1][0] = -(sr * x * y) * dt2;
    q[0][2] = q[2][0] = -(sr * y) * dt2;
    q[1][2] = q[2][1] = (sr * x) * dt2;
    q[2][2] = 2.0f * sr * dt2;
    mul_ab(f, s->cov, fp);
    mul_abt(fp, f, fpf);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) s->cov[i][j] = fpf[i][j] + q[i][j];
    }
}

/* relative_ekf.prefilter_range for one received range: the median jump filter, the history, the bias. */
static float prefilter(const i2sl_ekf_params *p, i2sl_ekf_pair *s, float raw) {
    float d = raw;
    if (p->median_jump_m > 0.0f && s->range_count >= I2SL_EKF_HISTORY) {
        const float med = median3(s->range_hist_m);
        if (abs_f(d - med) > p->median_jump_m) d = med;
    }
    s->range_hist_m[s->next_slot] = raw; /* the raw range enters the history either way */
    s->next_slot = (s->next_slot + 1) % I2SL_EKF_HISTORY;
    if (s->range_count < I2SL_EKF_HISTORY) ++s->range_count;
    return d - (p->range_bias_slope * d + p->range_bias_offset_m);
}

/* relative_ekf.range_update for one pair; applied unless the gate refuses it. Returns nu^2 / S. */
static float range_update(const i2sl_ekf_params *p, i2sl_ekf_pair *s, float z, float dh) {
    const float x = s->mean[0], y = s->mean[1], r = p->range_sigma_m * p->range_sigma_m;
    const float d = sqrtf(x * x + y * y + dh * dh) + p->min_range_m; /* predicted range */
    const float h[3] = {x / d, y / d, 0.0f};                          /* d(range)/ds */
    float ph[3], k[3], a[3][3], ap[3][3], apa[3][3], sinn, nu, nis;
    int i, j;
    for (i = 0; i < 3; ++i) ph[i] = s->cov[i][0] * h[0] + s->cov[i][1] * h[1] + s->cov[i][2] * h[2]; /* P H^T */
    sinn = h[0] * ph[0] + h[1] * ph[1] + h[2] * ph[2] + r; /* S = H P H^T + R */
    for (i = 0; i < 3; ++i) k[i] = ph[i] / sinn;           /* Kalman gain */
    nu = z - d;                                            /* innovation */
    nis = nu * nu / sinn;
    if (p->gate_nis > 0.0f && !(nis <= p->gate_nis)) return nis;
    for (i = 0; i < 3; ++i) s->mean[i] += k[i] * nu;
    s->mean[2] = wrap_pi(s->mean[2]);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) a[i][j] = (i == j ? 1.0f : 0.0f) - k[i] * h[j]; /* A = I - K H */
    }
    mul_ab(a, s->cov, ap);
    mul_abt(ap, a, apa);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) s->cov[i][j] = apa[i][j] + r * k[i] * k[j]; /* Joseph form: A P A^T + K R K^T */
    }
    for (i = 0; i < 3; ++i) {
        for (j = i + 1; j < 3; ++j) s->cov[i][j] = s->cov[j][i] = 0.5f * (s->cov[i][j] + s->cov[j][i]);
    }
    s->updated = 1;
    return nis;
}

int i2sl_ekf_init(const i2sl_ekf_params *params, i2sl_ekf_state *state, int32_t pairs) {
    int32_t j;
    int a, b;
    if (pairs < 1 || pairs > I2SL_EKF_MAX_PAIRS) return -1;
    state->pairs = pairs;
    for (j = 0; j < pairs; ++j) {
        i2sl_ekf_pair *s = &state->pair[j];
        for (a = 0; a < 3; ++a) {
            s->mean[a] = 0.0f;
            s->range_hist_m[a] = 0.0f;
            for (b = 0; b < 3; ++b) s->cov[a][b] = 0.0f;
        }
        s->cov[0][0] = s->cov[1][1] = params->init_pos_var_m2;
        s->cov[2][2] = params->init_yaw_var_rad2;
        s->msg_vel_mps[0] = s->msg_vel_mps[1] = 0.0f;
        s->msg_yaw_rate_radps = s->msg_height_m = s->height_diff_m = 0.0f;
        s->age_s = INFINITY;
        s->nis = NAN;
        s->range_count = s->next_slot = s->heard = s->updated = 0;
    }
    return 0;
}

int i2sl_ekf_step(const i2sl_ekf_params *params, i2sl_ekf_state *state, const i2sl_ekf_own *own,
                  const i2sl_ekf_link *links, float dt_s) {
    int32_t j;
    if (state->pairs < 1 || state->pairs > I2SL_EKF_MAX_PAIRS) return -1;
    for (j = 0; j < state->pairs; ++j) {
        i2sl_ekf_pair *s = &state->pair[j];
        const i2sl_ekf_link *in = &links[j];
        const int rec = in->received != 0;
        if (rec) { /* the message rides on the range: take it */
            s->msg_vel_mps[0] = in->vel_mps[0];
            s->msg_vel_mps[1] = in->vel_mps[1];
            s->msg_yaw_rate_radps = in->yaw_rate_radps;
            s->msg_height_m = in->height_m;
            s->heard = 1;
        }
        s->updated = 0;
        if (!s->heard) { /* never heard: the prior stays, the clock runs */
            s->age_s += dt_s;
            continue;
        }
        predict(params, s, own, dt_s);
        s->height_diff_m = s->msg_height_m - own->height_m; /* h_j - h_i */
        if (rec) {
            s->nis = range_update(params, s, prefilter(params, s, in->range_m), s->height_diff_m);
            s->age_s = 0.0f;
        } else { /* lost: no update, the last message held */
            s->nis = NAN;
            s->age_s += dt_s;
        }
    }
    return 0;
}

int i2sl_ekf_estimate(const i2sl_ekf_params *params, const i2sl_ekf_state *state, int32_t j, float rel[3]) {
    const i2sl_ekf_pair *s;
    if (j < 0 || j >= state->pairs) return -1;
    s = &state->pair[j];
    rel[0] = s->mean[0];
    rel[1] = s->mean[1];
    rel[2] = s->height_diff_m;
    return s->heard && s->age_s <= params->stale_after_s;
}
