/* The command used when no QP solution can be trusted. For now: stop every joint (qd = 0).
 * Issue 6 replaces this with a tip-over-safe braking policy; it gets the planner (including the
 * last command from a solved QP, p->last_safe when p->have_last_safe) and the step input. */
#include "internal.h"

void TIPQP_API(priv_fallback)(const tipqp_planner *p, const tipqp_step_input *in, double qd[TIPQP_NQ]) {
  int i;
  (void)p;
  (void)in;
  for (i = 0; i < TIPQP_NQ; i++) qd[i] = 0.0;
}
