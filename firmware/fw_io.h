/*
 * fw_io.h - the only I/O the replay uses: write a NUL-terminated string, exit.
 *
 * On the Cortex-M4F image (semihost.c) these are ARM semihosting calls made
 * directly with `bkpt 0xab` (SYS_WRITE0, SYS_EXIT_EXTENDED): no printf, no
 * malloc, no newlib stdio. On the host reference build (host_io.c) they are
 * fputs(stdout) and exit().
 */
#ifndef FW_IO_H
#define FW_IO_H

/* Write s (NUL-terminated) to the debug console / stdout. */
void fw_write(const char* s);

/* Stop with this exit status (0 = success). Does not return. */
void fw_exit(int status) __attribute__((noreturn));

/* Deepest stack use so far in bytes, measured from the painted stack region
 * (startup.S paints it before main); -1 where unknown (host build). */
long fw_stack_used(void);

/* A free-running clock for counting the instructions of a piece of code:
 * fw_clock_start() once, then the difference of two fw_clock() readings (modulo 2^24) is
 * the time between them in SysTick ticks. Under QEMU with -icount shift=0 the virtual
 * clock advances one nanosecond per guest instruction, so ticks are instructions times a
 * fixed ratio, which fw_clock_calibrate measures. -1 where there is no clock (host build). */
void fw_clock_start(void);
long fw_clock(void);

/* The ticks a loop of exactly 2 n instructions (subs, bne) takes; -1 on the host. */
long fw_clock_calibrate(long n);

#define FW_CLOCK_MASK 0xFFFFFFL /* SysTick is a 24-bit counter */

#endif /* FW_IO_H */
