/* i2sl: Li et al. 2020's range-based relative EKF (arXiv 2003.05853), one observer over its pairs.
 *
 * A C99, float32 port of i2sl/estimation/relative_ekf.py's step for ONE observer i and its
 * neighbours j = 0 .. pairs - 1 (the leader and the other followers): the same prediction (Euler,
 * F P F^T + B Q B^T in Li et al.'s closed form), the lpsTwrTag.c median pre-filter, the linear
 * range-bias model, the scalar range update in Joseph form (A P A^T + R K K^T, then symmetrised),
 * the optional NIS gate and the staleness clock. No heap, no global that changes; from libm only
 * sqrtf, cosf and sinf. The caller owns the state (i2sl_ekf_state, sized by I2SL_EKF_MAX_PAIRS).
 *
 * Frames and units: each pair's state is [x_ij m, y_ij m, psi_ij rad], j relative to i in i's yaw
 * frame; velocities in each drone's own yaw frame [m/s], yaw rates [rad/s], heights [m], ranges [m].
 */
#ifndef I2SL_RELATIVE_EKF_H
#define I2SL_RELATIVE_EKF_H

#include <stdint.h>

#ifndef I2SL_EKF_MAX_PAIRS
#define I2SL_EKF_MAX_PAIRS 16 /* pairs one state holds; the MCU build sets 6 (the leader and 5 followers) */
#endif
#define I2SL_EKF_HISTORY 3 /* raw ranges kept per pair by the median pre-filter */

/* RelativeEkfParams: a switch off (median filter, gate) is a value <= 0 (Python's None). */
typedef struct {
    int32_t estimate_yaw;       /* 0: i2sl's fixed yaw, the yaw rates multiplied by 0 */
    float vel_sigma_mps;        /* sigma of each velocity input per step [m/s] */
    float yaw_rate_sigma_radps; /* sigma of each yaw-rate input per step [rad/s] */
    float range_sigma_m;        /* sigma of one range [m] (> 0) */
    float init_pos_var_m2;      /* prior variance of x and y [m^2] */
    float init_yaw_var_rad2;    /* prior variance of psi [rad^2] */
    float range_bias_slope;     /* d_used = d - (slope d + offset) [-] */
    float range_bias_offset_m;  /* [m] */
    float median_jump_m;        /* replace a range farther than this from the last 3's median [m]; <= 0: off */
    float gate_nis;             /* skip an update whose nu^2 / S exceeds this; <= 0: off */
    float stale_after_s;        /* a pair is stale without an exchange this long [s] */
    float min_range_m;          /* added to the predicted range so H is finite at the origin [m] */
} i2sl_ekf_params;

/* One pair's filter (RelativeEkfState's [e, i, j] entries). */
typedef struct {
    float mean[3];               /* [x m, y m, psi rad] */
    float cov[3][3];             /* its covariance */
    float msg_vel_mps[2];        /* j's last sent velocity, j's yaw frame [m/s] */
    float msg_yaw_rate_radps;    /* j's last sent yaw rate [rad/s] */
    float msg_height_m;          /* j's last sent height [m] */
    float height_diff_m;         /* h_j - h_i at the last step the pair was heard [m] */
    float age_s;                 /* time since the last exchange [s] (INFINITY before any) */
    float range_hist_m[I2SL_EKF_HISTORY]; /* the last raw ranges [m] */
    float nis;                   /* nu^2 / S of the last step's range (NAN where none) */
    int32_t range_count;         /* ranges received, saturated at I2SL_EKF_HISTORY */
    int32_t next_slot;           /* where the next raw range goes (the count modulo 3) */
    int32_t heard;               /* 1: at least one exchange arrived */
    int32_t updated;             /* 1: a range update was applied at the last step */
} i2sl_ekf_pair;

typedef struct {
    int32_t pairs; /* neighbours tracked, 1 .. I2SL_EKF_MAX_PAIRS */
    i2sl_ekf_pair pair[I2SL_EKF_MAX_PAIRS];
} i2sl_ekf_state;

/* The observer's own estimate this step. */
typedef struct {
    float vel_mps[2];     /* own horizontal velocity, own yaw frame [m/s] */
    float yaw_rate_radps; /* own yaw rate [rad/s] */
    float height_m;       /* own height [m] */
} i2sl_ekf_own;

/* One neighbour's exchange this step: when received is 0 the other fields are not read. */
typedef struct {
    int32_t received;     /* 1: a ranging exchange (the range and j's message) arrived */
    float range_m;        /* the measured range [m] */
    float vel_mps[2];     /* j's sent velocity, j's yaw frame [m/s] */
    float yaw_rate_radps; /* j's sent yaw rate [rad/s] */
    float height_m;       /* j's sent height [m] */
} i2sl_ekf_link;

/* Every pair at s = 0 with P = diag(P_xy, P_xy, P_psi), nothing heard. 0, or -1 for pairs out of range. */
int i2sl_ekf_init(const i2sl_ekf_params *params, i2sl_ekf_state *state, int32_t pairs);

/* Advance every pair by dt_s seconds: take the new messages, predict every heard pair with the
 * messages held, then pre-filter and fuse the ranges that arrived. links: state->pairs entries.
 * 0, or -1 for a state of pairs out of range. */
int i2sl_ekf_step(const i2sl_ekf_params *params, i2sl_ekf_state *state, const i2sl_ekf_own *own,
                  const i2sl_ekf_link *links, float dt_s);

/* Pair j's estimate p_j - p_i [m], [x, y, h_j - h_i], into rel; returns 1 if the pair is fresh
 * (heard, and an exchange within stale_after_s), 0 if not, -1 for j out of range. */
int i2sl_ekf_estimate(const i2sl_ekf_params *params, const i2sl_ekf_state *state, int32_t j, float rel[3]);

#endif /* I2SL_RELATIVE_EKF_H */
