/*
 * cli_blas.c - how the tool runs OpenBLAS, so that an address-space limit ends in
 * "out of memory" and never in a hang (issue 19 row 10; docs/robustness.md).
 *
 * What OpenBLAS does (0.3.21, Debian 12's pthread build; driver/others/memory.c and
 * blas_server.c): each thread that calls a Level-3 routine (dgemm, dsyrk, ...) or
 * dsymv, which LAPACK's dsyevd calls, takes one work buffer of BUFFER_SIZE bytes
 * (32 << 22 = 128 MiB on x86_64) from a process-wide pool: blas_memory_alloc() maps it
 * on the first need and keeps it, so a later call reuses a free one.  When neither
 * mmap nor malloc can give it a new one, blas_memory_alloc() tries again, for ever.
 * OpenBLAS's own threads (more than one when OPENBLAS_NUM_THREADS is unset) are
 * started by its library constructor, each mapping its buffer at once, and the exit
 * joins them: one that cannot map its buffer hangs the exit.
 *
 * So, when the process has such a limit (a finite RLIMIT_AS or RLIMIT_DATA, or strict
 * overcommit accounting), the tool
 *  1. runs OpenBLAS single-threaded from its start: before any library constructor
 *     (an ELF pre-initialization function) it executes itself again with
 *     OPENBLAS_NUM_THREADS=1.  A count the user chose is replaced, with a warning.
 *  2. maps, before an encode starts, the buffer of each encoder thread, each after a
 *     check that the address space has room for it (a map and unmap of that size),
 *     and gives them back to OpenBLAS's pool: the encoder never makes OpenBLAS map
 *     one more.  Room for fewer buffers than --threads: fewer threads, with a
 *     warning; for none: "out of memory", exit 2.
 * Without a limit nothing of this happens: the tool asks OpenBLAS for one thread
 * unless the user chose a count.  libstm's BLAS and LAPACK calls work on small
 * matrices (frames x frames, a few thousand rows), where a multi-threaded OpenBLAS
 * spends more time waking and spinning its threads than computing (samba encode,
 * 2 cores: 0.45-2 s instead of 0.38 s); libstm's own threads are --threads.
 * The library itself changes no process-wide setting (docs/robustness.md says what an
 * application linking it should do).
 */
#ifndef _DEFAULT_SOURCE
#define _DEFAULT_SOURCE /* MAP_ANONYMOUS */
#endif
#include "cli_blas.h"

#include <dlfcn.h>
#include <fcntl.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

/* OpenBLAS's BUFFER_SIZE of a default build (common_x86_64.h, common_arm64.h).  A build
 * with a larger BUFFERSIZE is caught by the alarm of reserve_one(). */
#ifndef OPENBLAS_BUFFER_GUESS
#if defined(__aarch64__)
#define OPENBLAS_BUFFER_GUESS ((size_t)32 << 20)
#else
#define OPENBLAS_BUFFER_GUESS ((size_t)32 << 22)
#endif
#endif
#define MAX_RESERVED 256 /* STM_PARAM_THREADS's maximum */

/* A finite address-space or data limit, or strict overcommit: the cases where a
 * mapping of untouched pages can fail.  Async-signal-safe (it runs before the C
 * library is initialized). */
static int memory_is_limited(void)
{
    struct rlimit r;
    char c = 0;
    int fd;
    if (getrlimit(RLIMIT_AS, &r) == 0 && r.rlim_cur != RLIM_INFINITY)
        return 1;
    if (getrlimit(RLIMIT_DATA, &r) == 0 && r.rlim_cur != RLIM_INFINITY)
        return 1;
    fd = open("/proc/sys/vm/overcommit_memory", O_RDONLY);
    if (fd >= 0) {
        if (read(fd, &c, 1) != 1)
            c = 0;
        close(fd);
    }
    return c == '2';
}

/* ---------------------------------------------------------------------------------
 * 1. OpenBLAS single-threaded from its start, under a limit
 * ------------------------------------------------------------------------------ */

#if defined(__linux__) && defined(__GLIBC__)

/* The value of NAME in envp, or NULL (getenv() cannot be used yet). */
static const char *env_value(char **envp, const char *name)
{
    size_t n = strlen(name);
    for (; envp && *envp; envp++)
        if (strncmp(*envp, name, n) == 0 && (*envp)[n] == '=')
            return *envp + n + 1;
    return NULL;
}

/* OpenBLAS's reading of a thread count (openblas_env.c: atoi, <= 0 is unset). */
static long env_count(const char *v)
{
    long n = 0;
    if (!v)
        return 0;
    while (*v == ' ' || *v == '\t')
        v++;
    while (*v >= '0' && *v <= '9' && n < 1000000)
        n = 10 * n + (*v++ - '0');
    return n;
}

static void write_str(const char *s)
{
    ssize_t r = write(2, s, strlen(s));
    (void)r;
}

/* Runs before every library constructor, OpenBLAS's included (glibc calls an
 * executable's .preinit_array first, with main's arguments).  Only system calls and
 * string functions: the C library is not initialized yet. */
