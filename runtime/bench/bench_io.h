/* File and memory helpers of the bench programs (bench.c, run_bench.c): each exits the program
 * with a message naming the program and the file on failure, since a bench cannot go on without
 * its input. Called only outside the timed and counted parts. */
#ifndef TIPQP_BENCH_IO_H
#define TIPQP_BENCH_IO_H

#include <stddef.h>

/* Zeroed heap block of n bytes (1 when n is 0); exits with status 3 when out of memory. */
void *bench_xalloc(const char *prog, size_t n);

/* The whole file at path as doubles (its byte length truncated to a multiple of 8), in a block from
 * bench_xalloc; *nd receives the count. Exits with status 2 when it cannot be read or is empty. */
double *bench_read_doubles(const char *prog, const char *path, size_t *nd);

/* Writes n doubles to DIR/STEM_S.bin; 1 on success, 0 when the file cannot be written whole. */
int bench_write_doubles(const char *dir, const char *stem, size_t s, const double *v, size_t n);

#endif
