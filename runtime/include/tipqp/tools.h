/**
 * @file tools.h
 * @brief The scenario simulator of the tipqp library: a tool for `tipqp run`, the scenario and
 * soak drivers, not part of the embeddable core (planner.h).
 *
 * run() integrates the joints and an SE(2) base pose open-loop and times every step with
 * CLOCK_MONOTONIC: what a study of a scenario needs, not what a robot's own control loop does
 * (examples/c_loop/ is that loop: step() once per period with the robot's measured state).
 * It stays in the same library because it must drive the one static OSQP workspace through the
 * live planner; a separate library would have to link this one for no gain. An embedder who
 * compiles the runtime into their own build leaves out src/run.c: nothing else uses it.
 */
#ifndef TIPQP_TOOLS_H
#define TIPQP_TOOLS_H

#include "tipqp/planner.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A whole scenario for run(); per-step arrays are row-major, one row per step or time. */
typedef struct tipqp_scenario {
  size_t n_steps;           /* number of steps n */
  const double *q0;         /* [TIPQP_NQ] angles at t_0 */
  const double *qd0;        /* [TIPQP_NQ] rates before t_0; NULL = at rest */
  double base0[3];          /* x, y, yaw of C at t_0 */
  double g_C[3];            /* gravity in C (constant over the scenario) */
  const double *csp;        /* [3*TIPQP_NS] support polygon vertices in C (constant over the scenario) */
  const double *lambda;     /* [n] */
  const double *load;       /* [n*TIPQP_NLOAD] (may be NULL when TIPQP_NLOAD == 0) */
  const double *ee_ref_p;   /* [(n+1)*3*TIPQP_NEE] reference at t_0..t_n */
  const double *ee_ref_R;   /* [(n+1)*9*TIPQP_NEE] reference at t_0..t_n, column-major */
  int tpc_on;               /* for every step */
  double task_gain;         /* for every step */
  double margin_threshold;  /* for every step (see tipqp_step_input) */
  const double *brake;      /* [TIPQP_NQ] for every step, or NULL (see tipqp_step_input) */
  int continue_on_fault;    /* 0: stop after the first failing step; 1: apply the fallback command and go on */
  int no_timing;            /* 1: write 0 in the step_us column (byte-identical logs across runs) */
  double task_relax_weight; /* for every step (see tipqp_step_input) */
  const double *posture;    /* [TIPQP_NQ] for every step; NULL = q0 (see tipqp_step_input) */
  double posture_weight;    /* for every step (see tipqp_step_input) */
  double limit_weight;      /* for every step (see tipqp_step_input) */
} tipqp_scenario;

/* Row k of run()'s log (t_k = k dt), in this order (codegen/tipqp/interface.py log_columns):
 *   t, zmp_x, zmp_y, zmp_z, u_norm (2-norm), u_1..u_ns, ee_pos_err per EE (|p_ref(t_k) - p_W(t_k)|),
 *   ee_rot_err per EE (angle of R_ref(t_k) R_W(t_k)^T), qp_status (tipqp_status), qp_iter,
 *   step_us (CLOCK_MONOTONIC around step()), qd (nq, command over [t_k, t_{k+1}]), q (nq, at t_k),
 *   base x, y, yaw (at t_k), prim_res, dual_res, margin (-max_j u_j), task_scale (s of step k),
 *   ref_t (the reference time tau_k the row's errors are measured against; t_k unless a scaled task
 *   left the reference late).   log_cols = 16 + ns + 2 nee + 2 nq. */

/**
 * @brief Doubles per row of run()'s log. Allocates nothing.
 * @return 16 + ns + 2 nee + 2 nq
 */
size_t TIPQP_API(log_cols)(void);

/**
 * @brief Runs a scenario: step k towards the reference a stretch after the reference time tau_k,
 * integrates q and the SE(2) base pose, writes log row k. Allocates nothing.
 *
 * tau_0 = 0; a step with task scale s moves the reference time by s times the stretch it asked
 * for, so a scaled task leaves the reference late (s < 1) or early (s > 1, where braking as the
 * reference does would tip the robot). The stretch is one step on time, up to two while late
 * (catching up when the bounds allow) and down to half a step while early; the reference tables
 * are interpolated at tau (linearly in position, along the geodesic in rotation). Without
 * scaling tau_k = t_k exactly.
 *
 * Stops after the first failing step (its row is written) unless sc->continue_on_fault, which
 * integrates the fallback command and goes on. TIPQP_WARN_MARGIN_LOW, TIPQP_WARN_TASK_RELAXED and
 * TIPQP_WARN_TASK_SCALED never stop it.
 * @param p            the live planner (init)
 * @param sc           the scenario (arrays caller-owned, only read)
 * @param log          caller-owned, log_rows * log_cols() doubles, row-major
 * @param log_rows     rows of @p log, at least sc->n_steps
 * @param rows_written receives the rows written (updated after every step)
 * @return TIPQP_OK when every step gave OK; else the first fault's status if any step faulted;
 *         else the first warning (MARGIN_LOW, TASK_RELAXED or TASK_SCALED);
 *         TIPQP_ERR_NULL_ARG if a pointer argument or a required scenario array is NULL (or @p p
 *         is not the live planner); TIPQP_ERR_MEM_TOO_SMALL if @p log_rows < sc->n_steps
 */
tipqp_status TIPQP_API(run)(tipqp_planner *p, const tipqp_scenario *sc, double *log, size_t log_rows,
                            size_t *rows_written);

/* The library also exports the generated TIPQP_API(fk) and TIPQP_API(fk_work) (CasADi's calling
 * convention, declared in generated/<robot>/tipqp_<robot>_casadi.h: fk(q[nq]) -> ee_p[3 nee],
 * ee_R[9 nee] column-major, in C). Stateless and independent of the planner slot: `tipqp run`
 * anchors a scenario's task at the start pose with it, so a compiled run needs no symbolic model. */

#ifdef __cplusplus
}
#endif

#endif /* TIPQP_TOOLS_H */
