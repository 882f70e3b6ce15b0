/* The DAQP backend (qp_daqp.h): the workspace carved from the caller's block, each solve
 * re-forming DAQP's LDP from the data and starting from the previous active set.
 * The only runtime file that includes DAQP's headers (the build's TIPQP_DAQP_DIR/include). */
#include "qp_daqp.h"

#include <limits.h>
#include <stdint.h>
#include <string.h>

#include "api.h"
#include "auxiliary.h"
#include "utils.h"

#define TIPQP_DAQP_MAGIC 0x64617170u /* "daqp": marks a workspace made by tipqp_daqp_assign */
/* DAQP's stopping test of its (semi-)proximal outer loop, taken when H is singular: it stops once
 * no entry of x moves more than eta / eps between outer iterations. At lambda = 0 the planner now
 * gives DAQP the eliminated form (daqp_glue.c, H positive definite), so the path is left for the
 * diagonal form with 2 lambda negligible beside P's qd diagonal (DAQP's zero_tol 1e-11 relative:
 * binding_static_tpc at lambda = 1e-14, 73 of its first 100 steps' solves took it, 3 s variables
 * regularised) or the qd diagonal negligible beside 2 lambda (lambda = 1e12). There DAQP's default
 * (automatic, 1e-6 at most) stopped up to 2.4e-6 rad/s from the optimum (binding_static_tpc in the
 * diagonal form at lambda = 0); 1e-14 stopped within 1.9e-11 (the pip wheel, the same sources).
 * interface.DAQP_ETA_PROX holds the same number. */
#define TIPQP_DAQP_ETA_PROX 1e-14
#define ALIGN ((size_t)16)

/* Under AddressSanitizer every carved array is followed by poisoned bytes, so that an access of
 * DAQP's past an array laid out too small here is caught (tests/test_daqp_backend.py). */
#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/asan_interface.h>
#define GUARD ((size_t)64)
#define POISON(p, n) ASAN_POISON_MEMORY_REGION((p), (n))
#define UNPOISON(p, n) ASAN_UNPOISON_MEMORY_REGION((p), (n))
#else
#define GUARD ((size_t)0)
#define POISON(p, n) ((void)(p), (void)(n))
#define UNPOISON(p, n) ((void)(p), (void)(n))
#endif

struct tipqp_daqp {
  unsigned magic;
  int n, m, ms;
  int have_ws; /* the last solve ended optimal: its active set is in work.sense */
  DAQPWorkspace work;
  DAQPSettings settings;
  DAQPProblem qp;
  tipqp_daqp_data data;
};

/* Element counts of the workspace's arrays, in the order they are carved. */
enum {
  ND_H,
  ND_F,
  ND_A,
  ND_LO,
  ND_HI,
  ND_LAM,
  ND_LAM_STAR,
  ND_D,
  ND_XLDL,
  ND_ZLDL,
  ND_L,
  ND_U,
  ND_XOLD,
  ND_SCALING,
  ND_M,
  ND_MU,
  ND_DUPPER,
  ND_DLOWER,
  ND_RINV,
  ND_V,
  N_DOUBLE_ARRAYS
};
enum { NI_WS, NI_PROX_MASK, NI_SENSE, N_INT_ARRAYS };

static size_t round_up(size_t b) {
  return (b + ALIGN - 1) / ALIGN * ALIGN;
}

/* Bytes one carved array of b bytes takes. */
static size_t slot(size_t b) {
  return round_up(b) + GUARD;
}

/* DAQP indexes with int: every product it forms must fit one. */
static int dims_ok(int n, int m, int ms) {
  if (n < 1 || ms < 0 || ms > n || m < ms) return 0;
  if (n > 4096 || m > 65536) return 0;
  return (long long)n * (m - ms) < INT_MAX && (long long)(n + 1) * (n + 2) / 2 < INT_MAX;
}

/* The sizes of allocate_daqp_workspace (no soft constraints: n + 1 working-set slots) and of
 * allocate_daqp_ldp (Rinv and v always: H and f are always given), plus the problem's data.
 * The semi-proximal path of a singular H (daqp_prox.c, utils.c daqp_update_R) needs nothing more:
 * prox_mask (n), xold (n, swapped with x by pointer), v, xldl and zldl as scratch, and RinvD, the
 * factor of a diagonal H, which DAQP keeps in Rinv's array (n <= n(n+1)/2). It allocates only for
 * hierarchies, branch and bound, presolve and equality elimination, all off here. */
