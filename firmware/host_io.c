/* host_io.c - fw_io.h on the host (the double-precision reference build of replay.c). */
#include <stdio.h>
#include <stdlib.h>

#include "fw_io.h"

void fw_write(const char* s) { fputs(s, stdout); }

void fw_exit(int status) {
  fflush(stdout);
  exit(status);
}

long fw_stack_used(void) { return -1; }

void fw_clock_start(void) {}

long fw_clock(void) { return -1; }

long fw_clock_calibrate(long n) {
  (void)n;
  return -1;
}
