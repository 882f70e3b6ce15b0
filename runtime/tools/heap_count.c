/* Heap calls counted while on, for tipqp_scenario_driver_counted (tests/test_backend_daqp_step.py:
 * the step allocates nothing). This executable's malloc family takes the place of libc's for the
 * whole process, the runtime library included (ELF symbol interposition), and passes every call
 * on to glibc's own entry points. Not built with the sanitizers (they replace malloc themselves). */
#define _GNU_SOURCE
#include <stddef.h>

#include "heap_count.h"

void *__libc_malloc(size_t n);
void *__libc_calloc(size_t k, size_t n);
void *__libc_realloc(void *p, size_t n);
void *__libc_memalign(size_t a, size_t n);
void __libc_free(void *p);

static int counting = 0;
static unsigned long long calls = 0;

void heap_count_on(void) {
  calls = 0;
  counting = 1;
}

void heap_count_off(void) {
  counting = 0;
}

unsigned long long heap_count(void) {
  return calls;
}

void *malloc(size_t n) {
  calls += counting;
  return __libc_malloc(n);
}

void *calloc(size_t k, size_t n) {
  calls += counting;
  return __libc_calloc(k, n);
}

void *realloc(void *p, size_t n) {
  calls += counting;
  return __libc_realloc(p, n);
}

void free(void *p) {
  calls += counting && p != NULL;
  __libc_free(p);
}

void *memalign(size_t a, size_t n) {
  calls += counting;
  return __libc_memalign(a, n);
}

void *aligned_alloc(size_t a, size_t n) {
  calls += counting;
  return __libc_memalign(a, n);
}

int posix_memalign(void **out, size_t a, size_t n) {
  calls += counting;
  *out = __libc_memalign(a, n);
  return *out || n == 0 ? 0 : 12; /* ENOMEM */
}
