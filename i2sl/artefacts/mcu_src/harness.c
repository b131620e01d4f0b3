/* i2sl MCU build: the QEMU run of the controller (netduinoplus2, semihosting, SysTick under -icount).
 *
 * Reads in.bin (int32 count, int32 neighbours, int32 history, int32 channels per reading, then count
 * windows of float32 [1 + neighbours][I2SL_HISTORY][I2SL_CHANNELS]; I2SL_CHANNELS is 4, or 12 for a
 * model with the messages; history and channels must be the build's) and writes out.bin: a header
 * (uint32 magic "I2SL", count,
 * ticks of an empty measurement, the calibration loop's length and its ticks at 1x and 2x that
 * length), then per window float32 command[3], uint32 ticks of the decision, uint32 stack bytes
 * it used, int32 what i2sl_decide returned. Exits through SYS_EXIT: success or a run-time error.
 */
#include <stdint.h>

#include "i2sl_controller.h"
#include "semihost.h"

static float window[I2SL_SLOTS][I2SL_HISTORY][I2SL_CHANNELS];

int main(void) {
    int32_t in, out, head[4], n, i;
    uint32_t sp, t0, t1;
    systick_start();
    in = open_file("in.bin", 1, 6);   /* "rb" */
    out = open_file("out.bin", 5, 7); /* "wb" */
    transfer(SYS_READ, in, head, sizeof head);
    if (head[1] < 1 || head[1] > I2SL_SLOTS - 1) fail("i2sl harness: neighbour count out of range\n");
    if (head[2] != I2SL_HISTORY || head[3] != I2SL_CHANNELS) {
        fail("i2sl harness: the windows' history or channel count is not the build's\n");
    }
    write_header(out, (uint32_t)head[0]);
    n = head[0];
    for (i = 0; i < n; ++i) {
        float command[3];
        uint32_t record[6];
        volatile uint32_t *p, *lo;
        int32_t rc, t;
        union {
            float f;
            uint32_t u;
        } bits;
        transfer(SYS_READ, in, window, (uint32_t)(1 + head[1]) * I2SL_HISTORY * I2SL_CHANNELS * sizeof(float));
        __asm__ volatile("mov %0, sp" : "=r"(sp));
        lo = (volatile uint32_t *)(sp - PAINT_BYTES);
        if ((uintptr_t)lo < (uintptr_t)&_ebss) lo = (volatile uint32_t *)&_ebss;
        for (p = lo; (uintptr_t)p < sp; ++p) *p = PAINT;
        t0 = SYST_CVR;
        rc = i2sl_decide(&window[0][0][0], head[1], command);
        t1 = SYST_CVR;
        for (p = lo; (uintptr_t)p < sp && *p == PAINT; ++p) {
        }
        for (t = 0; t < 3; ++t) {
            bits.f = command[t];
            record[t] = bits.u;
        }
        record[3] = (t0 - t1) & TICK_MASK;
        record[4] = sp - (uint32_t)(uintptr_t)p; /* PAINT_BYTES: the stack reached the painted floor */
        record[5] = (uint32_t)rc;
        transfer(SYS_WRITE, out, record, sizeof record);
    }
    (void)semihost(SYS_CLOSE, &out);
    (void)semihost(SYS_CLOSE, &in);
    (void)semihost(SYS_EXIT, (const void *)ADP_STOPPED_APPLICATION_EXIT);
    for (;;) {
    }
}
