/* tipqp_bench_noise: what this machine adds to any computation of a given length.
 *
 *   tipqp_bench_noise TARGET_US N
 *
 * Times N runs of a fixed arithmetic loop (a dependent multiply-add chain: no memory traffic, no
 * branches that depend on data, so every run executes the same instructions) whose length is first
 * calibrated to a median of TARGET_US, and prints one JSON object: the loop's median, p99 and max.
 * The bench compares a control step's p99 / median with this loop's at the step's median: timer
 * interrupts and the hypervisor stretch a fixed share of any window of that length, which no code
 * change in the step can remove. */
#define _POSIX_C_SOURCE 199309L /* clock_gettime under -std=c99 */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static long long now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (long long)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static volatile double sink = 1.0; /* volatile: the loop's result is used, so it is not removed */

static double timed_loop_us(long iterations) {
  double x = sink;
  long i;
  long long t0 = now_ns();
  for (i = 0; i < iterations; i++) x = x * 1.0000001 + 1e-9;
  sink = x;
  return (double)(now_ns() - t0) / 1e3;
}

/* median of n runs of the loop (t: n doubles of scratch) */
static double median_us(long iterations, double *t, size_t n) {
  size_t r;
  for (r = 0; r < n; r++) t[r] = timed_loop_us(iterations);
  qsort(t, n, sizeof(double), cmp_double);
  return t[n / 2];
}

int main(int argc, char **argv) {
  double target, *t, med;
  long n, iterations = 1000;
  int round;
  if (argc != 3 || (target = strtod(argv[1], NULL)) <= 0.0 || target > 1e6 || (n = strtol(argv[2], NULL, 10)) < 100 ||
      n > 10000000) {
    fprintf(stderr, "usage: tipqp_bench_noise TARGET_US N (0 < TARGET_US <= 1e6, 100 <= N <= 1e7)\n");
    return 2;
  }
  t = malloc((size_t)n * sizeof(double));
  if (!t) {
    fprintf(stderr, "tipqp_bench_noise: out of memory\n");
    return 3;
  }
  /* scale the iteration count by target / median until the median is within 2 % of the target */
  for (round = 0; round < 20; round++) {
    med = median_us(iterations, t, 101);
    if (med > 0.0 && med > 0.98 * target && med < 1.02 * target) break;
    iterations = med > 0.0 ? (long)((double)iterations * target / med) + 1 : iterations * 10;
  }
  med = median_us(iterations, t, (size_t)n); /* sorts t */
  printf(
      "{\"target_us\": %.17g, \"loop_iterations\": %ld, \"n\": %ld, \"median_us\": %.17g, \"p99_us\": %.17g, "
      "\"max_us\": %.17g}\n",
      target, iterations, n, med, t[(size_t)n * 99 / 100], t[n - 1]);
  free(t);
  return 0;
}
