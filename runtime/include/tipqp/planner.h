/**
 * @file planner.h
 * @brief tipqp runtime: one QP per control step for the robot whose generated folder it is built with.
 *
 * Every exported symbol is tipqp_<robot>_<name>, spelled TIPQP_API(name) (robot.h), so libraries
 * of several robots can live in one process. The caller owns all memory: init carves every work
 * array out of one caller-given block, and nothing is allocated afterwards.
 *
 * One planner per library: OSQP's embedded workspace (the matrices, the factorisation, the warm
 * start) is a static object of the library, generated with the robot. A second planner would
 * silently share and overwrite it, so init refuses one while another is live
 * (TIPQP_ERR_ALREADY_INITIALISED) until release frees the slot. Several planners in one process
 * need one library each (a copy of the .so under another file name, or another robot).
 * init, release and step are not thread-safe against each other: call them from one thread.
 *
 * The description of this interface that Python and the tests check against is
 * codegen/tipqp/interface.py (status numbers, struct fields, TIPQP_ABI_VERSION).
 * The scenario simulator run() is a tool, declared in tipqp/tools.h.
 */
#ifndef TIPQP_PLANNER_H
#define TIPQP_PLANNER_H

#include <stddef.h>

#include "robot.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Changes whenever a public struct, enum value or signature changes (tipqp_abi.abi_version). */
#define TIPQP_ABI_VERSION 4

/* Numbers are stable (they are written to logs); new codes are appended. */
typedef enum tipqp_status {
  TIPQP_OK = 0,
  TIPQP_ERR_NULL_ARG = 1,             /* a required pointer is NULL, or the planner is not initialised */
  TIPQP_ERR_MEM_TOO_SMALL = 2,        /* memory block or log buffer smaller than required */
  TIPQP_ERR_PATTERN_MISMATCH = 3,     /* CasADi function shapes/sparsity differ from robot.h or OSQP's matrices */
  TIPQP_ERR_NONFINITE_INPUT = 4,      /* NaN or Inf in a step input */
  TIPQP_ERR_EVAL = 5,                 /* a generated function failed or returned NaN/Inf data */
  TIPQP_ERR_QP_PRIMAL_INFEASIBLE = 6, /* QP primal infeasible (OSQP or DAQP; also l > u in the QP data) */
  TIPQP_ERR_QP_DUAL_INFEASIBLE = 7,   /* QP dual infeasible (DAQP: unbounded) */
  TIPQP_ERR_QP_MAX_ITER = 8,          /* OSQP reached max_iter (also "solved inaccurate"); DAQP's iteration limit,
                                         cycling, or a row beyond its tolerance */
  TIPQP_ERR_QP_NONFINITE = 9,         /* the backend returned NaN/Inf in the solution */
  TIPQP_ERR_QP_OTHER = 10,            /* any other backend failure (update error, non-convex, ...) */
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
  TIPQP_ERR_ALREADY_INITIALISED = 14, /* init while another planner of this library is live (OSQP's workspace is
                                         static: one planner per library); release it first */
  TIPQP_WARN_TASK_SCALED = 15,        /* the QP with the task as given failed; it was solved with the task rows
                                         J qd = s xdot for the largest s in [0, 1) found (out->task_scale), the
                                         tip-over and rate rows hard: the end-effectors stay on their path and
                                         slow down along it. Valid and safe; run() lets the reference run late. */
  TIPQP_ERR_TIP_UNAVOIDABLE = 16,     /* no QP gave a command and no rate within the bounds keeps every u_j <= 0:
                                         out->qd approximately minimises max_j u_j over the bounds. A fault. */
  TIPQP_STATUS_COUNT = 17
} tipqp_status;

typedef struct tipqp_planner tipqp_planner; /* opaque; lives inside the caller's memory block */

/* The QP solver of every solve of a step. init selects TIPQP_QP_BACKEND_DEFAULT (robot.h, from
 * planner.toml [solver] backend); set_backend switches a live planner. */
typedef enum tipqp_backend {
  TIPQP_BACKEND_OSQP = 0, /* OSQP's embedded workspace generated with the robot (static in the library) */
  TIPQP_BACKEND_DAQP = 1, /* DAQP's dual active set, warm-started from the last step's active set */
  TIPQP_BACKEND_COUNT = 2
} tipqp_backend;

