/* tipqp runtime: one QP per control step for the robot whose generated folder it is built with.
 *
 * Every exported symbol is tipqp_<robot>_<name>, spelled TIPQP_API(name) (robot.h). The caller
 * owns all memory: init carves every work array out of one caller-given block, and nothing is
 * allocated afterwards. OSQP's embedded workspace is a static object of the library, so one
 * library instance serves one planner at a time (init resets it: warm start and rho).
 */
#ifndef TIPQP_PLANNER_H
#define TIPQP_PLANNER_H

#include <stddef.h>

#include "robot.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Numbers are stable (they are written to logs); new codes are appended. */
typedef enum tipqp_status {
  TIPQP_OK = 0,
  TIPQP_ERR_NULL_ARG = 1,             /* a required pointer is NULL, or the planner is not initialised */
  TIPQP_ERR_MEM_TOO_SMALL = 2,        /* memory block or log buffer smaller than required */
  TIPQP_ERR_PATTERN_MISMATCH = 3,     /* CasADi function shapes/sparsity differ from robot.h or OSQP's matrices */
  TIPQP_ERR_NONFINITE_INPUT = 4,      /* NaN or Inf in a step input */
  TIPQP_ERR_EVAL = 5,                 /* a generated function failed or returned NaN/Inf data */
  TIPQP_ERR_QP_PRIMAL_INFEASIBLE = 6, /* OSQP primal infeasible (also l > u in the QP data) */
  TIPQP_ERR_QP_DUAL_INFEASIBLE = 7,   /* OSQP dual infeasible */
  TIPQP_ERR_QP_MAX_ITER = 8,          /* OSQP reached max_iter (also "solved inaccurate") */
  TIPQP_ERR_QP_NONFINITE = 9,         /* OSQP returned NaN/Inf in the solution */
  TIPQP_ERR_QP_OTHER = 10,            /* any other OSQP failure (update error, non-convex, ...) */
  TIPQP_ERR_INPUT_RANGE = 11,         /* finite input out of its range (task_gain not in (0,1], tpc_on not 0/1,
                                         lambda < 0, margin_threshold < 0, task_relax_weight < 0, posture_weight < 0,
                                         limit_weight < 0, a brake entry < 0) */
  TIPQP_WARN_MARGIN_LOW = 12,         /* QP solved and its command is output, but with tpc_on the tip-over margin
                                         (out->margin = -max_j u_j) is below in->margin_threshold: the re-planning
                                         trigger for a supervisor. Not a fault: run() goes on. */
  TIPQP_WARN_TASK_RELAXED = 13,       /* the QP with the task as an equality was infeasible; with
                                         in->task_relax_weight > 0 it was re-solved with the task as a weighted
                                         penalty (tip-over and joint-rate constraints still hard): the command is
                                         valid and safe but the end-effectors leave their reference. Not a fault. */
  TIPQP_STATUS_COUNT = 14
} tipqp_status;

typedef struct tipqp_planner tipqp_planner; /* opaque; lives inside the caller's memory block */

/* Sizes of this build (robot.h), for bindings that cannot read the macros. */
typedef struct tipqp_dims {
  int nq, nwheel, ns, nee, ntask, nload;
  int qp_n, qp_m, p_nnz, a_nnz;
  int log_cols;
  double dt;
  const char *robot;
  const char *manifest_hash;
} tipqp_dims;

