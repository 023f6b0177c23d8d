/*
 * common.c - what every format of anim_io/ uses: error messages, status strings,
 * strings and growing arrays, opening and whole-file reading of inputs, the temporary
 * files of the writers, natural order of file names, the finiteness check of frames to
 * write.
 */
#if defined(__linux__) && !defined(_GNU_SOURCE)
#define _GNU_SOURCE /* sync_file_range */
#endif
#include "aio_internal.h"

#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <time.h>
#include <unistd.h>

/* ---------------------------------------------------------------------------------
 * Messages
 * ------------------------------------------------------------------------------ */

stm_aio_status stm_aio__fail(stm_aio_status status, char *err, size_t err_size,
                             const char *fmt, ...)
{
    if (err && err_size > 0) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, err_size, fmt, ap);
        va_end(ap);
    }
    return status;
}

void stm_aio__clear_err(char *err, size_t err_size)
{
    if (err && err_size > 0)
        err[0] = '\0';
}

const char *stm_aio_status_string(stm_aio_status status)
{
    switch (status) {
    case STM_AIO_OK: return "success";
    case STM_AIO_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case STM_AIO_ERROR_OUT_OF_MEMORY: return "out of memory";
    case STM_AIO_ERROR_IO: return "input/output error";
    case STM_AIO_ERROR_FORMAT: return "malformed file";
    case STM_AIO_ERROR_MISMATCH: return "frames disagree";
    case STM_AIO_ERROR_UNSUPPORTED: return "not representable in this format";
    }
    return "unknown status";
}

/* ---------------------------------------------------------------------------------
 * Small helpers
 * ------------------------------------------------------------------------------ */

char *stm_aio__dup_string(const char *s)
{
    size_t n = strlen(s) + 1;
    char *d = (char *)malloc(n);
    if (d)
        memcpy(d, s, n);
    return d;
}

char *stm_aio__concat(const char *a, const char *b)
{
    size_t na = strlen(a), nb = strlen(b);
    char *d = (char *)malloc(na + nb + 1);
    if (d) {
        memcpy(d, a, na);
        memcpy(d + na, b, nb + 1);
    }
    return d;
}

/* Make room for `need` elements of `elem` bytes in *p (capacity *cap elements). */
int stm_aio__reserve(void **p, size_t *cap, size_t need, size_t elem)
{
    size_t ncap;
    void *np;
    if (need <= *cap)
        return 1;
    ncap = *cap ? *cap : 64;
    while (ncap < need) {
        if (ncap > ((size_t)-1) / 2)
            return 0;
        ncap *= 2;
    }
    if (ncap > ((size_t)-1) / elem)
        return 0;
    np = realloc(*p, ncap * elem);
    if (!np)
        return 0;
    *p = np;
    *cap = ncap;
    return 1;
}

int stm_aio_ends_with_ci(const char *s, const char *suffix)
{
    size_t ns = strlen(s), nx = strlen(suffix), i;
    if (nx > ns)
        return 0;
    for (i = 0; i < nx; ++i)
        if (tolower((unsigned char)s[ns - nx + i]) != tolower((unsigned char)suffix[i]))
            return 0;
    return 1;
}

const char *stm_aio__axis_name(size_t axis)
{
    return axis == 0 ? "x" : axis == 1 ? "y" : "z";
}

int stm_aio__has_glob_chars(const char *s)
{
    return strpbrk(s, "*?[") != NULL;
}

int stm_aio__any_non_finite(const float *x, size_t n)
{
    /* A float is NaN or infinite exactly when its 8 exponent bits are all ones.  No
     * early exit and no library call, so that compilers vectorize the loop: a frame
     * to write is tested at memory speed, and only a bad one is searched again. */
    uint32_t bad = 0;
    size_t i;
    for (i = 0; i < n; ++i) {
        uint32_t u;
        memcpy(&u, x + i, 4);
        bad |= (uint32_t)((u & 0x7f800000u) == 0x7f800000u);
    }
    return bad != 0;
}