/* Sizes of this build (robot.h), for bindings that cannot read the macros. */
typedef struct tipqp_dims {
  int nq;                    /* TIPQP_NQ joints */
  int nwheel;                /* TIPQP_NWHEEL wheel joints (the first ones) */
  int ns;                    /* TIPQP_NS CSP edges = tip-over indicators */
  int nee;                   /* TIPQP_NEE end-effectors */
  int ntask;                 /* TIPQP_NTASK task rows */
  int nload;                 /* TIPQP_NLOAD load parameters */
  int qp_n;                  /* TIPQP_QP_N QP variables: x = [qd (nq); s (ns)], s the tip-over indicators */
  int qp_m;                  /* TIPQP_QP_M QP constraint rows */
  int p_nnz;                 /* TIPQP_P_NNZ nonzeros of P */
  int a_nnz;                 /* TIPQP_A_NNZ nonzeros of A */
  int log_cols;              /* doubles per row of run()'s log (tools.h) */
  double dt;                 /* TIPQP_DT control period (s) */
  const char *robot;         /* TIPQP_ROBOT_NAME */
  const char *manifest_hash; /* TIPQP_MANIFEST_HASH: input hash of the generated code built in */
} tipqp_dims;

/* What a binding needs to check that its copies of the structs below match this library.
 * The layout only ever grows at its end, so abi() can fill a shorter (older) copy safely. */
typedef struct tipqp_abi {
  int abi_version;           /* TIPQP_ABI_VERSION */
  int status_count;          /* TIPQP_STATUS_COUNT */
  size_t sizeof_abi;         /* sizeof(tipqp_abi) */
  size_t sizeof_dims;        /* sizeof(tipqp_dims) */
  size_t sizeof_step_input;  /* sizeof(tipqp_step_input) */
  size_t sizeof_step_output; /* sizeof(tipqp_step_output) */
  size_t sizeof_scenario;    /* sizeof(tipqp_scenario) (tools.h) */
} tipqp_abi;

/* One control step at t_k. Arrays are caller-owned; sizes in brackets. */
typedef struct tipqp_step_input {
  const double *q;          /* [TIPQP_NQ] joint angles at t_k */
  const double *qd_prev;    /* [TIPQP_NQ] rates applied over [t_{k-1}, t_k] */
  const double *base_pose;  /* [3] x, y, yaw of frame C in the world (odometry) */
  const double *g_C;        /* [3] gravity expressed in C */
  const double *load;       /* [TIPQP_NLOAD] load parameters (may be NULL when TIPQP_NLOAD == 0) */
  const double *csp;        /* [3*TIPQP_NS] support polygon vertices in C, counter-clockwise from the normal */
  const double *ee_ref_p;   /* [3*TIPQP_NEE] world EE positions wanted at t_{k+1} */
  const double *ee_ref_R;   /* [9*TIPQP_NEE] world EE rotations wanted at t_{k+1}, column-major */
  double lambda;            /* cost weight passed to the generated qp function */
  int tpc_on;               /* 1: tip-over constraint rows active, 0: off */
  double task_gain;         /* in (0, 1]; 1 = deadbeat: reach the reference in one step */
  double margin_threshold;  /* >= 0 (N m s); with tpc_on, margin < threshold -> TIPQP_WARN_MARGIN_LOW; 0 = off */
  const double *brake;      /* [TIPQP_NQ] >= 0, largest rate change per step (rad/s) the fallback may apply,
                               normally gamma * qdd_max * dt; NULL: the fallback stops every joint at once */
  double task_relax_weight; /* >= 0; > 0: a primal-infeasible QP is solved again with the task rows replaced by
                               the penalty weight * |J qd - task|^2 -> TIPQP_WARN_TASK_RELAXED; 0 = off */
  const double *posture; /* [TIPQP_NQ] nominal joint angles of the posture term; may be NULL when posture_weight == 0 */
  double posture_weight; /* >= 0; cost + weight * sum_j ((q_j + dt qd_j - posture_j) / h_j)^2 over joints with a
                            finite range (h_j half the scaled range); keeps lambda from walking the arms onto their
                            limits (docs/model.md M13); 0 = the paper's cost */
  double limit_weight;   /* >= 0; cost + weight * sum_j W_j w_j qd_j^2, w_j = min(|dH/dq_j|, 1e3) for a joint whose
                            qd_prev points towards its nearer limit (weighted least norm, docs/model.md M14); 0 = off */
} tipqp_step_input;

