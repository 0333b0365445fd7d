// realloc_own_arena.so (an experiment of docs/reliability.md, "Soak"): a realloc by the
// process's main thread of a block of another thread's arena (address >= 0x7f0000000000,
// size >= 1 kB) becomes a malloc in the caller's own arena, a copy and a free; glibc grows a
// block in the arena that owns it. LD_PRELOAD it into calib-task (SOAK_TASK_WRAPPER="env
// LD_PRELOAD=...").  gcc -O2 -shared -fPIC -o realloc_own_arena.so realloc_own_arena.c
#define _GNU_SOURCE
#include <stdlib.h>
#include <string.h>
#include <malloc.h>
#include <unistd.h>
#include <sys/syscall.h>
extern void* __libc_realloc(void*, size_t);
extern void* __libc_malloc(size_t);
extern void __libc_free(void*);
static int is_main(void) { return syscall(SYS_gettid) == getpid(); }
void* realloc(void* o, size_t n) {
  if (o && n >= 1024 && is_main() && ((unsigned long)o >> 40) >= 0x7f) {
    size_t u = malloc_usable_size(o);
    void* p = __libc_malloc(n);
    if (!p) return NULL;
    memcpy(p, o, u < n ? u : n);
    __libc_free(o);
    return p;
  }
  return __libc_realloc(o, n);
}
