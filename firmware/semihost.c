/*
 * semihost.c - ARM semihosting for the Cortex-M4F image, written directly.
 *
 * A semihosting call on M-profile is `bkpt 0xab` with the operation in r0 and
 * its argument in r1; the debugger (here QEMU, -semihosting-config enable=on)
 * performs it and resumes after the bkpt with the result in r0. Only three
 * operations are used:
 *   SYS_WRITEC        0x03  one character (r1 -> the char)
 *   SYS_WRITE0        0x04  a NUL-terminated string (r1 -> the string)
 *   SYS_EXIT          0x18  stop; r1 = ADP_Stopped_ApplicationExit (status 0)
 *                           or ADP_Stopped_RunTimeErrorUnknown (status 1)
 *   SYS_EXIT_EXTENDED 0x20  stop; r1 -> {reason, status}: the exit status is
 *                           passed through (QEMU supports it for AArch32 too)
 * Nothing from newlib's stdio or its semihosting syscalls (librdimon) is linked.
 */
#include <stdint.h>

#include "fw_io.h"

#define SYS_WRITEC 0x03
#define SYS_WRITE0 0x04
#define SYS_EXIT 0x18
#define SYS_EXIT_EXTENDED 0x20
#define ADP_STOPPED_APPLICATION_EXIT 0x20026u
#define ADP_STOPPED_RUNTIME_ERROR_UNKNOWN 0x20023u

static inline uint32_t fw_semihost(uint32_t op, const void* arg) {
  register uint32_t r0 __asm__("r0") = op;
  register const void* r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

void fw_write(const char* s) { (void)fw_semihost(SYS_WRITE0, s); }

void fw_putc(char c);
void fw_putc(char c) { (void)fw_semihost(SYS_WRITEC, &c); }

void fw_exit(int status) {
  const uint32_t block[2] = {ADP_STOPPED_APPLICATION_EXIT, (uint32_t)status};
  (void)fw_semihost(SYS_EXIT_EXTENDED, block);
  /* a debugger without SYS_EXIT_EXTENDED: plain SYS_EXIT (status 0 or 1) */
  (void)fw_semihost(SYS_EXIT, (const void*)(uintptr_t)(status == 0 ? ADP_STOPPED_APPLICATION_EXIT
                                                                     : ADP_STOPPED_RUNTIME_ERROR_UNKNOWN));
  for (;;) {
    __asm__ volatile("wfi");
  }
}

/* The stack region painted by startup.S (linker symbols of mps2_an386.ld). */
extern uint32_t __stack_limit[], __stack_top[];
#define FW_STACK_PAINT 0x5AA5F00Du

long fw_stack_used(void) {
  const uint32_t* p = __stack_limit;
  while (p < __stack_top && *p == FW_STACK_PAINT) ++p;
  return (long)((const char*)__stack_top - (const char*)p);
}

/* Any fault or unexpected exception: say which and stop with status 3. */
void fw_fault(void);
void fw_fault(void) {
  uint32_t ipsr;
  char msg[] = "FAULT exception 00\n";
  __asm__ volatile("mrs %0, ipsr" : "=r"(ipsr));
  msg[16] = (char)('0' + (ipsr / 10) % 10);
  msg[17] = (char)('0' + ipsr % 10);
  fw_write(msg);
  fw_exit(3);
}

/* SysTick (ARMv7-M): CSR, RVR, CVR. Counting down from RVR at the processor clock
 * (CSR.CLKSOURCE = 1), no interrupt (CSR.TICKINT = 0): a 24-bit free-running clock. */
#define SYST_CSR (*(volatile uint32_t*)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t*)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t*)0xE000E018u)

void fw_clock_start(void) {
  SYST_RVR = (uint32_t)FW_CLOCK_MASK;
  SYST_CVR = 0u; /* any write clears it; it reloads from RVR on the next tick */
  SYST_CSR = 5u; /* ENABLE | CLKSOURCE */
}

/* elapsed ticks as an up-count, modulo 2^24 */
long fw_clock(void) { return (long)(((uint32_t)FW_CLOCK_MASK - SYST_CVR) & (uint32_t)FW_CLOCK_MASK); }

long fw_clock_calibrate(long n) {
  register uint32_t count = (uint32_t)n;
  long t0, t1;
  t0 = fw_clock();
  __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(count) : : "cc");
  t1 = fw_clock();
  return (t1 - t0) & FW_CLOCK_MASK;
}
