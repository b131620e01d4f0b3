/* i2sl MCU build: the QEMU run of the relative EKF's C port (netduinoplus2, semihosting, SysTick under -icount).
 *
 * Reads in.bin: int32 sequences, steps, pairs, floats per step (4 + 6 pairs); the i2sl_ekf_params
 * struct; float32 dt [s]; then per sequence and step the observer's own [vx, vy, yaw rate, height]
 * and per pair [received, range, vx, vy, yaw rate, height] (i2sl/estimation/relative_ekf_c.py).
 * Each sequence starts from i2sl_ekf_init. A decision is one i2sl_ekf_step over the pairs and the
 * read-out of every pair's estimate and freshness (what the expert would be handed).
 * Writes out.bin: the header of semihost.h (count = sequences x steps), then per decision uint32
 * ticks, uint32 stack bytes it used, int32 what i2sl_ekf_step returned, and per pair float32
 * [x, y, h_j - h_i] and int32 fresh. Exits through SYS_EXIT: success or a run-time error.
 */
#include <stdint.h>

#include "relative_ekf.h"
#include "semihost.h"

static i2sl_ekf_params params;
static i2sl_ekf_state state;
static i2sl_ekf_own own;
static i2sl_ekf_link links[I2SL_EKF_MAX_PAIRS];
static float step_in[4 + 6 * I2SL_EKF_MAX_PAIRS];
static uint32_t record[3 + 4 * I2SL_EKF_MAX_PAIRS];

int main(void) {
    int32_t in, out, head[4], seq, k, j;
    uint32_t sp, t0, t1;
    float dt;
    systick_start();
    in = open_file("in.bin", 1, 6);   /* "rb" */
    out = open_file("out.bin", 5, 7); /* "wb" */
    transfer(SYS_READ, in, head, sizeof head);
    if (head[2] < 1 || head[2] > I2SL_EKF_MAX_PAIRS) fail("i2sl EKF harness: pair count out of range\n");
    if (head[3] != 4 + 6 * head[2]) fail("i2sl EKF harness: the floats per step are not 4 + 6 pairs\n");
    transfer(SYS_READ, in, &params, sizeof params);
    transfer(SYS_READ, in, &dt, sizeof dt);
    write_header(out, (uint32_t)(head[0] * head[1]));
    for (seq = 0; seq < head[0]; ++seq) {
        if (i2sl_ekf_init(&params, &state, head[2]) != 0) fail("i2sl EKF harness: i2sl_ekf_init refused\n");
        for (k = 0; k < head[1]; ++k) {
            volatile uint32_t *p, *lo;
            int32_t rc;
            transfer(SYS_READ, in, step_in, (uint32_t)head[3] * sizeof(float));
            own.vel_mps[0] = step_in[0];
            own.vel_mps[1] = step_in[1];
            own.yaw_rate_radps = step_in[2];
            own.height_m = step_in[3];
            for (j = 0; j < head[2]; ++j) {
                const float *v = &step_in[4 + 6 * j];
                links[j].received = v[0] > 0.5f;
                links[j].range_m = v[1];
                links[j].vel_mps[0] = v[2];
                links[j].vel_mps[1] = v[3];
                links[j].yaw_rate_radps = v[4];
                links[j].height_m = v[5];
            }
            __asm__ volatile("mov %0, sp" : "=r"(sp));
            lo = (volatile uint32_t *)(sp - PAINT_BYTES);
            if ((uintptr_t)lo < (uintptr_t)&_ebss) lo = (volatile uint32_t *)&_ebss;
            for (p = lo; (uintptr_t)p < sp; ++p) *p = PAINT;
            t0 = SYST_CVR;
            rc = i2sl_ekf_step(&params, &state, &own, links, dt);
            for (j = 0; j < head[2]; ++j) {
                union {
                    float f[3];
                    uint32_t u[3];
                } rel;
                int32_t fresh = i2sl_ekf_estimate(&params, &state, j, rel.f);
                record[3 + 4 * j] = rel.u[0];
                record[4 + 4 * j] = rel.u[1];
                record[5 + 4 * j] = rel.u[2];
                record[6 + 4 * j] = (uint32_t)fresh;
            }
            t1 = SYST_CVR;
            for (p = lo; (uintptr_t)p < sp && *p == PAINT; ++p) {
            }
            record[0] = (t0 - t1) & TICK_MASK;
            record[1] = sp - (uint32_t)(uintptr_t)p; /* PAINT_BYTES: the stack reached the painted floor */
            record[2] = (uint32_t)rc;
            transfer(SYS_WRITE, out, record, (uint32_t)(3 + 4 * head[2]) * sizeof(uint32_t));
        }
    }
    (void)semihost(SYS_CLOSE, &out);
    (void)semihost(SYS_CLOSE, &in);
    (void)semihost(SYS_EXIT, (const void *)ADP_STOPPED_APPLICATION_EXIT);
    for (;;) {
    }
}
