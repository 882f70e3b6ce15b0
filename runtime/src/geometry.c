/* 3x3 rotation helpers (column-major, as CasADi's reshape writes them) and the SE(2) step. */
#include <math.h>

#include "internal.h"

#define M(A, r, c) ((A)[(c) * 3 + (r)])

void TIPQP_API(priv_rz)(double yaw, double R[9]) {
  double c = cos(yaw), s = sin(yaw);
  M(R, 0, 0) = c, M(R, 0, 1) = -s, M(R, 0, 2) = 0.0;
  M(R, 1, 0) = s, M(R, 1, 1) = c, M(R, 1, 2) = 0.0;
  M(R, 2, 0) = 0.0, M(R, 2, 1) = 0.0, M(R, 2, 2) = 1.0;
}

void TIPQP_API(priv_matmul3)(const double A[9], const double B[9], double C[9]) {
  int r, c, k;
  for (c = 0; c < 3; c++)
    for (r = 0; r < 3; r++) {
      double s = 0.0;
      for (k = 0; k < 3; k++) s += M(A, r, k) * M(B, k, c);
      M(C, r, c) = s;
    }
}

/* C = A B^T */
void TIPQP_API(priv_mul_ABt3)(const double A[9], const double B[9], double C[9]) {
  int r, c, k;
  for (c = 0; c < 3; c++)
    for (r = 0; r < 3; r++) {
      double s = 0.0;
      for (k = 0; k < 3; k++) s += M(A, r, k) * M(B, c, k);
      M(C, r, c) = s;
    }
}

void TIPQP_API(priv_matvec3)(const double A[9], const double x[3], double y[3]) {
  int r;
  for (r = 0; r < 3; r++) y[r] = M(A, r, 0) * x[0] + M(A, r, 1) * x[1] + M(A, r, 2) * x[2];
}

void TIPQP_API(priv_matTvec3)(const double A[9], const double x[3], double y[3]) {
  int c;
  for (c = 0; c < 3; c++) y[c] = M(A, 0, c) * x[0] + M(A, 1, c) * x[1] + M(A, 2, c) * x[2];
}

/* angle from atan2(|sin|, cos): accurate at every angle, unlike acos near 0 and pi */
static double angle_of(const double R[9], double v[3]) {
  v[0] = M(R, 2, 1) - M(R, 1, 2);
  v[1] = M(R, 0, 2) - M(R, 2, 0);
  v[2] = M(R, 1, 0) - M(R, 0, 1);
  double s = 0.5 * sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  double c = 0.5 * (M(R, 0, 0) + M(R, 1, 1) + M(R, 2, 2) - 1.0);
  return atan2(s, c);
}

double TIPQP_API(priv_rot_angle)(const double R[9]) {
  double v[3];
  return angle_of(R, v);
}

/* w with exp([w]x) = R, |w| <= pi. */
void TIPQP_API(priv_log_so3)(const double R[9], double w[3]) {
  double v[3];
  double th = angle_of(R, v); /* v = 2 sin(th) axis */
  int i;
  if (th < 1e-4) { /* th / (2 sin th) = (1 + th^2/6 + ...) / 2; next term th^4 * 7/360 < 1e-17 */
    double f = 0.5 * (1.0 + th * th / 6.0);
    for (i = 0; i < 3; i++) w[i] = f * v[i];
    return;
  }
  if (th < 3.0) { /* sin th > 0.14: the antisymmetric part is well conditioned */
    double f = th / (2.0 * sin(th));
    for (i = 0; i < 3; i++) w[i] = f * v[i];
    return;
  }
  /* near pi: axis from the symmetric part, a a^T = (sym(R) - cos th I) / (1 - cos th) */
  double c = cos(th), a[3], B[9];
  int r, k = 0;
  for (i = 0; i < 9; i++) B[i] = 0.5 * (R[i] + R[(i % 3) * 3 + i / 3]);
  for (r = 0; r < 3; r++) M(B, r, r) -= c;
  for (i = 0; i < 9; i++) B[i] /= (1.0 - c);
  for (r = 1; r < 3; r++)
    if (M(B, r, r) > M(B, k, k)) k = r;
  a[k] = sqrt(M(B, k, k) > 0.0 ? M(B, k, k) : 0.0);
  for (r = 0; r < 3; r++)
    if (r != k) a[r] = M(B, r, k) / a[k];
  if (a[0] * v[0] + a[1] * v[1] + a[2] * v[2] < 0.0) /* sign from the (small) antisymmetric part */
    for (r = 0; r < 3; r++) a[r] = -a[r];
  double n = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  for (r = 0; r < 3; r++) w[r] = th * a[r] / n;
}

/* Pose after dt under the constant body twist (vx, vy, wz): the exact SE(2) exponential. */
void TIPQP_API(priv_se2_step)(const double pose[3], double vx, double vy, double wz, double dt, double out[3]) {
  double th = wz * dt, sx, cx; /* sx = sin(th)/wz, cx = (1 - cos th)/wz, both as multiples of dt */
  if (fabs(th) < 1e-3) {       /* series; first dropped terms ~ th^6/5040 < 2e-22 */
    double t2 = th * th;
    sx = dt * (1.0 - t2 / 6.0 * (1.0 - t2 / 20.0));
    cx = dt * th * (0.5 - t2 / 24.0 * (1.0 - t2 / 30.0));
  } else {
    sx = sin(th) / wz;
    cx = (1.0 - cos(th)) / wz;
  }
  double dx = sx * vx - cx * vy, dy = cx * vx + sx * vy; /* displacement in the start frame */
  double c = cos(pose[2]), s = sin(pose[2]);
  out[0] = pose[0] + c * dx - s * dy;
  out[1] = pose[1] + s * dx + c * dy;
  out[2] = pose[2] + th;
}
