/*
 * reader.c - the streaming animation reader: guesses the format, opens it through the
 * opener of pc2.c, mdd.c or obj_sequence.c, and reads frames (PC2 and MDD data here,
 * as both are float32 triples that differ only in byte order).
 */
#include "aio_internal.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>

void stm_aio_reader_close(stm_aio_reader *r)
{
    size_t i;
    if (!r)
        return;
    if (r->fp)
        fclose(r->fp);
    free(r->mdd_times);
    for (i = 0; i < r->num_files; ++i)
        free(r->files[i]);
    free(r->files);
    stm_aio_mesh_free(&r->mesh);
    free(r->path);
    free(r);
}

/* ---------------------------------------------------------------------------------
 * Binary point caches (PC2, MDD): what their openers share
 * ------------------------------------------------------------------------------ */

/* Check that `data_bytes` holds exactly `frames` frames of `frame_bytes` bytes. */
stm_aio_status stm_aio__check_data_size(const char *path, const char *fmt_name,
                                        uint64_t frames, uint32_t points,
                                        uint64_t frame_bytes, uint64_t data_bytes,
                                        uint64_t file_size, char *err, size_t err_size)
{
    uint64_t complete = data_bytes / frame_bytes;
    if (complete < frames)
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, err, err_size,
                             "%s: truncated %s data (or a bad header): the header "
                             "announces %llu frames of %lu points (%.0f bytes of data) "
                             "but the file (%llu bytes) holds only %llu complete frames",
                             path, fmt_name, (unsigned long long)frames,
                             (unsigned long)points, (double)frames * (double)frame_bytes,
                             (unsigned long long)file_size, (unsigned long long)complete);
    if (data_bytes != frames * frame_bytes)
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, err, err_size,
                             "%s: malformed %s header: the file has %llu bytes after "
                             "the %llu announced frames of %lu points", path, fmt_name,
                             (unsigned long long)(data_bytes - frames * frame_bytes),
                             (unsigned long long)frames, (unsigned long)points);
    return STM_AIO_OK;
}

/* ---------------------------------------------------------------------------------
 * Opening
 * ------------------------------------------------------------------------------ */

static stm_aio_format guess_format(const char *path)
{
    struct stat sb;
    int exists = stat(path, &sb) == 0;
    if (exists && S_ISDIR(sb.st_mode))
        return STM_AIO_FORMAT_OBJ_SEQUENCE;
    if (stm_aio_ends_with_ci(path, ".pc2"))
        return STM_AIO_FORMAT_PC2;
    if (stm_aio_ends_with_ci(path, ".mdd"))
        return STM_AIO_FORMAT_MDD;
    if (stm_aio_ends_with_ci(path, ".obj") || (!exists && stm_aio__has_glob_chars(path)))
        return STM_AIO_FORMAT_OBJ_SEQUENCE;
    if (exists && S_ISREG(sb.st_mode)) {
        unsigned char sig[12];
        FILE *fp = fopen(path, "rb");
        int is_pc2 = 0;
        if (fp) {
            is_pc2 = fread(sig, 1, 12, fp) == 12 &&
                     memcmp(sig, stm_aio__pc2_signature, 12) == 0;
            fclose(fp);
        }
        if (is_pc2)
            return STM_AIO_FORMAT_PC2;
    }
    return STM_AIO_FORMAT_AUTO; /* unknown */
}

stm_aio_status stm_aio_reader_open(stm_aio_reader **out, const char *path,
                                   stm_aio_format format, char *err, size_t err_size)
{
    stm_aio_reader *r;
    stm_aio_status st;
    if (!out)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "out is NULL");
    *out = NULL;
    if (!path || !*path)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size, "empty path");
    if (format == STM_AIO_FORMAT_AUTO) {
        format = guess_format(path);
        if (format == STM_AIO_FORMAT_AUTO) {
            struct stat sb;
            if (stat(path, &sb) != 0)
                return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size,
                                     "cannot open %s: %s", path, strerror(errno));
            if (!S_ISREG(sb.st_mode))
                return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size,
                                     "%s is not a regular file (%s)", path,
                                     stm_aio__file_kind((unsigned long)sb.st_mode));
            return stm_aio__fail(STM_AIO_ERROR_FORMAT, err, err_size,
                                 "%s: unknown animation format (expected .pc2, .mdd, or "
                                 "a directory or glob of .obj frames)", path);
        }
    }
    if (format != STM_AIO_FORMAT_PC2 && format != STM_AIO_FORMAT_MDD &&
        format != STM_AIO_FORMAT_OBJ_SEQUENCE)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "unknown format %d", (int)format);
    r = (stm_aio_reader *)calloc(1, sizeof *r);
    if (!r || !(r->path = stm_aio__dup_string(path))) {
        free(r);
        return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
    }
    r->format = format;
    if (format == STM_AIO_FORMAT_PC2)
        st = stm_aio__open_pc2(r, err, err_size);
    else if (format == STM_AIO_FORMAT_MDD)
        st = stm_aio__open_mdd(r, err, err_size);
    else
        st = stm_aio__open_obj_sequence(r, err, err_size);
    if (st != STM_AIO_OK) {
        stm_aio_reader_close(r);
        return st;
    }
    if (st == STM_AIO_OK && r->fp &&
        fseeko(r->fp, (off_t)r->data_offset, SEEK_SET) != 0) {
        st = stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "cannot seek in %s: %s", path,
                           strerror(errno));
        stm_aio_reader_close(r);
        return st;
    }
    *out = r;
    stm_aio__clear_err(err, err_size);
    return STM_AIO_OK;
}

/* ---------------------------------------------------------------------------------
 * Accessors, seeking, reading
 * ------------------------------------------------------------------------------ */

