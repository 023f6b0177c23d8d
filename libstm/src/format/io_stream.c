/*
 * io_stream.c - byte sinks and sources (see io_stream.h).
 */
#include "format/io_stream.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

void stm__sink_init(stm__sink *s, const stm__mem *mem)
{
    memset(s, 0, sizeof(*s));
    s->mem = mem;
}

static char *dup_string(const stm__mem *mem, const char *a, const char *b)
{
    size_t la = strlen(a), lb = b ? strlen(b) : 0;
    char *p = (char *)stm__alloc(mem, la + lb + 1);
    if (!p)
        return NULL;
    memcpy(p, a, la);
    if (lb)
        memcpy(p + la, b, lb);
    p[la + lb] = 0;
    return p;
}

/* A name for the temporary file next to `path` that no other writer uses: PATH, then
 * ".", 8 hexadecimal digits and ".partial".  The digits mix the time, the process and
 * the sink's address, and `attempt` moves them on after a name turned out to exist. */
static void temporary_name(char *out, size_t size, const char *path, const stm__sink *s,
                           unsigned attempt)
{
    struct timespec t;
    uint64_t h;
    clock_gettime(CLOCK_REALTIME, &t);
    h = (uint64_t)t.tv_nsec ^ ((uint64_t)t.tv_sec << 30) ^ ((uint64_t)getpid() << 17) ^
        (uint64_t)(uintptr_t)s ^ ((uint64_t)attempt * 0x9E3779B97F4A7C15ull);
    /* splitmix64's finaliser, so that near inputs give unrelated names */
    h ^= h >> 30;
    h *= 0xBF58476D1CE4E5B9ull;
    h ^= h >> 27;
    h *= 0x94D049BB133111EBull;
    h ^= h >> 31;
    snprintf(out, size, "%s.%08x.partial", path, (unsigned)(h & 0xFFFFFFFFu));
}

static void release_paths(stm__sink *s)
{
    stm__free(s->mem, s->path);
    stm__free(s->mem, s->partial_path);
    s->path = s->partial_path = NULL;
}

