/* i2sl MCU build: the smallest firmware around the relative EKF's C port (one decision), for flash and RAM. */
#include "relative_ekf.h"

static i2sl_ekf_params params;
static i2sl_ekf_state state;
static i2sl_ekf_own own;
static i2sl_ekf_link links[I2SL_EKF_MAX_PAIRS];
volatile float sink;

int main(void) {
    float rel[3];
    int32_t j;
    (void)i2sl_ekf_init(&params, &state, I2SL_EKF_MAX_PAIRS);
    (void)i2sl_ekf_step(&params, &state, &own, links, 0.1f);
    for (j = 0; j < I2SL_EKF_MAX_PAIRS; ++j) {
        sink += (float)i2sl_ekf_estimate(&params, &state, j, rel) + rel[0] + rel[1] + rel[2];
    }
    for (;;) {
    }
}
