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

#define SYS_OPEN 0x01
#define SYS_CLOSE 0x02
#define SYS_WRITE0 0x04
#define SYS_WRITE 0x05
#define SYS_READ 0x06
#define SYS_EXIT 0x18
#define ADP_STOPPED_APPLICATION_EXIT 0x20026
#define ADP_STOPPED_RUNTIME_ERROR 0x20023
#define SYST_CSR (*(volatile uint32_t *)0xE000E010)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018)
#define TICK_MASK 0xFFFFFFu
#define PAINT 0x5AFEC0DEu
#define PAINT_BYTES 32768u /* stack painted below main's frame before each decision */
#define CAL_LOOPS 100000u  /* the calibration loop: 2 instructions (subs, bne) per pass */

extern uint32_t _ebss;
static float window[I2SL_SLOTS][I2SL_HISTORY][I2SL_CHANNELS];

static int32_t semihost(int32_t op, const void *arg) {
    register int32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

static void fail(const char *why) {
    (void)semihost(SYS_WRITE0, why);
    (void)semihost(SYS_EXIT, (const void *)ADP_STOPPED_RUNTIME_ERROR);
    for (;;) {
    }
}

static int32_t open_file(const char *name, int32_t mode, int32_t length) {
    const int32_t arg[3] = {(int32_t)(uintptr_t)name, mode, length};
    int32_t fd = semihost(SYS_OPEN, arg);
    if (fd < 0) fail("i2sl harness: cannot open in.bin or out.bin\n");
    return fd;
}

/* SYS_READ and SYS_WRITE return the bytes not transferred: anything but 0 is a failure. */
static void transfer(int32_t op, int32_t fd, void *buf, uint32_t bytes) {
    const int32_t arg[3] = {fd, (int32_t)(uintptr_t)buf, (int32_t)bytes};
    if (semihost(op, arg) != 0) fail("i2sl harness: short read or write\n");
}

/* SysTick ticks of CAL loop passes of `subs; bne` (2 instructions each). */
static __attribute__((noinline)) uint32_t loop_ticks(uint32_t passes) {
    uint32_t t0 = SYST_CVR, t1;
    __asm__ volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(passes) : : "cc");
    t1 = SYST_CVR;
    return (t0 - t1) & TICK_MASK;
}

int main(void) {
    int32_t in, out, head[4], n, i;
    uint32_t sp, t0, t1, header[6];
    SYST_RVR = TICK_MASK;
    SYST_CVR = 0;
    SYST_CSR = 0x5; /* ENABLE, CLKSOURCE = processor clock, no interrupt */
    in = open_file("in.bin", 1, 6);   /* "rb" */
    out = open_file("out.bin", 5, 7); /* "wb" */
    transfer(SYS_READ, in, head, sizeof head);
    if (head[1] < 1 || head[1] > I2SL_SLOTS - 1) fail("i2sl harness: neighbour count out of range\n");
    if (head[2] != I2SL_HISTORY || head[3] != I2SL_CHANNELS) {
        fail("i2sl harness: the windows' history or channel count is not the build's\n");
    }
    t0 = SYST_CVR;
    t1 = SYST_CVR;
    header[0] = 0x4C533249u; /* "I2SL" */
    header[1] = (uint32_t)head[0];
    header[2] = (t0 - t1) & TICK_MASK;
    header[3] = CAL_LOOPS;
    header[4] = loop_ticks(CAL_LOOPS);
    header[5] = loop_ticks(2 * CAL_LOOPS);
    transfer(SYS_WRITE, out, header, sizeof header);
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