stm_aio_format stm_aio_reader_format(const stm_aio_reader *r)
{
    return r ? r->format : STM_AIO_FORMAT_AUTO;
}

uint32_t stm_aio_reader_num_vertices(const stm_aio_reader *r)
{
    return r ? r->num_vertices : 0;
}

uint64_t stm_aio_reader_num_frames(const stm_aio_reader *r)
{
    return r ? r->num_frames : 0;
}

int stm_aio_reader_has_times(const stm_aio_reader *r)
{
    return r && (r->format == STM_AIO_FORMAT_PC2 || r->format == STM_AIO_FORMAT_MDD);
}

double stm_aio_reader_frame_time(const stm_aio_reader *r, uint64_t frame)
{
    if (!r || frame >= r->num_frames)
        return 0.0;
    if (r->format == STM_AIO_FORMAT_PC2)
        return (double)r->pc2_start + (double)frame * (double)r->pc2_rate;
    if (r->format == STM_AIO_FORMAT_MDD)
        return (double)r->mdd_times[frame];
    return (double)frame;
}

int stm_aio_reader_pc2_timing(const stm_aio_reader *r, float *start, float *rate)
{
    int is_pc2 = r && r->format == STM_AIO_FORMAT_PC2;
    if (start)
        *start = is_pc2 ? r->pc2_start : 0.0f;
    if (rate)
        *rate = is_pc2 ? r->pc2_rate : 0.0f;
    return is_pc2;
}

const stm_aio_mesh *stm_aio_reader_mesh(const stm_aio_reader *r)
{
    return r && r->format == STM_AIO_FORMAT_OBJ_SEQUENCE ? &r->mesh : NULL;
}

size_t stm_aio_reader_num_files(const stm_aio_reader *r)
{
    if (!r)
        return 0;
    return r->format == STM_AIO_FORMAT_OBJ_SEQUENCE ? r->num_files : 1;
}

const char *stm_aio_reader_file(const stm_aio_reader *r, size_t index)
{
    if (!r || index >= stm_aio_reader_num_files(r))
        return NULL;
    return r->format == STM_AIO_FORMAT_OBJ_SEQUENCE ? r->files[index] : r->path;
}

uint64_t stm_aio_reader_tell(const stm_aio_reader *r)
{
    return r ? r->next : 0;
}

stm_aio_status stm_aio_reader_seek(stm_aio_reader *r, uint64_t frame, char *err,
                                   size_t err_size)
{
    if (!r)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "reader is NULL");
    if (frame > r->num_frames)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "frame %llu is beyond the %llu frames of %s",
                             (unsigned long long)frame, (unsigned long long)r->num_frames,
                             r->path);
    if (r->fp) {
        uint64_t off = r->data_offset + frame * (uint64_t)r->num_vertices * 12u;
        if (fseeko(r->fp, (off_t)off, SEEK_SET) != 0)
            return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "cannot seek in %s: %s",
                                 r->path, strerror(errno));
    }
    r->next = frame;
    stm_aio__clear_err(err, err_size);
    return STM_AIO_OK;
}

/* Read `count` (> 0, <= the frames left) frames of a PC2 or MDD file into xyz. */
static stm_aio_status read_cache_frames(stm_aio_reader *r, float *xyz, size_t count,
                                        char *err, size_t err_size)
{
    size_t n = (size_t)r->num_vertices * 3, i;
    unsigned char *bytes = (unsigned char *)xyz;
    size_t got = fread(bytes, 4 * n, count, r->fp);
    if (got != count)
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, err, err_size,
                             "%s: cannot read frame %llu (the file is shorter than its "
                             "header says; was it changed while reading?)",
                             r->path, (unsigned long long)(r->next + got));
    /* Decode in place: each float is read from its own 4 bytes before they are
     * overwritten. */
    for (i = 0; i < count * n; ++i) {
        uint32_t u = r->big_endian ? load_be32(bytes + 4 * i) : load_le32(bytes + 4 * i);
        float f = bits_to_float(u);
        if (!isfinite(f)) {
            size_t in_frame = i % n;
            return stm_aio__fail(STM_AIO_ERROR_FORMAT, err, err_size,
                                 "%s: frame %llu, vertex %lu: non-finite %s coordinate "
                                 "(%s)",
                                 r->path, (unsigned long long)(r->next + i / n),
                                 (unsigned long)(in_frame / 3),
                                 stm_aio__axis_name(in_frame % 3),
                                 isnan(f) ? "NaN" : "Inf");
        }
        xyz[i] = f;
    }
    r->next += count;
    return STM_AIO_OK;
}

stm_aio_status stm_aio_reader_read(stm_aio_reader *r, float *xyz, size_t max_frames,
                                   size_t *frames_read, char *err, size_t err_size)
{
    uint64_t left;
    size_t count;
    stm_aio_status st;
    if (frames_read)
        *frames_read = 0;
    if (!r || (!xyz && max_frames > 0))
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "stm_aio_reader_read: NULL reader or buffer");
    left = r->num_frames - r->next;
    count = left < (uint64_t)max_frames ? (size_t)left : max_frames;
    if (count == 0) {
        stm_aio__clear_err(err, err_size);
        return STM_AIO_OK;
    }
    if (r->format == STM_AIO_FORMAT_OBJ_SEQUENCE)
        st = stm_aio__read_obj_frames(r, xyz, count, err, err_size);
    else
        st = read_cache_frames(r, xyz, count, err, err_size);
    if (st != STM_AIO_OK)
        return st;
    if (frames_read)
        *frames_read = count;
    stm_aio__clear_err(err, err_size);
    return STM_AIO_OK;
}