/* One control step at t_k. Arrays are caller-owned; sizes in brackets. */
typedef struct tipqp_step_input {
  const double *q;         /* [TIPQP_NQ] joint angles at t_k */
  const double *qd_prev;   /* [TIPQP_NQ] rates applied over [t_{k-1}, t_k] */
  const double *base_pose; /* [3] x, y, yaw of frame C in the world (odometry) */
  const double *g_C;       /* [3] gravity expressed in C */
  const double *load;      /* [TIPQP_NLOAD] load parameters (may be NULL when TIPQP_NLOAD == 0) */
  const double *csp;       /* [3*TIPQP_NS] support polygon vertices in C, counter-clockwise from the normal */
  const double *ee_ref_p;  /* [3*TIPQP_NEE] world EE positions wanted at t_{k+1} */
  const double *ee_ref_R;  /* [9*TIPQP_NEE] world EE rotations wanted at t_{k+1}, column-major */
  double lambda;           /* cost weight passed to the generated qp function */
  int tpc_on;              /* 1: tip-over constraint rows active, 0: off */
  double task_gain;        /* in (0, 1]; 1 = deadbeat: reach the reference in one step */
  double margin_threshold; /* >= 0 (N m s); with tpc_on, margin < threshold -> TIPQP_WARN_MARGIN_LOW; 0 = off */
  const double *brake;     /* [TIPQP_NQ] >= 0, largest rate change per step (rad/s) the fallback may apply,
                              normally gamma * qdd_max * dt; NULL: the fallback stops every joint at once */
  double task_relax_weight; /* >= 0; > 0: a primal-infeasible QP is solved again with the task rows replaced by
                               the penalty weight * |J qd - task|^2 -> TIPQP_WARN_TASK_RELAXED; 0 = off */
  const double *posture;   /* [TIPQP_NQ] nominal joint angles of the posture term; may be NULL when posture_weight == 0 */
  double posture_weight;   /* >= 0; cost + weight * sum_j ((q_j + dt qd_j - posture_j) / h_j)^2 over joints with a
                              finite range (h_j half the scaled range); keeps lambda from walking the arms onto their
                              limits (docs/model.md M13); 0 = the paper's cost */
  double limit_weight;     /* >= 0; cost + weight * sum_j W_j w_j qd_j^2, w_j = min(|dH/dq_j|, 1e3) for a joint whose
                              qd_prev points towards its nearer limit (weighted least norm, docs/model.md M14); 0 = off */
} tipqp_step_input;

/* Results of one step; every array must be caller-provided (sizes in brackets). */
typedef struct tipqp_step_output {
  double *qd;   /* [TIPQP_NQ] command over [t_k, t_{k+1}] (fallback command on failure) */
  double *u;    /* [TIPQP_NS] tip-over indicators A_T qd - B_T */
  double *zmp;  /* [3] ZMP on the support plane, in C */
  double *F_S;  /* [6] support wrench in C (linear first) */
  double *V_C;  /* [6] trunk body twist produced by qd (linear first) */
  double *ee_p; /* [3*TIPQP_NEE] world EE positions at t_k */
  double *ee_R; /* [9*TIPQP_NEE] world EE rotations at t_k, column-major */
  int qp_iter;      /* OSQP iterations (0 if the QP was not solved) */
  int osqp_status;  /* raw OSQP status_val (0 if the QP was not solved) */
  double prim_res;  /* OSQP primal residual (unscaled) */
  double dual_res;  /* OSQP dual residual (unscaled) */
  double max_viol;  /* max over rows of violation of l <= A qd <= u, on the CasADi data */
  double margin;    /* -max_j u_j for the output command (> 0: ZMP strictly inside the CSP); 0 when unknown */
} tipqp_step_output;