stm_aio_status stm_aio__check_finite_frame(const float *xyz, uint32_t num_vertices,
                                           uint64_t frame, char *err, size_t err_size)
{
    size_t i, n = (size_t)num_vertices * 3;
    if (!stm_aio__any_non_finite(xyz, n))
        return STM_AIO_OK;
    for (i = 0; i < n; ++i)
        if (!isfinite(xyz[i]))
            return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                                 "frame %llu, vertex %lu: non-finite %s coordinate",
                                 (unsigned long long)frame, (unsigned long)(i / 3),
                                 stm_aio__axis_name(i % 3));
    return STM_AIO_OK;
}

/* Compare file names in natural order: runs of digits compare as numbers. */
static int natural_compare(const char *a, const char *b)
{
    const unsigned char *p = (const unsigned char *)a, *q = (const unsigned char *)b;
    while (*p && *q) {
        if (isdigit(*p) && isdigit(*q)) {
            const unsigned char *pe, *qe;
            size_t lp, lq;
            while (*p == '0' && isdigit(p[1]))
                ++p;
            while (*q == '0' && isdigit(q[1]))
                ++q;
            for (pe = p; isdigit(*pe); ++pe) {
            }
            for (qe = q; isdigit(*qe); ++qe) {
            }
            lp = (size_t)(pe - p);
            lq = (size_t)(qe - q);
            if (lp != lq)
                return lp < lq ? -1 : 1;
            for (; p < pe; ++p, ++q)
                if (*p != *q)
                    return *p < *q ? -1 : 1;
            continue;
        }
        if (*p != *q)
            return *p < *q ? -1 : 1;
        ++p;
        ++q;
    }
    if (*p || *q)
        return *p ? 1 : -1;
    return strcmp(a, b); /* "frame01" vs "frame1": decide by bytes, deterministically */
}

static int natural_compare_qsort(const void *a, const void *b)
{
    return natural_compare(*(const char *const *)a, *(const char *const *)b);
}

void stm_aio__sort_natural(char **names, size_t count)
{
    qsort(names, count, sizeof *names, natural_compare_qsort);
}

/* ---------------------------------------------------------------------------------
 * Opening input files
 * ------------------------------------------------------------------------------ */

const char *stm_aio__file_kind(unsigned long mode)
{
    mode_t m = (mode_t)mode;
    if (S_ISDIR(m))
        return "a directory";
    if (S_ISFIFO(m))
        return "a FIFO";
    if (S_ISCHR(m))
        return "a character device";
    if (S_ISBLK(m))
        return "a block device";
    if (S_ISSOCK(m))
        return "a socket";
    return "not a regular file";
}

static stm_aio_status not_regular(const char *path, mode_t mode, char *err,
                                  size_t err_size)
{
    return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "%s is not a regular file (%s)",
                         path, stm_aio__file_kind((unsigned long)mode));
}

/* Open `path` for binary reading and get its size; it must be a regular file. */
stm_aio_status stm_aio__open_sized(const char *path, FILE **fp_out, uint64_t *size,
                                   char *err, size_t err_size)
{
    struct stat sb;
    int fd, flags;
    FILE *fp;
    *fp_out = NULL;
    *size = 0;
    /* Checked before opening: opening a device can have effects of its own, and a FIFO
     * opened for reading waits for a writer. */
    if (stat(path, &sb) != 0)
        return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "cannot open %s: %s", path,
                             strerror(errno));
    if (!S_ISREG(sb.st_mode))
        return not_regular(path, sb.st_mode, err, err_size);
    /* O_NONBLOCK in case the name was replaced by a FIFO since; then checked again on
     * what was opened. */
    fd = open(path, O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
    if (fd < 0)
        return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "cannot open %s: %s", path,
                             strerror(errno));
    if (fstat(fd, &sb) != 0) {
        int e = errno;
        close(fd);
        return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "cannot stat %s: %s", path,
                             strerror(e));
    }
    if (!S_ISREG(sb.st_mode)) {
        close(fd);
        return not_regular(path, sb.st_mode, err, err_size);
    }
    flags = fcntl(fd, F_GETFL);
    if (flags >= 0)
        (void)fcntl(fd, F_SETFL, flags & ~O_NONBLOCK);
    fp = fdopen(fd, "rb");
    if (!fp) {
        int e = errno;
        close(fd);
        return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "cannot open %s: %s", path,
                             strerror(e));
    }
    *size = (uint64_t)sb.st_size;
    *fp_out = fp;
    return STM_AIO_OK;
}