stm_status stm__sink_open_file(stm__sink *s, const char *path, char *detail)
{
    struct stat info;
    size_t size = strlen(path) + 32;
    unsigned attempt;
    int fd = -1;
    /* The final rename would fail only after the whole sequence is encoded. */
    if (stat(path, &info) == 0 && S_ISDIR(info.st_mode))
        return stm__fail(detail, STM_ERROR_IO, "'%s' is a directory", path);
    s->path = dup_string(s->mem, path, NULL);
    s->partial_path = (char *)stm__alloc(s->mem, size);
    if (!s->path || !s->partial_path) {
        release_paths(s);
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory");
    }
    /* A name of our own, created exclusively: never a file another writer is writing,
     * never through a symbolic link planted at that name. */
    for (attempt = 0; attempt < 64; attempt++) {
        temporary_name(s->partial_path, size, path, s, attempt);
        fd = open(s->partial_path, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
        if (fd >= 0 || errno != EEXIST)
            break;
    }
    if (fd >= 0) {
        s->file = fdopen(fd, "wb");
        if (!s->file) {
            close(fd);
            remove(s->partial_path);
        }
    }
    if (!s->file) {
        stm_status st = stm__fail(detail, STM_ERROR_IO, "cannot create '%s': %s",
                                  s->partial_path, strerror(errno));
        release_paths(s);
        return st;
    }
    s->open = 1;
    return STM_OK;
}

void stm__sink_open_callback(stm__sink *s, stm_write_fn write, void *opaque)
{
    s->write = write;
    s->opaque = opaque;
    s->open = 1;
}

stm_status stm__sink_write(stm__sink *s, const void *data, size_t size, char *detail)
{
    if (!s->open)
        return stm__fail(detail, STM_ERROR_BAD_STATE, "no output is open");
    if (size == 0)
        return STM_OK;
    if (s->file) {
        if (fwrite(data, 1, size, s->file) != size)
            return stm__fail(detail, STM_ERROR_IO, "writing '%s' failed: %s",
                             s->partial_path, strerror(errno));
    } else if (s->write(s->opaque, data, size) != 0) {
        return stm__fail(detail, STM_ERROR_IO, "the write callback failed after %llu bytes",
                         (unsigned long long)s->written);
    }
    s->written += size;
    return STM_OK;
}

/* Makes the rename of a file in `path`'s folder durable (best effort: a folder that
 * cannot be opened or synced, as on some network file systems, is not an error). */
static void sync_folder(const char *path)
{
    const char *slash = strrchr(path, '/');
    char folder[4096];
    int fd;
    if (!slash)
        strcpy(folder, ".");
    else if (slash == path)
        strcpy(folder, "/");
    else if ((size_t)(slash - path) < sizeof(folder)) {
        memcpy(folder, path, (size_t)(slash - path));
        folder[slash - path] = 0;
    } else
        return;
    fd = open(folder, O_RDONLY | O_CLOEXEC);
    if (fd >= 0) {
        (void)fsync(fd);
        close(fd);
    }
}

stm_status stm__sink_commit(stm__sink *s, char *detail)
{
    stm_status st = STM_OK;
    if (!s->open)
        return stm__fail(detail, STM_ERROR_BAD_STATE, "no output is open");
    if (s->file) {
        /* Flushed and synced before the rename, so that the name PATH never holds a
         * file whose bytes are not all on disk. */
        int bad = fflush(s->file) != 0;
        bad |= fsync(fileno(s->file)) != 0 && errno != EINVAL && errno != EROFS;
        bad |= fclose(s->file) != 0;
        s->file = NULL;
        if (bad) {
            st = stm__fail(detail, STM_ERROR_IO, "closing '%s' failed: %s", s->partial_path,
                           strerror(errno));
            remove(s->partial_path);
        } else if (rename(s->partial_path, s->path) != 0) {
            st = stm__fail(detail, STM_ERROR_IO, "cannot rename '%s' to '%s': %s",
                           s->partial_path, s->path, strerror(errno));
            remove(s->partial_path);
        } else {
            sync_folder(s->path);
        }
        release_paths(s);
    }
    s->open = 0;
    return st;
}

void stm__sink_abort(stm__sink *s)
{
    if (s->file) {
        fclose(s->file);
        s->file = NULL;
        remove(s->partial_path);
    }
    release_paths(s);
    s->open = 0;
}

stm_status stm__source_open_file(stm__source *src, const char *path, char *detail)
{
    long long end;
    memset(src, 0, sizeof(*src));
    src->file = fopen(path, "rb");
    if (!src->file)
        return stm__fail(detail, STM_ERROR_IO, "cannot open '%s': %s", path, strerror(errno));
    if (fseeko(src->file, 0, SEEK_END) != 0 || (end = (long long)ftello(src->file)) < 0) {
        fclose(src->file);
        src->file = NULL;
        return stm__fail(detail, STM_ERROR_IO, "cannot seek in '%s'", path);
    }
    src->size = (uint64_t)end;
    return STM_OK;
}

void stm__source_open_memory(stm__source *src, const void *data, size_t size)
{
    memset(src, 0, sizeof(*src));
    src->data = (const uint8_t *)data;
    src->size = size;
}

void stm__source_close(stm__source *src)
{
    if (src->file)
        fclose(src->file);
    memset(src, 0, sizeof(*src));
}

stm_status stm__source_read(const stm__source *src, uint64_t offset, void *buf, size_t n,
                            char *detail)
{
    if (offset > src->size || n > src->size - offset)
        return stm__fail(detail, STM_ERROR_TRUNCATED,
                         "the stream ends at byte %llu, before %zu bytes at offset %llu",
                         (unsigned long long)src->size, n, (unsigned long long)offset);
    if (n == 0)
        return STM_OK;
    if (src->data) {
        memcpy(buf, src->data + offset, n);
        return STM_OK;
    }
    if (fseeko(src->file, (off_t)offset, SEEK_SET) != 0 || fread(buf, 1, n, src->file) != n)
        return stm__fail(detail, STM_ERROR_IO, "reading %zu bytes at offset %llu failed", n,
                         (unsigned long long)offset);
    return STM_OK;
}
