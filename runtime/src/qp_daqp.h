/* The DAQP backend (issue 16; step() reaches it through daqp_glue.c): a dense QP
 *
 *   min 1/2 x'Hx + f'x   s.t.   lo_i <= x_i <= hi_i          (i < ms, simple bounds)
 *                               lo_i <= A_(i-ms) x <= hi_i   (ms <= i < m, general rows)
 *
 * solved by DAQP's dual active-set method, warm-started from the previous solve's active set.
 * H is n x n and A is (m - ms) x n, both dense row-major, as DAQP reads them; a row whose eq[i]
 * is set is an equality (lo_i = hi_i) that stays in the active set.
 *
 * Memory: tipqp_daqp_size(n, m, ms) bytes from the caller, carved by tipqp_daqp_assign; nothing
 * is allocated afterwards. DAQP's own setup (setup_daqp) allocates, so it is not called: the
 * workspace is laid out here as DAQP's allocate_daqp_workspace/allocate_daqp_ldp would, and
 * every solve re-forms DAQP's LDP with daqp_update_ldp, which does not allocate with the
 * settings fixed here (no equality elimination, soft constraints, binaries or hierarchy).
 * DAQP's equality elimination is off: it allocates on every call, and with warm starts it
 * returned wrong (feasible, not optimal) solutions in the prototype.
 *
 * A singular H (zero on some variables; the planner avoids it at lambda = 0 by its eliminated form,
 * daqp_glue.c, but not for a tiny or a huge lambda > 0) is solved by DAQP's semi-proximal method,
 * its stopping test eta_prox = 1e-14 (qp_daqp.c); its first centre is the previous solve's x when
 * warm, else 0. Its x is refined on the active rows also after short solves (qp_daqp.c
 * refine_short_prox); lam is that of the solve, before the refinement.
 *
 * The data must be finite (step() checks the generated functions' outputs); a bound at or
 * beyond +-1e30 (DAQP_INF, OSQP_INFTY) is absent. Only this file pair sees DAQP's headers. */
#ifndef TIPQP_QP_DAQP_H
#define TIPQP_QP_DAQP_H

#include <stddef.h>

/* Outcome of one solve, one value per DAQP exit flag the backend can meet. */
typedef enum tipqp_daqp_status {
  TIPQP_DAQP_OPTIMAL = 0,        /* DAQP_EXIT_OPTIMAL: x is the solution */
  TIPQP_DAQP_INFEASIBLE = 1,     /* DAQP_EXIT_INFEASIBLE: no x meets the rows (also lo > hi) */
  TIPQP_DAQP_CYCLING = 2,        /* DAQP_EXIT_CYCLE: the active set cycled */
  TIPQP_DAQP_UNBOUNDED = 3,      /* DAQP_EXIT_UNBOUNDED */
  TIPQP_DAQP_ITER_LIMIT = 4,     /* DAQP_EXIT_ITERLIMIT: settings.iter_limit reached */
  TIPQP_DAQP_NONCONVEX = 5,      /* DAQP_EXIT_NONCONVEX: H not positive (semi)definite */
  TIPQP_DAQP_OVERDETERMINED = 6, /* DAQP_EXIT_OVERDETERMINED_INITIAL: the equalities are dependent */
  TIPQP_DAQP_INEXACT = 7,        /* DAQP_EXIT_OPTIMAL_INEXACT: a row violated by more than primal_tol */
  TIPQP_DAQP_OTHER = 8,          /* any other exit flag (soft optimum, time limit, unsupported) */
  TIPQP_DAQP_BAD_ARGUMENT = 9    /* NULL pointer or a workspace that tipqp_daqp_assign did not make */
} tipqp_daqp_status;

typedef struct tipqp_daqp_settings {
  double primal_tol; /* a row counts as violated beyond this (DAQP's normalised rows) */
  double dual_tol;   /* a multiplier counts as negative beyond this */
  int iter_limit;    /* active-set iterations per solve */
} tipqp_daqp_settings;

/* The problem's arrays inside the workspace; the caller writes them before each solve. */
typedef struct tipqp_daqp_data {
  double *H;         /* [n * n] row-major, symmetric */
  double *f;         /* [n] */
  double *A;         /* [(m - ms) * n] row-major */
  double *lo, *hi;   /* [m]: simple bounds first, then the general rows */
  unsigned char *eq; /* [m]: 1 = equality row (lo == hi), kept active */
} tipqp_daqp_data;

typedef struct tipqp_daqp_info {
  int exitflag; /* DAQP's own exit flag */
  int iter;     /* active-set iterations of this solve */
  int n_active; /* rows in the final active set (equalities included) */
  int warm;     /* 1 if the solve started from the previous active set */
} tipqp_daqp_info;

typedef struct tipqp_daqp tipqp_daqp;

/* The settings the backend uses unless told otherwise. */
void tipqp_daqp_default_settings(tipqp_daqp_settings *s);
/* Bytes of the workspace for n variables, m rows of which ms simple bounds (0 if n < 1, ms > n,
 * ms > m or the size overflows); includes the slack to align any block. */
size_t tipqp_daqp_size(int n, int m, int ms);
/* Carves the workspace from mem[size] (NULL if size is too small or the dimensions are refused);
 * the data are zero, no row is an equality, the next solve is cold. s NULL: the defaults. */
tipqp_daqp *tipqp_daqp_assign(void *mem, size_t size, int n, int m, int ms, const tipqp_daqp_settings *s);
tipqp_daqp_data tipqp_daqp_arrays(tipqp_daqp *d);
/* Gives mem[size] back after tipqp_daqp_assign (any workspace in it is dead): under AddressSanitizer
 * the guards between its arrays are unpoisoned, so the caller may reuse or clear the block. */
void tipqp_daqp_unassign(void *mem, size_t size);
/* Forget the active set: the next solve is cold. */
void tipqp_daqp_reset(tipqp_daqp *d);
/* Solves the data; warm != 0 starts from the previous solve's active set (ignored after a reset or
 * a failed solve). x[n] receives the solution (when not OPTIMAL: DAQP's last iterate, or zeros if
 * the data were refused before any iteration, e.g. lo > hi); lam[m] the
 * multipliers (NULL: not wanted; > 0 at an upper bound, < 0 at a lower one); info may be NULL. */
tipqp_daqp_status tipqp_daqp_solve(tipqp_daqp *d, int warm, double *x, double *lam, tipqp_daqp_info *info);
const char *tipqp_daqp_status_str(tipqp_daqp_status s);

#endif /* TIPQP_QP_DAQP_H */