/* Results of one step; every array must be caller-provided (sizes in brackets). */
typedef struct tipqp_step_output {
  double *qd;        /* [TIPQP_NQ] command over [t_k, t_{k+1}] (fallback command on failure) */
  double *u;         /* [TIPQP_NS] tip-over indicators A_T qd - B_T */
  double *zmp;       /* [3] ZMP on the support plane, in C */
  double *F_S;       /* [6] support wrench in C (linear first) */
  double *V_C;       /* [6] trunk body twist produced by qd (linear first) */
  double *ee_p;      /* [3*TIPQP_NEE] world EE positions at t_k */
  double *ee_R;      /* [9*TIPQP_NEE] world EE rotations at t_k, column-major */
  int qp_iter;       /* the backend's iterations, summed over the step's solves (0 if no QP was solved) */
  int osqp_status;   /* the backend's raw status: OSQP's status_val or DAQP's exit flag (0 if no QP was solved) */
  double prim_res;   /* OSQP's primal residual (unscaled); DAQP: the max row violation of its solution */
  double dual_res;   /* OSQP's dual residual (unscaled); DAQP: 0 */
  double max_viol;   /* max over rows of violation of l <= A x <= u (x = [qd; s]), on the CasADi data */
  double margin;     /* -max_j u_j for the output command (> 0: ZMP strictly inside the CSP); 0 when unknown */
  double task_scale; /* s with J qd = s xdot met: 1 (task met), in [0, 1) (TIPQP_WARN_TASK_SCALED), 0 when no
                        command held the task rows (relaxed, fallback) */
} tipqp_step_output;

/**
 * @brief Text of a status code. Allocates nothing.
 * @param s any value (also one outside the enum)
 * @return a static string, never NULL ("unknown status" for a code outside the enum)
 */
const char *TIPQP_API(status_str)(tipqp_status s);

/**
 * @brief Version of this library: "tipqp <version> abi <TIPQP_ABI_VERSION> robot <name> generated <hash>".
 * Allocates nothing.
 * @return a static string, never NULL
 */
const char *TIPQP_API(version)(void);

/**
 * @brief Fills the first @p size bytes of a tipqp_abi with this library's ABI version and struct
 * sizes. Allocates nothing. A binding compares them with its own before passing any struct.
 * @param out  where to write (caller-owned)
 * @param size sizeof the caller's tipqp_abi; a smaller (older) struct gets its leading fields only
 * @return TIPQP_OK; TIPQP_ERR_NULL_ARG if @p out is NULL;
 *         TIPQP_ERR_MEM_TOO_SMALL if @p size cannot hold abi_version
 */
tipqp_status TIPQP_API(abi)(tipqp_abi *out, size_t size);

/**
 * @brief Fills @p out with this build's sizes (robot.h). Allocates nothing.
 * @param out where to write (caller-owned)
 * @return TIPQP_OK; TIPQP_ERR_NULL_ARG if @p out is NULL
 */
tipqp_status TIPQP_API(dims)(tipqp_dims *out);

/**
 * @brief Bytes init needs: the planner, the work arrays of every generated function, the QP
 * buffers and the slack to align any pointer. Allocates nothing.
 * @return the size in bytes (the same for every call)
 */
size_t TIPQP_API(memory_size)(void);

/**
 * @brief Carves the planner out of mem[size], checks the generated functions' shapes and
 * sparsity against robot.h and OSQP's matrices, resets OSQP (cold start, generated rho), sets up
 * DAQP's workspace in the block, selects the backend TIPQP_QP_BACKEND_DEFAULT (robot.h) and
 * takes the library's one planner slot. Allocates nothing.
 *
 * init on the block of the live planner re-initialises it (a reset); another block is refused
 * until release.
 * @param mem  caller-owned block, any alignment, at least memory_size() bytes; it must stay
 *             valid until release
 * @param size bytes of @p mem
 * @param out  receives the planner (inside @p mem); set to NULL on any error
 * @return TIPQP_OK;
 *         TIPQP_ERR_NULL_ARG if @p mem or @p out is NULL;
 *         TIPQP_ERR_MEM_TOO_SMALL if @p size < memory_size() after aligning @p mem;
 *         TIPQP_ERR_PATTERN_MISMATCH if the generated code does not fit robot.h or OSQP's workspace;
 *         TIPQP_ERR_ALREADY_INITIALISED if another block holds the live planner
 */