static void openblas_single_threaded_from_start(int argc, char **argv, char **envp)
{
    static const char names[3][24] = {"OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS",
                                      "OMP_NUM_THREADS"};
    static char setting[] = "OPENBLAS_NUM_THREADS=1";
    static char *env[4096];
    size_t n = 0, i;
    const char *value = NULL;
    long chosen = 0;
    int which = -1;
    (void)argc;
    for (i = 0; i < 3 && chosen <= 0; i++) {
        value = env_value(envp, names[i]);
        chosen = env_count(value);
        which = (int)i;
    }
    if (chosen == 1 || !argv || !argv[0] || !memory_is_limited())
        return;
    for (; envp && envp[n]; n++)
        if (n + 2 >= sizeof env / sizeof env[0])
            return;
    n = 0;
    for (i = 0; envp && envp[i]; i++)
        if (strncmp(envp[i], setting, sizeof "OPENBLAS_NUM_THREADS") != 0)
            env[n++] = envp[i];
    env[n++] = setting;
    env[n] = NULL;
    if (chosen > 1) {
        write_str("stm: warning: ");
        write_str(names[which]);
        write_str("=");
        write_str(value);
        write_str(" replaced by OPENBLAS_NUM_THREADS=1 under this memory limit: OpenBLAS's "
                  "own threads hang when their work buffers cannot be mapped\n");
    }
    execve("/proc/self/exe", argv, env);
    /* No /proc: go on; main() still asks OpenBLAS for one thread. */
}

__attribute__((section(".preinit_array"), used)) static void (*const run_first)(
    int, char **, char **) = openblas_single_threaded_from_start;

#endif

void choose_blas_threads(void)
{
    void *sym;
    void (*set_threads)(int);
    if (getenv("OPENBLAS_NUM_THREADS") || getenv("GOTO_NUM_THREADS") ||
        getenv("OMP_NUM_THREADS"))
        return;
    sym = dlsym(RTLD_DEFAULT, "openblas_set_num_threads");
    if (!sym)
        return;
    memcpy(&set_threads, &sym, sizeof(set_threads)); /* object to function pointer */
    set_threads(1);
}

/* ---------------------------------------------------------------------------------
 * 2. One buffer per encoder thread, mapped before the encode, under a limit
 * ------------------------------------------------------------------------------ */

static size_t vm_bytes(void)
{
    char text[64];
    unsigned long long pages = 0;
    ssize_t got, i;
    int fd = open("/proc/self/statm", O_RDONLY);
    if (fd < 0)
        return 0;
    got = read(fd, text, sizeof text - 1);
    close(fd);
    for (i = 0; i < got && text[i] >= '0' && text[i] <= '9'; i++)
        pages = 10 * pages + (unsigned long long)(text[i] - '0');
    return (size_t)pages * (size_t)sysconf(_SC_PAGESIZE);
}

/* Room for `bytes` more of writable private mapping (what OpenBLAS's mmap asks). */
static int have_room(size_t bytes)
{
    void *p = mmap(NULL, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED)
        return 0;
    munmap(p, bytes);
    return 1;
}

static void buffer_never_came(int sig)
{
    static const char msg[] = "stm: error: out of memory: OpenBLAS cannot map its work "
                              "buffer under this memory limit\n";
    ssize_t r = write(2, msg, sizeof msg - 1);
    (void)r;
    (void)sig;
    _exit(EXIT_DATA);
}

/* OpenBLAS's allocator, called as blas_server.c does: the room was checked, and a
 * buffer larger than the check (a build with a larger BUFFERSIZE) that cannot be
 * mapped ends the tool with a message after a few seconds instead of a hang.  Nothing
 * is written yet when this runs. */
static void *reserve_one(void *(*alloc)(int))
{
    struct sigaction sa, old;
    void *p;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = buffer_never_came;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGALRM, &sa, &old);
    alarm(5);
    p = alloc(0);
    alarm(0);
    sigaction(SIGALRM, &old, NULL);
    return p;
}

int prepare_blas_for_encoder(stm_encoder *enc)
{
    void *(*alloc)(int);
    void (*release)(void *);
    void *sym_alloc, *sym_free, *held[MAX_RESERVED];
    double value = 1;
    uint32_t want, got = 0, i;
    size_t size = OPENBLAS_BUFFER_GUESS, before, grown;
    if (!memory_is_limited())
        return 0;
    sym_alloc = dlsym(RTLD_DEFAULT, "blas_memory_alloc");
    sym_free = dlsym(RTLD_DEFAULT, "blas_memory_free");
    if (!sym_alloc || !sym_free || !dlsym(RTLD_DEFAULT, "openblas_get_config"))
        return 0; /* another BLAS */
    memcpy(&alloc, &sym_alloc, sizeof alloc);
    memcpy(&release, &sym_free, sizeof release);
    if (stm_encoder_get_param(enc, STM_PARAM_THREADS, &value) != STM_OK || value < 1)
        value = 1;
    want = value > MAX_RESERVED ? MAX_RESERVED : (uint32_t)value;
    /* A USE_TLS build keeps one pool per thread: only the calling thread's buffer can
     * be mapped ahead, so the encoder runs in that thread alone. */
    if (want > 1 && dlsym(RTLD_DEFAULT, "blas_thread_memory_cleanup"))
        want = 1;
    while (got < want && have_room(size)) {
        before = vm_bytes();
        held[got] = reserve_one(alloc);
        if (!held[got])
            break;
        grown = vm_bytes() - before;
        if (before && grown > size && grown < ((size_t)1 << 32))
            size = grown; /* the next checks ask for what this one took */
        got++;
    }
    for (i = 0; i < got; i++)
        release(held[i]);
    if (got == 0)
        return report(EXIT_DATA,
                      "out of memory: OpenBLAS needs a %lu MiB work buffer and this memory "
                      "limit leaves no room for it",
                      (unsigned long)(size >> 20));
    if (got < (uint32_t)value) {
        warning("--threads %lu reduced to %lu: this memory limit leaves room for %lu of "
                "OpenBLAS's %lu MiB work buffers (one per thread)",
                (unsigned long)value, (unsigned long)got, (unsigned long)got,
                (unsigned long)(size >> 20));
        if (stm_encoder_set_param(enc, STM_PARAM_THREADS, (double)got) != STM_OK)
            return report(EXIT_DATA, "out of memory");
    }
    return 0;
}