static void counts(int n, int m, int ms, size_t nd[N_DOUBLE_ARRAYS], size_t ni[N_INT_ARRAYS]) {
  size_t un = (size_t)n, um = (size_t)m, ug = (size_t)(m - ms);
  nd[ND_H] = un * un;
  nd[ND_F] = un;
  nd[ND_A] = ug * un;
  nd[ND_LO] = um;
  nd[ND_HI] = um;
  nd[ND_LAM] = un + 1;
  nd[ND_LAM_STAR] = un + 1;
  nd[ND_D] = un + 1;
  nd[ND_XLDL] = un + 1;
  nd[ND_ZLDL] = un + 1;
  nd[ND_L] = (un + 1) * (un + 2) / 2;
  nd[ND_U] = un;
  nd[ND_XOLD] = un;
  nd[ND_SCALING] = um;
  nd[ND_M] = un * ug;
  nd[ND_MU] = ug;
  nd[ND_DUPPER] = um;
  nd[ND_DLOWER] = um;
  nd[ND_RINV] = (un + 1) * un / 2;
  nd[ND_V] = un;
  ni[NI_WS] = un + 1;
  ni[NI_PROX_MASK] = un;
  ni[NI_SENSE] = um;
}

/* primal_tol: DAQP's 1e-6 left a joint bound of binding_static_tpc violated by 3.5e-10 (the
 * size of OSQP's tightening margin); from 1e-12 down only rounding is left, at the same
 * iteration counts. */
void tipqp_daqp_default_settings(tipqp_daqp_settings *s) {
  s->primal_tol = 1e-12;
  s->dual_tol = DAQP_DEFAULT_DUAL_TOL;
  s->iter_limit = 1000;
}

size_t tipqp_daqp_size(int n, int m, int ms) {
  size_t nd[N_DOUBLE_ARRAYS], ni[N_INT_ARRAYS], bytes = slot(sizeof(struct tipqp_daqp)) + ALIGN;
  int k;
  if (!dims_ok(n, m, ms)) return 0;
  counts(n, m, ms, nd, ni);
  for (k = 0; k < N_DOUBLE_ARRAYS; k++) bytes += slot(nd[k] * sizeof(double));
  for (k = 0; k < N_INT_ARRAYS; k++) bytes += slot(ni[k] * sizeof(int));
  return bytes + slot((size_t)m);
}

static void *carve(unsigned char **at, size_t bytes) {
  unsigned char *p = *at;
  size_t used = (bytes + 7) / 8 * 8; /* ASan poisons whole 8-byte granules */
  memset(p, 0, bytes);
  POISON(p + used, slot(bytes) - used);
  *at += slot(bytes);
  return p;
}

tipqp_daqp *tipqp_daqp_assign(void *mem, size_t size, int n, int m, int ms, const tipqp_daqp_settings *s) {
  size_t need = tipqp_daqp_size(n, m, ms), nd[N_DOUBLE_ARRAYS], ni[N_INT_ARRAYS];
  double *dv[N_DOUBLE_ARRAYS];
  int *iv[N_INT_ARRAYS];
  unsigned char *at;
  tipqp_daqp *d;
  tipqp_daqp_settings def;
  DAQPWorkspace *w;
  int k;
  if (mem == NULL || need == 0 || size < need) return NULL;
  if (s == NULL) {
    tipqp_daqp_default_settings(&def);
    s = &def;
  }
  if (!(s->primal_tol > 0.0) || !(s->dual_tol > 0.0) || s->iter_limit < 1) return NULL;
  UNPOISON(mem, size); /* a block assigned before is carved anew */
  at = (unsigned char *)(((uintptr_t)mem + ALIGN - 1) / ALIGN * ALIGN);
  d = (tipqp_daqp *)carve(&at, sizeof(*d));
  counts(n, m, ms, nd, ni);
  for (k = 0; k < N_DOUBLE_ARRAYS; k++) dv[k] = (double *)carve(&at, nd[k] * sizeof(double));
  for (k = 0; k < N_INT_ARRAYS; k++) iv[k] = (int *)carve(&at, ni[k] * sizeof(int));
  d->data.eq = (unsigned char *)carve(&at, (size_t)m);
  d->data.H = dv[ND_H];
  d->data.f = dv[ND_F];
  d->data.A = dv[ND_A];
  d->data.lo = dv[ND_LO];
  d->data.hi = dv[ND_HI];
  d->n = n;
  d->m = m;
  d->ms = ms;

  daqp_default_settings(&d->settings);
  d->settings.primal_tol = s->primal_tol;
  d->settings.dual_tol = s->dual_tol;
  d->settings.iter_limit = s->iter_limit;
  d->settings.eta_prox = TIPQP_DAQP_ETA_PROX;
  d->settings.eq_reduction = DAQP_EQ_REDUCTION_OFF;
  d->settings.presolve = 0;
  d->settings.time_limit = 0;

  d->qp.n = n;
  d->qp.m = m;
  d->qp.ms = ms;
  d->qp.H = d->data.H;
  d->qp.f = d->data.f;
  d->qp.A = d->data.A;
  d->qp.bupper = d->data.hi;
  d->qp.blower = d->data.lo;
  d->qp.sense = iv[NI_SENSE];

  /* What setup_daqp_main leaves before it forms the LDP (carve zeroed the rest: no BnB,
   * hierarchy, AVI, equality elimination, soft weights or timer). */
  w = &d->work;
  w->settings = &d->settings;
  w->n = n;
  w->m = m;
  w->ms = ms;
  w->lam = dv[ND_LAM];
  w->lam_star = dv[ND_LAM_STAR];
  w->WS = iv[NI_WS];
  w->D = dv[ND_D];
  w->xldl = dv[ND_XLDL];
  w->zldl = dv[ND_ZLDL];
  w->L = dv[ND_L];
  w->u = dv[ND_U];
  w->x = w->u; /* DAQP's layout: x is u until the check of the unconstrained optimum swaps them */
  w->xold = dv[ND_XOLD];
  w->prox_mask = iv[NI_PROX_MASK];
  w->outer_iter = 1;
  w->scaling = dv[ND_SCALING];
  for (k = 0; k < ms; k++) w->scaling[k] = 1.0;
  w->M = dv[ND_M];
  w->Mu = m > ms ? dv[ND_MU] : NULL;
  w->dupper = dv[ND_DUPPER];
  w->dlower = dv[ND_DLOWER];
  w->sense = iv[NI_SENSE];
  w->Rinv = dv[ND_RINV];
  w->v = dv[ND_V];
  w->qp = &d->qp;
  reset_daqp_workspace(w);
  d->have_ws = 0;
  d->magic = TIPQP_DAQP_MAGIC;
  return d;
}