/* A whole scenario for run(); per-step arrays are row-major, one row per step or time. */
typedef struct tipqp_scenario {
  size_t n_steps;          /* number of steps n */
  const double *q0;        /* [TIPQP_NQ] angles at t_0 */
  const double *qd0;       /* [TIPQP_NQ] rates before t_0; NULL = at rest */
  double base0[3];         /* x, y, yaw of C at t_0 */
  double g_C[3];           /* gravity in C (constant over the scenario) */
  const double *csp;       /* [3*TIPQP_NS] support polygon vertices in C (constant over the scenario) */
  const double *lambda;    /* [n] */
  const double *load;      /* [n*TIPQP_NLOAD] (may be NULL when TIPQP_NLOAD == 0) */
  const double *ee_ref_p;  /* [(n+1)*3*TIPQP_NEE] reference at t_0..t_n */
  const double *ee_ref_R;  /* [(n+1)*9*TIPQP_NEE] reference at t_0..t_n, column-major */
  int tpc_on;              /* for every step */
  double task_gain;        /* for every step */
  double margin_threshold; /* for every step (see tipqp_step_input) */
  const double *brake;     /* [TIPQP_NQ] for every step, or NULL (see tipqp_step_input) */
  int continue_on_fault;   /* 0: stop after the first failing step; 1: apply the fallback command and go on */
  int no_timing;           /* 1: write 0 in the step_us column (byte-identical logs across runs) */
  double task_relax_weight; /* for every step (see tipqp_step_input) */
  const double *posture;   /* [TIPQP_NQ] for every step; NULL = q0 (see tipqp_step_input) */
  double posture_weight;   /* for every step (see tipqp_step_input) */
  double limit_weight;     /* for every step (see tipqp_step_input) */
} tipqp_scenario;

/* Text of a status code; allocates nothing; never NULL ("unknown status" for bad codes). */
const char *TIPQP_API(status_str)(tipqp_status s);

/* Fills *out with this build's sizes; allocates nothing; TIPQP_ERR_NULL_ARG. */
tipqp_status TIPQP_API(dims)(tipqp_dims *out);

/* Bytes init needs (work arrays of every function + QP buffers + alignment slack); allocates nothing. */
size_t TIPQP_API(memory_size)(void);

/* Carves the planner out of mem[size] (caller-owned, any alignment), checks CasADi/OSQP patterns, resets OSQP; allocates nothing; NULL_ARG, MEM_TOO_SMALL, PATTERN_MISMATCH. */
tipqp_status TIPQP_API(init)(void *mem, size_t size, tipqp_planner **out);

/* One control step: fk, task twist, qp, OSQP update + warm-started solve, monitor; allocates nothing; every status but MEM_TOO_SMALL/PATTERN_MISMATCH; outputs always finite.
 * On any fault (status 4..11) out->qd is the fallback command (fallback.c): the applied rates qd_prev
 * (or, if those are not finite, the last command of a solved QP, else rest) moved towards zero by at
 * most brake[j] per joint, so the robot decays to rest within its acceleration limits. */
tipqp_status TIPQP_API(step)(tipqp_planner *p, const tipqp_step_input *in, tipqp_step_output *out);

/* Row k of run()'s log (t_k = k dt), in this order:
 *   t, zmp_x, zmp_y, zmp_z, u_norm (2-norm), u_1..u_ns, ee_pos_err per EE (|p_ref(t_k) - p_W(t_k)|),
 *   ee_rot_err per EE (angle of R_ref(t_k) R_W(t_k)^T), qp_status (tipqp_status), qp_iter,
 *   step_us (CLOCK_MONOTONIC around step()), qd (nq, command over [t_k, t_{k+1}]), q (nq, at t_k),
 *   base x, y, yaw (at t_k), prim_res, dual_res, margin (-max_j u_j).   log_cols = 14 + ns + 2 nee + 2 nq. */

/* Doubles per row of run()'s log; allocates nothing. */
size_t TIPQP_API(log_cols)(void);

/* Runs a scenario: step k with reference k+1, integrates q and the SE(2) base pose, writes log row k (log[log_rows*log_cols], caller-owned); stops after the first failing step (its row is written) unless continue_on_fault, then integrates the fallback command and returns the first fault's status; TIPQP_WARN_MARGIN_LOW and TIPQP_WARN_TASK_RELAXED never stop it and the first is returned (when no fault occurred) if any step raised one; allocates nothing; step's codes, NULL_ARG, MEM_TOO_SMALL (log_rows < n_steps). */
tipqp_status TIPQP_API(run)(tipqp_planner *p, const tipqp_scenario *sc, double *log, size_t log_rows,
                            size_t *rows_written);

#ifdef __cplusplus
}
#endif

#endif /* TIPQP_PLANNER_H */
