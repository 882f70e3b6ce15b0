/* The command used when no QP solution can be trusted: brake towards rest.
 *
 * Stopping every joint at once (qd = 0) would itself be a rate jump far beyond the acceleration
 * limits, and an abrupt stop of a moving base is what tips a manipulator over. So the fallback
 * starts from the rates the robot is actually moving with (qd_prev), or, when those are not
 * finite, from the last command of a solved QP, and removes at most brake[j] from each joint's
 * rate: repeated over faulty steps, the robot decays to rest within its acceleration limits
 * (brake = gamma * qdd_max * dt, the acceleration rows of eq. 33). Without a usable brake entry
 * the joint is stopped at once (documented in planner.h), the only choice left. */
#include <math.h>

#include "internal.h"

/* Speed v moved towards zero by at most b (b finite, >= 0). */
static double towards_rest(double v, double b) {
  if (v > b) return v - b;
  if (v < -b) return v + b;
  return 0.0;
}

void TIPQP_API(priv_fallback)(const tipqp_planner *p, const tipqp_step_input *in, double qd[TIPQP_NQ]) {
  int i, from_prev = in->qd_prev && TIPQP_API(priv_all_finite)(in->qd_prev, TIPQP_NQ);
  for (i = 0; i < TIPQP_NQ; i++) {
    double v = from_prev ? in->qd_prev[i] : (p->have_last_safe ? p->last_safe[i] : 0.0);
    double b = in->brake ? in->brake[i] : NAN;
    qd[i] = (isfinite(b) && b >= 0.0) ? towards_rest(v, b) : 0.0;
  }
}
