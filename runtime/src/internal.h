/* Private types of the tipqp runtime: the planner layout and the helpers shared by its files.
 * Internal functions are TIPQP_API(priv_*) so that a static link cannot clash either; the shared
 * library exports only the public API (version script in CMakeLists.txt). */
#ifndef TIPQP_INTERNAL_H
#define TIPQP_INTERNAL_H

#include <stddef.h>

#include "functions.h"
#include "robot.h"
#include "tipqp/planner.h"
#include "tipqp/tools.h"
#include "qp_daqp.h"

#ifndef TIPQP_QP_BACKEND_DEFAULT
#error "robot.h lacks TIPQP_QP_BACKEND_DEFAULT (planner.toml [solver] backend): regenerate with `tipqp generate`"
#endif

/* Work arrays of one generated CasADi function, carved from the planner's block. */
typedef struct tipqp_fn_ws {
  const tipqp_casadi_fn *fn;
  const casadi_real **arg;
  casadi_real **res;
  casadi_int *iw;
  casadi_real *w;
} tipqp_fn_ws;

/* Sizes (in elements) of every array of the planner, from the functions' work() calls. */
typedef struct tipqp_layout {
  casadi_int sz_arg[3], sz_res[3], sz_iw[3], sz_w[3]; /* qp, monitor, fk */
  size_t bytes;                                       /* total, without the alignment slack */
} tipqp_layout;

/* The QP with s = A_T qd - B_T substituted (qp_eliminate.c): n = NQ, rows [task; A_T qd within
 * B_T + the s bounds (the TPC); rates], TIPQP_EL_M of them. OSQP always solves it (osqp_glue.c),
 * DAQP when P's s block is 0 (daqp_glue.c). P_el holds at most the upper triangle of NQ x NQ,
 * A_el A's entries in those rows. */
#define TIPQP_EL_M (TIPQP_NTASK + TIPQP_NS + TIPQP_NQ)
#define TIPQP_EL_P_MAX (TIPQP_NQ * (TIPQP_NQ + 1) / 2)
#define TIPQP_OSQP_M TIPQP_EL_M /* OSQP's rows (its generated workspace's m) */
typedef struct tipqp_qp_el {
  double *W;         /* [NQ*NQ] P_el dense (upper triangle, row-major) */
  double *Px, *Ax;   /* [EL_P_MAX], [A_NNZ]: OSQP's CSC values of P_el (gathered from W) and A_el */
  double *q, *l, *u; /* [NQ], [EL_M], [EL_M]: q_el and A_el's bounds in its row order */
  double *AT;        /* [NS*NQ] the coupling rows' qd part A_T, dense row-major */
  double *BT, *D;    /* [NS] the coupling rows' l = u, P's s diagonal */
} tipqp_qp_el;

#define TIPQP_MAGIC 0x74697071u /* "tipq": marks an initialised planner */

/* Argument positions of the generated functions (manifest.json "functions"; the names and order
 * of codegen/tipqp/interface.py FUNCTION_PORTS, checked by tests/test_interface.py). Arrays are
 * filled by these names so that two same-sized inputs cannot be swapped unseen. */
enum {
  TIPQP_QP_IN_Q,
  TIPQP_QP_IN_QD_PREV,
  TIPQP_QP_IN_G_C,
  TIPQP_QP_IN_LOAD,
  TIPQP_QP_IN_TASK_VEL,
  TIPQP_QP_IN_LAMBDA,
  TIPQP_QP_IN_TPC_ON,
  TIPQP_QP_IN_CSP,
  TIPQP_QP_IN_POSTURE,
  TIPQP_QP_IN_POSTURE_WEIGHT,
  TIPQP_QP_IN_LIMIT_WEIGHT,
  TIPQP_QP_N_IN
};
enum { TIPQP_QP_OUT_P, TIPQP_QP_OUT_QLIN, TIPQP_QP_OUT_A, TIPQP_QP_OUT_L, TIPQP_QP_OUT_U, TIPQP_QP_N_OUT };
enum {
  TIPQP_MONITOR_IN_Q,
  TIPQP_MONITOR_IN_QD_PREV,
  TIPQP_MONITOR_IN_QD,
  TIPQP_MONITOR_IN_G_C,
  TIPQP_MONITOR_IN_LOAD,
  TIPQP_MONITOR_IN_CSP,
  TIPQP_MONITOR_N_IN
};
enum { TIPQP_MONITOR_OUT_U, TIPQP_MONITOR_OUT_F_S, TIPQP_MONITOR_OUT_ZMP, TIPQP_MONITOR_OUT_V_C, TIPQP_MONITOR_N_OUT };
enum { TIPQP_FK_IN_Q, TIPQP_FK_N_IN };
enum { TIPQP_FK_OUT_EE_P, TIPQP_FK_OUT_EE_R, TIPQP_FK_N_OUT };

