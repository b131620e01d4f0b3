/* i2sl MCU build: what the QEMU harnesses share (semihosting I/O, SysTick, the painted stack, the calibration).
 *
 * Included by harness.c (the exported network) and ekf_harness.c (the relative EKF's C port); each
 * function is static, so each harness has its own copy.
 */
#ifndef I2SL_SEMIHOST_H
#define I2SL_SEMIHOST_H

#include <stdint.h>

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

static __attribute__((unused)) int32_t semihost(int32_t op, const void *arg) {
    register int32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

static __attribute__((unused)) void fail(const char *why) {
    (void)semihost(SYS_WRITE0, why);
    (void)semihost(SYS_EXIT, (const void *)ADP_STOPPED_RUNTIME_ERROR);
    for (;;) {
    }
}

static __attribute__((unused)) int32_t open_file(const char *name, int32_t mode, int32_t length) {
    const int32_t arg[3] = {(int32_t)(uintptr_t)name, mode, length};
    int32_t fd = semihost(SYS_OPEN, arg);
    if (fd < 0) fail("i2sl harness: cannot open in.bin or out.bin\n");
    return fd;
}

/* SYS_READ and SYS_WRITE return the bytes not transferred: anything but 0 is a failure. */
static __attribute__((unused)) void transfer(int32_t op, int32_t fd, void *buf, uint32_t bytes) {
    const int32_t arg[3] = {fd, (int32_t)(uintptr_t)buf, (int32_t)bytes};
    if (semihost(op, arg) != 0) fail("i2sl harness: short read or write\n");
}

/* SysTick ticks of CAL loop passes of `subs; bne` (2 instructions each). */
static __attribute__((noinline, unused)) uint32_t loop_ticks(uint32_t passes) {
    uint32_t t0 = SYST_CVR, t1;
    __asm__ volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(passes) : : "cc");
    t1 = SYST_CVR;
    return (t0 - t1) & TICK_MASK;
}

/* SysTick counting down from 2^24 - 1 on the processor clock, no interrupt. */
static __attribute__((unused)) void systick_start(void) {
    SYST_RVR = TICK_MASK;
    SYST_CVR = 0;
    SYST_CSR = 0x5; /* ENABLE, CLKSOURCE = processor clock, no interrupt */
}

/* out.bin's header: magic "I2SL", count, the ticks of an empty measurement, the calibration loop's
 * length and its ticks at 1x and 2x that length. */
static __attribute__((unused)) void write_header(int32_t out, uint32_t count) {
    uint32_t t0, t1, header[6];
    t0 = SYST_CVR;
    t1 = SYST_CVR;
    header[0] = 0x4C533249u; /* "I2SL" */
    header[1] = count;
    header[2] = (t0 - t1) & TICK_MASK;
    header[3] = CAL_LOOPS;
    header[4] = loop_ticks(CAL_LOOPS);
    header[5] = loop_ticks(2 * CAL_LOOPS);
    transfer(SYS_WRITE, out, header, sizeof header);
}

#endif /* I2SL_SEMIHOST_H */
