/* Heap-allocation counter for the bench binary: malloc and friends defined in the executable
 * interpose glibc's (the dynamic linker resolves them here first, also for calls made inside
 * libc and libm), and forward to glibc's internal entry points. Counting is switched on only
 * around the measured region, so the harness's own set-up allocations are not counted. */
#define _GNU_SOURCE
#include <errno.h>
#include <stddef.h>

#include "alloc_count.h"

extern void *__libc_malloc(size_t size);
extern void *__libc_calloc(size_t n, size_t size);
extern void *__libc_realloc(void *ptr, size_t size);
extern void *__libc_memalign(size_t align, size_t size);
extern void __libc_free(void *ptr);

static volatile int counting;
static volatile unsigned long long n_alloc, n_free;

void bench_alloc_count_on(void) {
  counting = 1;
}
void bench_alloc_count_off(void) {
  counting = 0;
}
unsigned long long bench_alloc_count(void) {
  return n_alloc;
}
unsigned long long bench_free_count(void) {
  return n_free;
}

static void note(void) {
  if (counting) n_alloc++;
}

void *malloc(size_t size) {
  note();
  return __libc_malloc(size);
}

void *calloc(size_t n, size_t size) {
  note();
  return __libc_calloc(n, size);
}

void *realloc(void *ptr, size_t size) {
  note();
  return __libc_realloc(ptr, size);
}

void *memalign(size_t align, size_t size) {
  note();
  return __libc_memalign(align, size);
}

void *aligned_alloc(size_t align, size_t size) {
  note();
  return __libc_memalign(align, size);
}

int posix_memalign(void **out, size_t align, size_t size) {
  void *p;
  note();
  p = __libc_memalign(align, size);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}

void free(void *ptr) {
  if (counting && ptr) n_free++;
  __libc_free(ptr);
}