tipqp_daqp_data tipqp_daqp_arrays(tipqp_daqp *d) {
  return d->data;
}

void tipqp_daqp_unassign(void *mem, size_t size) {
  tipqp_daqp *d;
  if (mem == NULL || size < sizeof(*d) + ALIGN) return;
  UNPOISON(mem, size);
  d = (tipqp_daqp *)(((uintptr_t)mem + ALIGN - 1) / ALIGN * ALIGN);
  d->magic = 0;
}

void tipqp_daqp_reset(tipqp_daqp *d) {
  if (d != NULL && d->magic == TIPQP_DAQP_MAGIC) d->have_ws = 0;
}

/* work.sense as the next solve starts: the equality rows active and immutable; the other rows
 * keep their ACTIVE/LOWER bits (warm) or lose them (cold), and a row that was an equality of
 * the last solve and is free now (the relaxed task: bounds at +-1e30) leaves the active set.
 * Bound equalities that DAQP detects itself (AUTO_EQUALITY) stay DAQP's to update.
 * A cold solve also starts DAQP's proximal path (a singular H) from x = 0 rather than from the
 * last solve's x, its first centre: otherwise a reset would leave the next solution dependent on
 * the history (measured: a chain of binding_static_tpc's QPs after a reset differed from a fresh
 * workspace's), and a probe's outcome is to depend on its data only (task_scale.c). */
static void prepare_sense(tipqp_daqp *d, int warm) {
  int i, *sense = d->work.sense;
  if (!warm)
    for (i = 0; i < d->n; i++) d->work.x[i] = 0.0;
  for (i = 0; i < d->m; i++) {
    int s = DAQP_ZERO_ROW_SENSE(sense[i]);
    if (d->data.eq[i]) {
      s = (s & ~DAQP_AUTO_EQUALITY) | DAQP_ACTIVE | DAQP_IMMUTABLE;
    } else if (!(s & DAQP_AUTO_EQUALITY) && (!warm || (s & DAQP_IMMUTABLE))) {
      s = 0;
    }
    sense[i] = s;
  }
  reset_daqp_workspace(&d->work);
}

/* DAQP refines x on its active rows (daqp_refine_primal: one Newton step on their residuals) after
 * every solve on a positive definite H, but on its proximal path only after more than
 * DAQP_REFINE_MIN_ITER (5) iterations. Shorter proximal solves left active rows off by up to
 * 4.4e-11 (an active s bound of binding_reach_tpc at lambda = 0 in the diagonal form;
 * snap_active_bounds then moved s off its coupling row by as much, and u_j reached +1.5e-11
 * against a tightening of 3.4e-11); refined, they are met within 1.1e-14. lambda = 0 now goes to
 * the eliminated form, but a tiny lambda > 0 still takes the proximal path in short solves
 * (lambda = 1e-14 on binding_static_tpc: 2 to 6 iterations, ETA_PROX above). Called on an
 * optimal solve: WS and lam_star are its active set. */