/* "4 GiB" for whole GiB, else the bytes. */
static void format_limit(char *buf, size_t size, uint64_t bytes)
{
    const uint64_t gib = (uint64_t)1 << 30;
    if (bytes >= gib && bytes % gib == 0)
        snprintf(buf, size, "%llu GiB", (unsigned long long)(bytes / gib));
    else
        snprintf(buf, size, "%llu bytes", (unsigned long long)bytes);
}

stm_aio_status stm_aio__too_large(const char *path, const char *what, uint64_t bytes,
                                  uint64_t max_bytes, char *err, size_t err_size)
{
    char limit[48];
    format_limit(limit, sizeof limit, max_bytes);
    return stm_aio__fail(STM_AIO_ERROR_UNSUPPORTED, err, err_size,
                         "%s is too large for %s: %llu bytes, the limit is %s", path, what,
                         (unsigned long long)bytes, limit);
}

/* Read a whole regular file of at most max_bytes into a malloc()ed, NUL-terminated
 * buffer. */
stm_aio_status stm_aio__read_whole_file(const char *path, uint64_t max_bytes, char **out,
                                        size_t *out_size, char *err, size_t err_size)
{
    FILE *fp;
    char *buf;
    uint64_t file_size;
    size_t size = 0, want;
    stm_aio_status st;
    *out = NULL;
    *out_size = 0;
    st = stm_aio__open_sized(path, &fp, &file_size, err, err_size);
    if (st != STM_AIO_OK)
        return st;
    if (file_size > max_bytes || file_size >= (uint64_t)((size_t)-1)) {
        fclose(fp);
        return stm_aio__too_large(path, "an OBJ file", file_size, max_bytes, err, err_size);
    }
    /* The size the file had when opened, and no more: memory is bounded by it even if
     * the file grows while it is read. */
    want = (size_t)file_size;
    buf = (char *)malloc(want + 1);
    if (!buf) {
        fclose(fp);
        return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size,
                             "%s: out of memory reading the file (%llu bytes)", path,
                             (unsigned long long)file_size);
    }
    while (size < want) {
        size_t got = fread(buf + size, 1, want - size, fp);
        size += got;
        if (got == 0) {
            if (ferror(fp)) {
                int e = errno;
                free(buf);
                fclose(fp);
                return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size,
                                     "cannot read %s: %s", path, strerror(e));
            }
            break; /* shorter than when opened */
        }
    }
    fclose(fp);
    buf[size] = '\0';
    *out = buf;
    *out_size = size;
    return STM_AIO_OK;
}

/* ---------------------------------------------------------------------------------
 * Temporary outputs
 * ------------------------------------------------------------------------------ */

void stm_aio__temporary_name(char *out, size_t size, const char *path, const void *salt,
                             unsigned attempt)
{
    struct timespec ts;
    uint64_t x;
    clock_gettime(CLOCK_REALTIME, &ts);
    /* The clock, the process, the caller's buffer (distinct among the live writers of
     * one process) and the attempt, stirred by a 64-bit mixer (MurmurHash3's final
     * step) so that close inputs give unrelated digits. */
    x = (uint64_t)ts.tv_nsec + ((uint64_t)ts.tv_sec << 32);
    x ^= (uint64_t)getpid() * 0x9E3779B97F4A7C15ull;
    x ^= (uint64_t)(uintptr_t)salt << 7;
    x += (uint64_t)attempt * 0xD6E8FEB86659FD93ull;
    x ^= x >> 33;
    x *= 0xFF51AFD7ED558CCDull;
    x ^= x >> 33;
    x *= 0xC4CEB9FE1A85EC53ull;
    x ^= x >> 33;
    snprintf(out, size, "%s.%08lx.partial", path, (unsigned long)(x & 0xFFFFFFFFu));
}