/* Doubles per log row of run() (tools.h lists the columns). */
#define TIPQP_LOG_COLS (16 + TIPQP_NS + 2 * TIPQP_NEE + 2 * TIPQP_NQ)

struct tipqp_planner {
  unsigned magic;
  tipqp_fn_ws qp, monitor, fk;
  /* qp outputs (CasADi pattern): l <= A x <= u is stored as qp_lo/qp_hi, never "u", which the
   * public API uses for the tip-over indicators */
  double *Px, *qlin, *Ax, *qp_lo, *qp_hi;
  double *task_vel;  /* [TIPQP_NTASK] desired task twist in C */
  double *x;         /* [TIPQP_QP_N] the backend's solution copy */
  double *Ax_qd;     /* [TIPQP_QP_M] A x, for the row-violation check */
  double *ee_p_C;    /* [3*NEE] fk outputs in C */
  double *ee_R_C;    /* [9*NEE] */
  double *last_safe; /* [NQ] last command that came from a solved QP (for the fallback) */
  double *Jd;        /* [NTASK*NQ] task rows of A on the qd columns, dense row-major (the relaxed re-solve) */
  double *xbest;     /* [QP_N] best accepted solution of a bisection (task_scale.c, fallback.c) */
  double *cmd;       /* [QP_N] [braking command clipped into the rate box; its s] (fallback.c) */
  double *tpc_hi;    /* [NS] the step's tightened s-bound upper bounds, the TPC (least tip shifts them) */
  double row_tol;    /* a re-solve's x is accepted when it meets every row within this (step.c tighten_rows) */
  tipqp_qp_el el;    /* the QP with s eliminated, rebuilt by an update of OSQP or of DAQP's eliminated form */
  int have_last_safe;
  tipqp_backend backend; /* the QP solver of every solve (qp_backend.c) */
  tipqp_daqp *daqp;      /* DAQP's workspace of the diagonal form, inside the planner's block (daqp_glue.c) */
  void *daqp_mem;        /* the block part it is carved from, daqp_bytes long */
  size_t daqp_bytes;
  tipqp_daqp *daqp_el; /* DAQP's workspace of the eliminated form (P's s block 0), in the block too */
  void *daqp_el_mem;
  size_t daqp_el_bytes;
  int daqp_form; /* the form of DAQP's last full update: TIPQP_DAQP_FORM_* (daqp_glue.c) */
};

/* The QP's variables x = [qd (NQ); s (NS)], s = A_T qd - B_T the tip-over indicators u (eq. 40);
 * the command is qd. Rows (quantities.py qp_data): task [0, NTASK) on qd; coupling
 * A_T qd - s = B_T [NTASK, NTASK+NS), equalities; rate bounds on qd [NTASK+NS, +NQ); s bounds
 * [.., QP_M), s <= 0 when the TPC is on: the TPC. From TIPQP_ROW_RATE on A is the identity of all
 * QP_N variables (DAQP's simple bounds). */
#define TIPQP_ROW_COUPLE TIPQP_NTASK
#define TIPQP_ROW_RATE (TIPQP_NTASK + TIPQP_NS)
#define TIPQP_ROW_SBOUND (TIPQP_ROW_RATE + TIPQP_NQ)
#define TIPQP_COL_S TIPQP_NQ /* first s column */

/* Re-solves in one step's bisections: each halves the interval (1/128 of the task speed, 1/256 of
 * the least-tip interval), so a failing step costs a bounded number of solves. */
