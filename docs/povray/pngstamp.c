/* LD_PRELOAD shim: when the process opens a path ending in ".png", print the
   wall clock (CLOCK_REALTIME) and the process's CPU time so far (all threads)
   to stderr: the render is done, the PNG encoding not yet started. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
static void stamp(const char *p) {
    size_t n = p ? strlen(p) : 0;
    if (n < 4 || strcmp(p + n - 4, ".png")) return;
    struct timespec ts, cpu; clock_gettime(CLOCK_REALTIME, &ts);
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu);
    fprintf(stderr, "PNGSTAMP %ld.%09ld %ld.%09ld\n", (long)ts.tv_sec, ts.tv_nsec, (long)cpu.tv_sec, cpu.tv_nsec);
}
#define WRAP(name) int name(const char *p, int f, ...) { \
    static int (*real)(const char *, int, ...); if (!real) real = dlsym(RTLD_NEXT, #name); \
    mode_t m = 0; if (f & O_CREAT) { va_list a; va_start(a, f); m = va_arg(a, int); va_end(a); } \
    stamp(p); return real(p, f, m); }
WRAP(open)
WRAP(open64)
