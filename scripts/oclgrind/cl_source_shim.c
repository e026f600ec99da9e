/* cl_source_shim: an LD_PRELOAD library that sees every OpenCL program built from source
 * (clCreateProgramWithSource), for checking kernels on Oclgrind without rebuilding anything.
 *
 *   SHIM_DUMP_DIR=DIR   write each program's source to DIR/programNNN.cl (clFFT's generated
 *                       kernels included: that is how docs/clfft-fft-back-race.md got them)
 *   SHIM_FROM=TEXT      replace TEXT by SHIM_TO in the sources that contain it: the first
 *   SHIM_TO=TEXT        occurrence, or every one with SHIM_ALL=1; SHIM_IF=TEXT limits this to
 *                       programs that also contain TEXT (e.g. a kernel name)
 *
 * Build: cc -shared -fPIC -O2 scripts/oclgrind/cl_source_shim.c -o cl_source_shim.so -ldl
 * Use:   LD_PRELOAD=$PWD/cl_source_shim.so SHIM_DUMP_DIR=/tmp/src build/fwvr render ...
 * scripts/check-oclgrind.sh uses it to inject an out-of-bounds write as a negative control. */
#define _GNU_SOURCE
#define CL_TARGET_OPENCL_VERSION 120
#include <CL/cl.h>
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef cl_program (*create_fn)(cl_context, cl_uint, const char**, const size_t*, cl_int*);

static char* replace(const char* src, const char* from, const char* to, int all, int* count) {
  size_t nf = strlen(from), nt = strlen(to), n = 0;
  for (const char* p = src; (p = strstr(p, from)); p += nf) {
    ++n;
    if (!all) break;
  }
  char* out = malloc(strlen(src) + n * (nt > nf ? nt - nf : 0) + 1);
  char* o = out;
  const char* p = src;
  for (size_t i = 0; i < n; ++i) {
    const char* hit = strstr(p, from);
    memcpy(o, p, (size_t)(hit - p));
    o += hit - p;
    memcpy(o, to, nt);
    o += nt;
    p = hit + nf;
  }
  strcpy(o, p);
  *count = (int)n;
  return out;
}

CL_API_ENTRY cl_program CL_API_CALL clCreateProgramWithSource(cl_context context, cl_uint count, const char** strings,
                                                              const size_t* lengths, cl_int* errcode_ret) {
  static create_fn real;
  static int programs;
  if (!real) real = (create_fn)dlsym(RTLD_NEXT, "clCreateProgramWithSource");
  size_t total = 0;
  for (cl_uint i = 0; i < count; ++i) total += lengths && lengths[i] ? lengths[i] : strlen(strings[i]);
  char* src = malloc(total + 1);
  size_t at = 0;
  for (cl_uint i = 0; i < count; ++i) {
    size_t n = lengths && lengths[i] ? lengths[i] : strlen(strings[i]);
    memcpy(src + at, strings[i], n);
    at += n;
  }
  src[at] = 0;

  const char* dir = getenv("SHIM_DUMP_DIR");
  if (dir) {
    char path[4096];
    snprintf(path, sizeof path, "%s/program%03d.cl", dir, programs);
    FILE* f = fopen(path, "w");
    if (f) {
      fputs(src, f);
      fclose(f);
    }
  }
  ++programs;

  const char *from = getenv("SHIM_FROM"), *to = getenv("SHIM_TO"), *only_if = getenv("SHIM_IF");
  const char* all = getenv("SHIM_ALL");
  cl_program program;
  if (from && *from && to && strstr(src, from) && (!only_if || strstr(src, only_if))) {
    int n = 0;
    char* patched = replace(src, from, to, all && strcmp(all, "1") == 0, &n);
    fprintf(stderr, "[cl_source_shim] program %d: %d replacement(s)\n", programs - 1, n);
    const char* one[1] = {patched};
    program = real(context, 1, one, NULL, errcode_ret);
    free(patched);
  } else {
    program = real(context, count, strings, lengths, errcode_ret);
  }
  free(src);
  return program;
}