#define TIPQP_SCALE_PROBES 7
#define TIPQP_TIP_PROBES 8
#define TIPQP_SCALE_MAX 2.0 /* largest task scale tried (task_scale.c) */

/* memory.c */
void TIPQP_API(priv_layout)(tipqp_layout *L);
int TIPQP_API(priv_is_live)(const tipqp_planner *p); /* p is the planner holding the library's slot */

/* casadi_sparsity.c: CasADi's compressed sparsity ([nrow, ncol, colind.., row..] or [nrow, ncol, 1] = dense) */
int TIPQP_API(priv_sp_is_dense_vec)(const casadi_int *sp, casadi_int n);
casadi_int TIPQP_API(priv_sp_nnz)(const casadi_int *sp);
void TIPQP_API(priv_sp_entry)(const casadi_int *sp, casadi_int k, casadi_int *row, casadi_int *col);
casadi_int TIPQP_API(priv_sp_col_begin)(const casadi_int *sp, casadi_int c);  /* first entry of column c */
casadi_int TIPQP_API(priv_sp_row)(const casadi_int *sp, casadi_int k);        /* row of entry k */
int TIPQP_API(priv_sp_has)(const casadi_int *sp, casadi_int r, casadi_int c); /* 1 if (r, c) is stored */
#define SP_COL(sp, c) TIPQP_API(priv_sp_col_begin)(sp, c)
#define SP_ROW(sp, k) TIPQP_API(priv_sp_row)(sp, k)
void TIPQP_API(priv_sp_mv)(const casadi_int *sp, const double *val, const double *v, double *y);

/* One solve's outcome, whichever backend ran it. */
typedef struct tipqp_qp_result {
  int solve_flag; /* OSQP: osqp_solve's return value; DAQP: 0 */
  int status_val; /* the backend's raw status: OSQP's status_val, DAQP's exit flag */
  int mapped;     /* DAQP: its tipqp_daqp_status; OSQP: unused */
  int iter;
  double prim_res, dual_res; /* OSQP's residuals; DAQP: the max row violation of x, and 0 */
} tipqp_qp_result;

/* qp_backend.c: every solve of the step goes through these, to the planner's backend. Both read
 * the QP data from p (Px, Ax, qlin, qp_lo, qp_hi) and write the solution to p->x. */
int TIPQP_API(priv_qp_pattern_ok)(const casadi_int *spP, const casadi_int *spA);
double TIPQP_API(priv_qp_infty)(void); /* +-this bound means "absent" for both backends */
/* The tolerance tol_abs + tol_rel S the safety rows are tightened by (step.c tighten_rows). */
void TIPQP_API(priv_qp_tolerance)(const tipqp_planner *p, double *tol_abs, double *tol_rel);
int TIPQP_API(priv_qp_update)(tipqp_planner *p);        /* all of P, A, q, l, u; 0 or an error */
int TIPQP_API(priv_qp_update_bounds)(tipqp_planner *p); /* only l and u changed since the last update */
void TIPQP_API(priv_qp_reset)(tipqp_planner *p);        /* the next solve starts cold */
void TIPQP_API(priv_qp_solve)(tipqp_planner *p, tipqp_qp_result *r);
tipqp_status TIPQP_API(priv_qp_status_map)(const tipqp_planner *p, const tipqp_qp_result *r);

/* osqp_glue.c: the only file that sees OSQP's headers */
int TIPQP_API(priv_osqp_pattern_ok)(const casadi_int *spP, const casadi_int *spA);
void TIPQP_API(priv_osqp_reset)(void);
double TIPQP_API(priv_osqp_infty)(void);
void TIPQP_API(priv_osqp_eps)(double *eps_abs, double *eps_rel); /* the solver's stopping tolerances */
int TIPQP_API(priv_osqp_update)(tipqp_planner *p);
int TIPQP_API(priv_osqp_update_bounds)(tipqp_planner *p);              /* no refactorisation */
void TIPQP_API(priv_osqp_solve)(tipqp_planner *p, tipqp_qp_result *r); /* p->x = [qd; A_T qd - B_T] */
tipqp_status TIPQP_API(priv_osqp_status_map)(const tipqp_qp_result *r);

/* qp_eliminate.c: the diagonal form with s substituted, into p->el (OSQP's QP; DAQP's when P's s
 * block is 0) */
