// malloc_trace.so: an LD_PRELOAD tracer of malloc, calloc, realloc, the aligned
// allocations and free, for the soak's memory questions (docs/reliability.md,
// "Soak"). Each call is one 72-byte record (monotonic ns, pointer, old pointer,
// size, thread id, op, four return addresses) in a buffer mapped once at load
// (2^22 records, pages touched as used), written at exit to
// $MTRACE_OUT.PID.bin with the process's /proc/self/maps as $MTRACE_OUT.PID.maps.
// The tracer allocates nothing itself; it adds its own buffer to the resident
// memory, so a traced run's VmRSS figures are not the task's. Analysis:
// tools/malloc_trace/analyse.py.
//
//   gcc -O2 -shared -fPIC -o malloc_trace.so tools/malloc_trace/malloc_trace.c
#define _GNU_SOURCE
#include <stdint.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>
#include <fcntl.h>
#include <time.h>
#include <execinfo.h>
#include <sys/syscall.h>
#include <stdio.h>
extern void* __libc_malloc(size_t);
extern void __libc_free(void*);
extern void* __libc_calloc(size_t, size_t);
extern void* __libc_realloc(void*, size_t);
extern void* __libc_memalign(size_t, size_t);
typedef struct { uint64_t t; uint64_t ptr; uint64_t old; uint64_t size; uint32_t tid; uint32_t op; uint64_t bt[4]; } ev_t;
#define CAP (1u<<22)
static ev_t* buf; static uint64_t idx; static int ready; static __thread int inside; static __thread uint32_t mytid;
static void rec(int op, void* p, void* old, size_t sz) {
  if (!ready || inside) return;
  inside = 1;
  uint64_t i = __atomic_fetch_add(&idx, 1, __ATOMIC_RELAXED);
  if (i < CAP) {
    ev_t* e = &buf[i]; struct timespec ts; clock_gettime(CLOCK_MONOTONIC, &ts);
    e->t = ts.tv_sec*1000000000ull + ts.tv_nsec; e->ptr=(uint64_t)p; e->old=(uint64_t)old; e->size=sz;
    if (!mytid) mytid = syscall(SYS_gettid);
    e->tid = mytid; e->op = op;
    void* b[6]; int n = backtrace(b, 6);
    for (int k = 0; k < 4; ++k) e->bt[k] = (k+2 < n) ? (uint64_t)b[k+2] : 0;
  }
  inside = 0;
}
void* malloc(size_t n) { void* p = __libc_malloc(n); rec(1, p, 0, n); return p; }
void free(void* p) { if (p) rec(2, p, 0, 0); __libc_free(p); }
void* calloc(size_t a, size_t b) { void* p = __libc_calloc(a, b); rec(1, p, 0, a*b); return p; }
void* realloc(void* o, size_t n) { void* p = __libc_realloc(o, n); rec(3, p, o, n); return p; }
void* memalign(size_t a, size_t n) { void* p = __libc_memalign(a, n); rec(1, p, 0, n); return p; }
int posix_memalign(void** r, size_t a, size_t n) { void* p = __libc_memalign(a, n); if (!p) return 12; *r = p; rec(1, p, 0, n); return 0; }
void* aligned_alloc(size_t a, size_t n) { void* p = __libc_memalign(a, n); rec(1, p, 0, n); return p; }
static void dump(void) {
  ready = 0;
  const char* d = getenv("MTRACE_OUT"); if (!d) d = "/tmp/malloc_trace";
  char f[256]; snprintf(f, sizeof f, "%s.%d.bin", d, (int)getpid());
  int fd = open(f, O_CREAT|O_WRONLY|O_TRUNC, 0644); uint64_t n = idx < CAP ? idx : CAP;
  ssize_t w = write(fd, buf, n*sizeof(ev_t)); (void)w; close(fd);
  snprintf(f, sizeof f, "%s.%d.maps", d, (int)getpid());
  int in = open("/proc/self/maps", O_RDONLY); fd = open(f, O_CREAT|O_WRONLY|O_TRUNC, 0644);
  char tmp[4096]; ssize_t r; while ((r = read(in, tmp, sizeof tmp)) > 0) { w = write(fd, tmp, r); } close(in); close(fd);
}
__attribute__((constructor)) static void init(void) {
  buf = mmap(0, CAP*sizeof(ev_t), PROT_READ|PROT_WRITE, MAP_PRIVATE|MAP_ANONYMOUS|MAP_NORESERVE, -1, 0);
  void* b[2]; backtrace(b, 2);
  atexit(dump); ready = 1;
}
