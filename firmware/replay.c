/*
 * replay.c - replay a recorded sequence through the controller and print every command.
 *
 * tr_controller_init once with replay_params, then tr_controller_step for each
 * recorded sample (replay_t, replay_meas, replay_ref of the generated
 * replay_data.h, firmware/make_replay.py). Output, one line each, values as
 * hex bit patterns (replay_fmt.h):
 *
 *   TILTMRAC-REPLAY 1 real=f32 n=200
 *   FIELDS T:4 alpha:4 u:5 h:1 V:1 dtheta_norm:1 v:6 phi_ref:1
 *   INIT <init return code, decimal>
 *   S <k> <status, 8 hex> <T[4]> <alpha[4]> <u[5]> <h> <V> <dtheta_norm> <v[6]> <phi_ref>
 *   ...
 *   C <k> <SysTick ticks of step k, decimal>    (the image only, after each S line)
 *   END
 *   STACK <deepest stack use in bytes>     (the image only)
 *   CALIB <n> <ticks of a loop of 2 n instructions>   (the image only)
 *
 * The same file is the Cortex-M4F image's main (float, semihost.c) and the
 * host's double reference (host_io.c); both print the same format.
 * No heap, no printf: the state lives in .bss, the line buffer on the stack (one line at a time:
 * main's frame is the bottom of the deepest stack chain).
 */
#include <stdint.h>

#include "fw_io.h"
#include "replay_data.h"
#include "replay_fmt.h"
#include "tr_controller.h"

static tr_controller controller;

/* The longest line: an S line, "S <k> <status>" and its 23 reals (the FIELDS line) of up to 17
 * characters each (a space and 16 hex digits of a double on the host). */
#define FW_LINE_SIZE (32 + 17 * (4 + 4 + 5 + 1 + 1 + 1 + 6 + 1))

/* the calibration loop's iterations: 2 million instructions, 24 bits of ticks hold far more */
#define FW_CALIB_LOOPS 1000000L

int main(void) {
  char line[FW_LINE_SIZE];
  char* p;
  int k, rc;
  long stack, calib;

  p = fmt_str(line, "TILTMRAC-REPLAY 1 real=" REPLAY_REAL_NAME " n=");
  p = fmt_dec(p, REPLAY_N);
  p = fmt_str(p, "\nFIELDS T:4 alpha:4 u:5 h:1 V:1 dtheta_norm:1 v:6 phi_ref:1\nINIT ");
  rc = tr_controller_init(&controller, &replay_params);
  p = fmt_dec(p, rc);
  if (rc != 0) {
    p = fmt_str(p, " ");
    p = fmt_str(p, tr_controller_field_name(rc));
  }
  p = fmt_str(p, "\n");
  *p = '\0';
  fw_write(line);
  if (rc != 0) return 2;

  fw_clock_start();
  for (k = 0; k < REPLAY_N; ++k) {
    tr_cmd cmd;
    const long t0 = fw_clock();
    const int32_t status = tr_controller_step(&controller, replay_t[k], &replay_meas[k], &replay_ref[k], &cmd);
    const long t1 = fw_clock();
    p = fmt_str(line, "S ");
    p = fmt_dec(p, k);
    *p++ = ' ';
    p = fmt_u32(p, (uint32_t)status);
    p = fmt_reals(p, cmd.T, 4);
    p = fmt_reals(p, cmd.alpha, 4);
    p = fmt_reals(p, cmd.u, 5);
    p = fmt_reals(p, &cmd.h, 1);
    p = fmt_reals(p, &cmd.V, 1);
    p = fmt_reals(p, &cmd.dtheta_norm, 1);
    p = fmt_reals(p, cmd.v, 6);
    p = fmt_reals(p, &cmd.phi_ref, 1);
    *p++ = '\n';
    *p = '\0';
    fw_write(line);
    if (t0 >= 0) {
      p = fmt_str(line, "C ");
      p = fmt_dec(p, k);
      *p++ = ' ';
      p = fmt_dec(p, (t1 - t0) & FW_CLOCK_MASK);
      *p++ = '\n';
      *p = '\0';
      fw_write(line);
    }
  }

  p = fmt_str(line, "END\n");
  stack = fw_stack_used();
  if (stack >= 0) {
    p = fmt_str(p, "STACK ");
    p = fmt_dec(p, stack);
    *p++ = '\n';
  }
  calib = fw_clock_calibrate(FW_CALIB_LOOPS);
  if (calib >= 0) {
    p = fmt_str(p, "CALIB ");
    p = fmt_dec(p, FW_CALIB_LOOPS);
    *p++ = ' ';
    p = fmt_dec(p, calib);
    *p++ = '\n';
  }
  *p = '\0';
  fw_write(line);
  return 0;
}
