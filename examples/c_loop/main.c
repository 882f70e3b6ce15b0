/* Your own control loop around the tipqp planner: one step() every 25 ms (TIPQP_DT).
 *
 * The planner is plain C99 with no allocation after init: the memory block below is taken once at
 * start-up, so the loop itself allocates nothing. Here the robot is a stand-in: the measured joint
 * angles and base pose are the previous ones integrated with the command (on a robot, read them
 * from the encoders and the odometry instead).
 *
 *   c_loop INPUTS.txt STEPS [PERIOD_MS]
 *
 * INPUTS.txt: whitespace-separated numbers, in this order: q0[NQ], base_pose[3] (x, y, yaw),
 * g_C[3], load[NLOAD], csp[3*NS], ee_ref_p[3*NEE], ee_ref_R[9*NEE] (each column-major), lambda,
 * task_gain. The reference is held fixed for the whole run. PERIOD_MS defaults to the robot's dt;
 * 0 runs the steps back to back. Prints one line per step: "k status margin", then "q" and the final
 * joint angles (%.17g), and returns 0 if every step's command came from a solved QP.
 *
 * Build (CMakeLists.txt beside this file, or by hand):
 *   gcc -std=c99 -O2 -Wall -Wextra -Werror -Iruntime/include -Igenerated/omms examples/c_loop/main.c \
 *       -L.build/runtime-omms -ltipqp_omms -Wl,-rpath,$PWD/.build/runtime-omms -lm -o c_loop
 */
#define _POSIX_C_SOURCE 200809L /* clock_nanosleep */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "tipqp/planner.h"

typedef struct inputs {
  double q[TIPQP_NQ], base[3], g[3], load[TIPQP_NLOAD + 1], csp[3 * TIPQP_NS];
  double ref_p[3 * TIPQP_NEE], ref_R[9 * TIPQP_NEE], lambda, task_gain;
} inputs;

static int read_numbers(FILE *f, double *v, int n) {
  int i;
  for (i = 0; i < n; i++)
    if (fscanf(f, "%lf", &v[i]) != 1) return 0;
  return 1;
}

static int read_inputs(const char *path, inputs *in) {
  FILE *f = fopen(path, "r");
  double extra;
  int ok = f && read_numbers(f, in->q, TIPQP_NQ) && read_numbers(f, in->base, 3) && read_numbers(f, in->g, 3) &&
           read_numbers(f, in->load, TIPQP_NLOAD) && read_numbers(f, in->csp, 3 * TIPQP_NS) &&
           read_numbers(f, in->ref_p, 3 * TIPQP_NEE) && read_numbers(f, in->ref_R, 9 * TIPQP_NEE) &&
           read_numbers(f, &in->lambda, 1) && read_numbers(f, &in->task_gain, 1) && fscanf(f, "%lf", &extra) != 1;
  if (f) fclose(f);
  return ok;
}

static void add_ns(struct timespec *t, long ns) {
  t->tv_nsec += ns;
  while (t->tv_nsec >= 1000000000L) t->tv_nsec -= 1000000000L, t->tv_sec++;
}

int main(int argc, char **argv) {
  inputs in;
  if (argc < 3 || argc > 4 || !read_inputs(argv[1], &in)) {
    fprintf(stderr, "usage: %s INPUTS.txt STEPS [PERIOD_MS] (INPUTS.txt: see the comment in main.c)\n", argv[0]);
    return 2;
  }
  long steps = atol(argv[2]);
  double period_ms = argc == 4 ? atof(argv[3]) : 1e3 * TIPQP_DT;
  printf("# %s\n", TIPQP_API(version)());

  /* start-up: the only allocation of the program */
  size_t size = TIPQP_API(memory_size)();
  void *mem = malloc(size);
  tipqp_planner *p = NULL;
  tipqp_status st = mem ? TIPQP_API(init)(mem, size, &p) : TIPQP_ERR_MEM_TOO_SMALL;
  if (st != TIPQP_OK) {
    fprintf(stderr, "tipqp init: %s\n", TIPQP_API(status_str)(st));
    free(mem);
    return 1;
  }

  double qd_prev[TIPQP_NQ] = {0.0}, brake[TIPQP_NQ];
  double qd[TIPQP_NQ], u[TIPQP_NS], zmp[3], F_S[6], V_C[6], ee_p[3 * TIPQP_NEE], ee_R[9 * TIPQP_NEE];
  int i, failed = 0;
  for (i = 0; i < TIPQP_NQ; i++) brake[i] = 0.5 * TIPQP_DT; /* the fallback slows each joint by 0.5 rad/s^2 */
  tipqp_step_output out = {.qd = qd, .u = u, .zmp = zmp, .F_S = F_S, .V_C = V_C, .ee_p = ee_p, .ee_R = ee_R};
  struct timespec next;
  clock_gettime(CLOCK_MONOTONIC, &next);

  for (long k = 0; k < steps; k++) {
    tipqp_step_input si = {
        .q = in.q,
        .qd_prev = qd_prev,
        .base_pose = in.base,
        .g_C = in.g,
        .load = in.load,
        .csp = in.csp,
        .ee_ref_p = in.ref_p,
        .ee_ref_R = in.ref_R,
        .lambda = in.lambda,
        .tpc_on = 1,
        .task_gain = in.task_gain,
        .brake = brake,
    };
    st = TIPQP_API(step)(p, &si, &out);
    printf("%ld %d %.17g\n", k, (int)st, out.margin);
    if (st != TIPQP_OK && st != TIPQP_WARN_MARGIN_LOW && st != TIPQP_WARN_TASK_RELAXED) failed = 1;
    /* stand-in for the robot: apply qd for one period, then "measure" (integrate joints, base by Euler) */
    double c = cos(in.base[2]), s = sin(in.base[2]);
    for (i = 0; i < TIPQP_NQ; i++) in.q[i] += TIPQP_DT * qd[i], qd_prev[i] = qd[i];
    in.base[0] += TIPQP_DT * (c * V_C[0] - s * V_C[1]);
    in.base[1] += TIPQP_DT * (s * V_C[0] + c * V_C[1]);
    in.base[2] += TIPQP_DT * V_C[5];
    if (period_ms > 0.0) { /* absolute deadlines: a late step does not shift the ones after it */
      add_ns(&next, (long)(period_ms * 1e6));
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL);
    }
  }
  printf("q");
  for (i = 0; i < TIPQP_NQ; i++) printf(" %.17g", in.q[i]);
  printf("\n");

  TIPQP_API(release)(p); /* frees the library's planner slot before the memory goes */
  free(mem);
  return failed;
}