static void refine_short_prox(tipqp_daqp *d, const DAQPResult *res, double *x) {
  int i;
  if (res->exitflag != DAQP_EXIT_OPTIMAL || d->work.n_prox == 0 || res->iter > DAQP_REFINE_MIN_ITER) return;
  daqp_refine_primal(&d->work);
  for (i = 0; i < d->n; i++) x[i] = d->work.x[i];
}

/* An active simple bound holds exactly at the solution; DAQP's x (formed through R^-1) meets it
 * only to rounding, a few 1e-17 over it, which the runtime's exact bound check would count. */
static void snap_active_bounds(const tipqp_daqp *d, double *x) {
  int k;
  for (k = 0; k < d->work.n_active; k++) {
    int id = d->work.WS[k];
    if (id < d->ms) x[id] = (d->work.sense[id] & DAQP_LOWER) ? d->data.lo[id] : d->data.hi[id];
  }
}

static tipqp_daqp_status map_exit(int flag) {
  switch (flag) {
    case DAQP_EXIT_OPTIMAL:
      return TIPQP_DAQP_OPTIMAL;
    case DAQP_EXIT_INFEASIBLE:
      return TIPQP_DAQP_INFEASIBLE;
    case DAQP_EXIT_CYCLE:
      return TIPQP_DAQP_CYCLING;
    case DAQP_EXIT_UNBOUNDED:
      return TIPQP_DAQP_UNBOUNDED;
    case DAQP_EXIT_ITERLIMIT:
      return TIPQP_DAQP_ITER_LIMIT;
    case DAQP_EXIT_NONCONVEX:
      return TIPQP_DAQP_NONCONVEX;
    case DAQP_EXIT_OVERDETERMINED_INITIAL:
      return TIPQP_DAQP_OVERDETERMINED;
    case DAQP_EXIT_OPTIMAL_INEXACT:
      return TIPQP_DAQP_INEXACT;
    default:
      return TIPQP_DAQP_OTHER;
  }
}

tipqp_daqp_status tipqp_daqp_solve(tipqp_daqp *d, int warm, double *x, double *lam, tipqp_daqp_info *info) {
  const int mask = DAQP_UPDATE_Rinv | DAQP_UPDATE_M | DAQP_UPDATE_v | DAQP_UPDATE_d | DAQP_UPDATE_unconstrained;
  DAQPResult res;
  int flag, i;
  if (d == NULL || d->magic != TIPQP_DAQP_MAGIC || x == NULL) return TIPQP_DAQP_BAD_ARGUMENT;
  warm = warm && d->have_ws;
  prepare_sense(d, warm);
  d->have_ws = 0;
  memset(&res, 0, sizeof(res));
  res.x = x;
  res.lam = lam;
  flag = daqp_update_ldp(mask, &d->work, &d->qp);
  if (flag < 0) {
    for (i = 0; i < d->n; i++) x[i] = 0.0;
    res.exitflag = flag;
  } else {
    daqp_solve(&res, &d->work);
  }
  if (info != NULL) {
    info->exitflag = res.exitflag;
    info->iter = flag < 0 ? 0 : res.iter;
    info->n_active = d->work.n_active;
    info->warm = warm;
  }
  d->have_ws = res.exitflag == DAQP_EXIT_OPTIMAL;
  if (d->have_ws) {
    refine_short_prox(d, &res, x);
    snap_active_bounds(d, x);
  }
  return map_exit(res.exitflag);
}

const char *tipqp_daqp_status_str(tipqp_daqp_status s) {
  switch (s) {
    case TIPQP_DAQP_OPTIMAL:
      return "optimal";
    case TIPQP_DAQP_INFEASIBLE:
      return "primal infeasible";
    case TIPQP_DAQP_CYCLING:
      return "active set cycled";
    case TIPQP_DAQP_UNBOUNDED:
      return "unbounded";
    case TIPQP_DAQP_ITER_LIMIT:
      return "iteration limit reached";
    case TIPQP_DAQP_NONCONVEX:
      return "Hessian not positive definite";
    case TIPQP_DAQP_OVERDETERMINED:
      return "dependent equality rows";
    case TIPQP_DAQP_INEXACT:
      return "optimal but a row violated beyond primal_tol";
    case TIPQP_DAQP_OTHER:
      return "other DAQP exit";
    case TIPQP_DAQP_BAD_ARGUMENT:
      return "bad argument";
  }
  return "unknown status";
}
