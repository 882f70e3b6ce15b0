/* Counts heap allocations made while counting is on (alloc_count.c); allocates nothing itself. */
#ifndef TIPQP_BENCH_ALLOC_COUNT_H
#define TIPQP_BENCH_ALLOC_COUNT_H

void bench_alloc_count_on(void);
void bench_alloc_count_off(void);
unsigned long long bench_alloc_count(void); /* malloc/calloc/realloc/memalign calls while on */
unsigned long long bench_free_count(void);  /* free(non-NULL) calls while on */

#endif