int TIPQP_API(priv_el_substitute)(tipqp_planner *p); /* A_T, B_T, D, P_el (W), q_el, A_el, bounds; 0: overflow */
void TIPQP_API(priv_el_bounds)(tipqp_planner *p);    /* l_el, u_el only (B_T of the last substitution) */
void TIPQP_API(priv_el_restore_x)(tipqp_planner *p, const double *qd); /* p->x = [qd; A_T qd - B_T] */
int TIPQP_API(priv_el_s_cost_zero)(const tipqp_planner *p);            /* every entry of P's s block is 0 */

/* daqp_glue.c: the QP data in DAQP's dense form (qp_daqp.h), rows [simple bounds; task; coupling],
 * or with s eliminated, [rate bounds; task; TPC] (TIPQP_DAQP_FORM_EL) */
enum { TIPQP_DAQP_FORM_NONE, TIPQP_DAQP_FORM_DIAG, TIPQP_DAQP_FORM_EL };
int TIPQP_API(priv_daqp_pattern_ok)(const casadi_int *spA); /* A from TIPQP_ROW_RATE on: the identity pattern */
size_t TIPQP_API(priv_daqp_bytes)(int form);                /* the workspace of TIPQP_DAQP_FORM_DIAG or _EL */
int TIPQP_API(priv_daqp_assign)(tipqp_planner *p);          /* 0 if the block or the dimensions are refused */
void TIPQP_API(priv_daqp_unassign)(tipqp_planner *p);
void TIPQP_API(priv_daqp_tolerance)(double *tol_abs, double *tol_rel);
int TIPQP_API(priv_daqp_update)(tipqp_planner *p);
int TIPQP_API(priv_daqp_update_bounds)(tipqp_planner *p);
void TIPQP_API(priv_daqp_reset)(tipqp_planner *p);
void TIPQP_API(priv_daqp_solve)(tipqp_planner *p, tipqp_qp_result *r);
tipqp_status TIPQP_API(priv_daqp_status_map)(const tipqp_qp_result *r);

/* geometry.c */
void TIPQP_API(priv_rz)(double yaw, double Rz[9]);
void TIPQP_API(priv_matmul3)(const double A[9], const double B[9], double C[9]);
void TIPQP_API(priv_matvec3)(const double A[9], const double x[3], double y[3]);
void TIPQP_API(priv_matTvec3)(const double A[9], const double x[3], double y[3]);
void TIPQP_API(priv_mul_ABt3)(const double A[9], const double B[9], double C[9]);
void TIPQP_API(priv_log_so3)(const double R[9], double w[3]);
double TIPQP_API(priv_rot_angle)(const double R[9]);
void TIPQP_API(priv_se2_step)(const double pose[3], double vx, double vy, double wz, double dt, double out[3]);

/* task_scale.c: a cold-started re-solve of the planner's QP data (all of P, A, q, l, u with full,
 * else l and u only), accepted when its x meets every row within row_tol, whatever the backend's status
 * (a max_iter iterate that meets them is a command; an "infeasible" verdict leaves x NaN) */
enum { TIPQP_PROBE_REJECTED, TIPQP_PROBE_ACCEPTED, TIPQP_PROBE_STALLED /* rejected at the iteration limit */ };
int TIPQP_API(priv_probe)(tipqp_planner *p, tipqp_step_output *out, int full);
/* 1: p->x meets the task rows scaled by *s (the s nearest to 1 found), the rest as generated */
int TIPQP_API(priv_scale_task)(tipqp_planner *p, tipqp_step_output *out, double *s);

/* fallback.c: the commands when no QP with the task gives one */
enum { TIPQP_CMD_NONE, TIPQP_CMD_SAFE, TIPQP_CMD_LEAST_TIP };
int TIPQP_API(priv_safe_command)(tipqp_planner *p, const tipqp_step_input *in, tipqp_step_output *out);
void TIPQP_API(priv_fallback)(const tipqp_planner *p, const tipqp_step_input *in, double qd[TIPQP_NQ]);

/* util: finite checks */
int TIPQP_API(priv_all_finite)(const double *v, size_t n);

#endif /* TIPQP_INTERNAL_H */