tipqp_status TIPQP_API(init)(void *mem, size_t size, tipqp_planner **out);

/**
 * @brief Ends planner @p p and frees the library's planner slot, so that init may take another
 * block; the caller may then free @p p's memory. Allocates and frees nothing.
 * @param p the live planner
 * @return TIPQP_OK; TIPQP_ERR_NULL_ARG if @p p is NULL or not the live planner (never
 *         initialised, or already released)
 */
tipqp_status TIPQP_API(release)(tipqp_planner *p);

/**
 * @brief Switches the live planner's QP solver; the next step starts cold. Allocates nothing
 * (DAQP's workspace is in the planner's block, OSQP's static in the library).
 * @param p the live planner
 * @param b TIPQP_BACKEND_OSQP or TIPQP_BACKEND_DAQP
 * @return TIPQP_OK; TIPQP_ERR_NULL_ARG if @p p is not the live planner; TIPQP_ERR_INPUT_RANGE if
 *         @p b is not a backend (the planner keeps its backend)
 */
tipqp_status TIPQP_API(set_backend)(tipqp_planner *p, tipqp_backend b);

/**
 * @brief The live planner's QP solver. Allocates nothing.
 * @return its backend; TIPQP_BACKEND_OSQP for NULL or a planner that is not live
 */
tipqp_backend TIPQP_API(backend)(const tipqp_planner *p);

/**
 * @brief One control step: fk, task twist, qp, the backend's update + warm-started solve, monitor.
 * Allocates nothing; every output is finite whatever the status.
 *
 * When the QP fails (the backend's status, 6..10) the step tries, in this order, each re-solve cold-started
 * on the same backend
 * and bounded in number (docs/model.md "When the task and the TPC cannot both hold"):
 *  1. task scaling: J qd = s xdot with the largest s in [0, 1) a fixed bisection finds, everything
 *     else unchanged -> TIPQP_WARN_TASK_SCALED;
 *  2. with task_relax_weight > 0 and a primal-infeasible QP, the task as a penalty -> TIPQP_WARN_TASK_RELAXED;
 *  3. the safe command: min |qd - b|^2 over the tip-over and rate rows, no task, b the braking
 *     command below; the step then returns the QP's failure status (6..10) with that command;
 *  4. where no rate within the bounds keeps u <= 0, the command minimising max_j u_j (a bisection)
 *     -> TIPQP_ERR_TIP_UNAVOIDABLE.
 * On any other fault, or when even 3 cannot be solved, out->qd is the braking command b (fallback.c):
 * the applied rates qd_prev (or, if those are not finite, the last command of a solved QP, else
 * rest) moved towards zero by at most brake[j] per joint, so the robot decays to rest within its
 * acceleration limits. The monitor outputs (u, zmp, F_S, V_C, margin) describe whichever command is output.
 * @param p   the live planner (init)
 * @param in  inputs at t_k (arrays caller-owned, only read)
 * @param out caller-provided output arrays, all non-NULL; overwritten
 * @return TIPQP_OK, TIPQP_WARN_MARGIN_LOW, TIPQP_WARN_TASK_RELAXED, TIPQP_WARN_TASK_SCALED: out->qd comes
 *         from a solved QP;
 *         TIPQP_ERR_NULL_ARG: @p p not the live planner, @p in or @p out or a required array NULL;
 *         TIPQP_ERR_NONFINITE_INPUT, TIPQP_ERR_INPUT_RANGE: an input refused (no generated function ran);
 *         TIPQP_ERR_EVAL: a generated function failed or gave NaN/Inf data;
 *         TIPQP_ERR_QP_PRIMAL_INFEASIBLE, TIPQP_ERR_QP_DUAL_INFEASIBLE, TIPQP_ERR_QP_MAX_ITER,
 *         TIPQP_ERR_QP_NONFINITE, TIPQP_ERR_QP_OTHER: the backend gave no usable solution for the task (the next
 *         step cold-starts); out->qd is the safe command (3) or, failing that, the braking one;
 *         TIPQP_ERR_TIP_UNAVOIDABLE: (4). Never MEM_TOO_SMALL, PATTERN_MISMATCH or ALREADY_INITIALISED.
 */
tipqp_status TIPQP_API(step)(tipqp_planner *p, const tipqp_step_input *in, tipqp_step_output *out);

#ifdef __cplusplus
}
#endif

#endif /* TIPQP_PLANNER_H */
