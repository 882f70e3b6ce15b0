#include "bench_io.h"

#include <stdio.h>
#include <stdlib.h>

void *bench_xalloc(const char *prog, size_t n) {
  void *p = calloc(n ? n : 1, 1);
  if (!p) {
    fprintf(stderr, "%s: out of memory\n", prog);
    exit(3);
  }
  return p;
}

double *bench_read_doubles(const char *prog, const char *path, size_t *nd) {
  long fsize;
  double *data;
  FILE *f = fopen(path, "rb");
  if (!f || fseek(f, 0, SEEK_END) != 0 || (fsize = ftell(f)) < (long)sizeof(double) || fseek(f, 0, SEEK_SET) != 0) {
    fprintf(stderr, "%s: cannot read %s\n", prog, path);
    exit(2);
  }
  *nd = (size_t)fsize / sizeof(double);
  data = bench_xalloc(prog, *nd * sizeof(double));
  if (fread(data, sizeof(double), *nd, f) != *nd) {
    fprintf(stderr, "%s: cannot read %s\n", prog, path);
    exit(2);
  }
  fclose(f);
  return data;
}

int bench_write_doubles(const char *dir, const char *stem, size_t s, const double *v, size_t n) {
  char path[4096];
  FILE *f;
  size_t w;
  if (snprintf(path, sizeof(path), "%s/%s_%zu.bin", dir, stem, s) >= (int)sizeof(path)) return 0;
  f = fopen(path, "wb");
  if (!f) return 0;
  w = fwrite(v, sizeof(double), n, f);
  return fclose(f) == 0 && w == n;
}