stm_aio_status stm_aio__create_temporary(const char *path, char **partial_out, FILE **fp_out,
                                         char *err, size_t err_size)
{
    struct stat sb;
    size_t size = strlen(path) + 32;
    char *partial;
    unsigned attempt;
    int fd = -1, e = 0;
    FILE *fp;
    *partial_out = NULL;
    *fp_out = NULL;
    /* The rename at the end would fail, after all the writing. */
    if (stat(path, &sb) == 0 && S_ISDIR(sb.st_mode))
        return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "cannot write %s: it is a "
                                                              "directory", path);
    partial = (char *)malloc(size);
    if (!partial)
        return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
    /* A name of this writer's own, created exclusively and never through a symbolic
     * link planted at that name; a name that exists is another writer's. */
    for (attempt = 0; attempt < 64; ++attempt) {
        stm_aio__temporary_name(partial, size, path, partial, attempt);
        fd = open(partial, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
        e = errno;
        if (fd >= 0 || e != EEXIST)
            break;
    }
    if (fd < 0) {
        stm_aio_status st = stm_aio__fail(STM_AIO_ERROR_IO, err, err_size,
                                          "cannot create %s: %s", partial, strerror(e));
        free(partial);
        return st;
    }
    fp = fdopen(fd, "wb");
    if (!fp) {
        e = errno;
        close(fd);
        unlink(partial);
        free(partial);
        return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "cannot create %s: %s", path,
                             strerror(e));
    }
    *partial_out = partial;
    *fp_out = fp;
    return STM_AIO_OK;
}

int stm_aio__start_writeback(FILE *fp, uint64_t from, uint64_t length)
{
    if (fflush(fp) != 0)
        return -1;
#if defined(__linux__) && defined(SYNC_FILE_RANGE_WRITE)
    /* Asks the kernel to start writing these pages to the disk and returns at once
     * (no wait, no metadata): the disk works while the caller computes the next
     * frames, and the fsync of close waits for what is left.  Best effort: a file
     * system that cannot (EINVAL, ESPIPE) is synced by close all the same. */
    (void)sync_file_range(fileno(fp), (off_t)from, (off_t)length, SYNC_FILE_RANGE_WRITE);
#else
    (void)from;
    (void)length;
#endif
    return 0;
}

int stm_aio__close_synced(FILE *fp)
{
    int bad = fflush(fp) != 0, e = bad ? errno : 0;
    /* EINVAL, EROFS: a file that cannot be synced (a special file system), not an
     * error of the data. */
    if (!bad && fsync(fileno(fp)) != 0 && errno != EINVAL && errno != EROFS) {
        bad = 1;
        e = errno;
    }
    if (fclose(fp) != 0 && !bad) {
        bad = 1;
        e = errno;
    }
    if (bad)
        errno = e;
    return bad ? -1 : 0;
}

void stm_aio__sync_folder_of(const char *path)
{
    const char *slash = strrchr(path, '/');
    char *folder;
    int fd;
    if (!slash) {
        folder = stm_aio__dup_string(".");
    } else {
        size_t n = slash == path ? 1 : (size_t)(slash - path);
        folder = (char *)malloc(n + 1);
        if (folder) {
            memcpy(folder, path, n);
            folder[n] = '\0';
        }
    }
    if (!folder)
        return;
    /* Best effort: a folder that cannot be opened or synced (some network file
     * systems) does not make the output any less complete. */
    fd = open(folder, O_RDONLY | O_CLOEXEC);
    if (fd >= 0) {
        (void)fsync(fd);
        close(fd);
    }
    free(folder);
}

stm_aio_status stm_aio__commit_temporary(FILE *fp, const char *partial, const char *path,
                                         char *err, size_t err_size)
{
    /* Synced before the rename, so that PATH never names a file whose bytes are not
     * all on disk; the folder after, so that the rename itself is. */
    if (stm_aio__close_synced(fp) != 0) {
        stm_aio_status st = stm_aio__fail(STM_AIO_ERROR_IO, err, err_size,
                                          "cannot write %s: %s", partial, strerror(errno));
        unlink(partial);
        return st;
    }
    if (rename(partial, path) != 0) {
        stm_aio_status st = stm_aio__fail(STM_AIO_ERROR_IO, err, err_size,
                                          "cannot rename %s to %s: %s", partial, path,
                                          strerror(errno));
        unlink(partial);
        return st;
    }
    stm_aio__sync_folder_of(path);
    return STM_AIO_OK;
}
