/*
 * pc2.c - POINTCACHE2 (.pc2, Blender / 3ds Max): a 32-byte little-endian header
 * (signature, version 1, points, start frame, sample rate, samples), then float32
 * x,y,z per point per sample.  The reader's opener and the streaming writer.
 */
#include "aio_internal.h"

#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

const unsigned char stm_aio__pc2_signature[12] = {'P', 'O', 'I', 'N', 'T', 'C',
                                                 'A', 'C', 'H', 'E', '2', 0};

/* ---------------------------------------------------------------------------------
 * Reading
 * ------------------------------------------------------------------------------ */

stm_aio_status stm_aio__open_pc2(stm_aio_reader *r, char *err, size_t err_size)
{
    unsigned char h[32];
    uint64_t size;
    int32_t version, points, samples;
    stm_aio_status st = stm_aio__open_sized(r->path, &r->fp, &size, err, err_size);
    if (st != STM_AIO_OK)
        return st;
    if (size < 32 || fread(h, 1, 32, r->fp) != 32)
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, err, err_size,
                             "%s: too short for a PC2 header (%llu bytes, need 32)",
                             r->path, (unsigned long long)size);
    if (memcmp(h, stm_aio__pc2_signature, 12) != 0)
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, err, err_size,
                             "%s: not a PC2 file (the signature is not \"POINTCACHE2\")",
                             r->path);
    version = as_int32(load_le32(h + 12));
    points = as_int32(load_le32(h + 16));
    r->pc2_start = bits_to_float(load_le32(h + 20));
    r->pc2_rate = bits_to_float(load_le32(h + 24));
    samples = as_int32(load_le32(h + 28));
    if (version != 1)
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, err, err_size,
                             "%s: unsupported PC2 version %ld (expected 1)", r->path,
                             (long)version);
    if (points <= 0)
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, err, err_size,
                             "%s: malformed PC2 header: point count %ld", r->path,
                             (long)points);
    if (samples < 0)
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, err, err_size,
                             "%s: malformed PC2 header: sample count %ld", r->path,
                             (long)samples);
    if (!isfinite(r->pc2_start) || !isfinite(r->pc2_rate))
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, err, err_size,
                             "%s: malformed PC2 header: non-finite start frame or "
                             "sample rate", r->path);
    st = stm_aio__check_data_size(r->path, "PC2", (uint64_t)samples, (uint32_t)points,
                                  (uint64_t)points * 12u, size - 32, size, err, err_size);
    if (st != STM_AIO_OK)
        return st;
    r->num_vertices = (uint32_t)points;
    r->num_frames = (uint64_t)samples;
    r->data_offset = 32;
    r->big_endian = 0;
    return STM_AIO_OK;
}

/* ---------------------------------------------------------------------------------
 * PC2 writer
 * ------------------------------------------------------------------------------ */

struct stm_aio_pc2_writer {
    FILE *fp;
    char *path;
    char *partial;
    uint32_t num_vertices;
    uint64_t num_frames;
    uint64_t written;
    int failed;
    unsigned char *buf;     /* one frame, little-endian (big-endian hosts; else NULL) */
    uint64_t offset;        /* bytes written so far, header included */
    uint64_t writeback_end; /* bytes handed to stm_aio__start_writeback */
};

/* The writer has the system write its bytes to the disk every WRITEBACK_BYTES, while
 * its caller decodes the next frames, instead of all of them in close's fsync: `stm
 * decode` to PC2 then waits for the disk only for the last of them (issue 18). */
#define WRITEBACK_BYTES ((uint64_t)1 << 20)

#if defined(__BYTE_ORDER__) && defined(__ORDER_LITTLE_ENDIAN__) &&                       \
    __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
#define PC2_HOST_IS_LE 1 /* the frames are written as they are in memory */
#else
#define PC2_HOST_IS_LE 0
#endif

static void pc2_writer_destroy(stm_aio_pc2_writer *w, int remove_partial)
{
    if (w->fp)
        fclose(w->fp);
    if (remove_partial && w->partial)
        unlink(w->partial);
    free(w->path);
    free(w->partial);
    free(w->buf);
    free(w);
}

void stm_aio_pc2_writer_abort(stm_aio_pc2_writer *w)
{
    if (w)
        pc2_writer_destroy(w, 1);
}

/* A header value the reader takes back: finite as the float32 the header stores. */
static int fits_float32(double x)
{
    return fabs(x) <= (double)FLT_MAX; /* false for NaN too */
}

stm_aio_status stm_aio_pc2_writer_open(stm_aio_pc2_writer **out, const char *path,
                                       uint32_t num_vertices, uint64_t num_frames,
                                       double start, double rate, char *err,
                                       size_t err_size)
{
    stm_aio_pc2_writer *w;
    unsigned char h[32];
    if (!out)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "out is NULL");
    *out = NULL;
    if (!path || !*path || num_vertices == 0)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "PC2 writer: empty path or no vertex");
    if (num_vertices > 0x7fffffffu || num_frames > 0x7fffffffu)
        return stm_aio__fail(STM_AIO_ERROR_UNSUPPORTED, err, err_size,
                             "PC2 cannot hold %lu vertices x %llu frames (int32 counts)",
                             (unsigned long)num_vertices, (unsigned long long)num_frames);
    /* The reader refuses a header whose start frame or sample rate is not finite. */
    if (!fits_float32(start) || !fits_float32(rate))
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "PC2 writer: the %s %g is not finite in float32, as a PC2 "
                             "header stores it",
                             fits_float32(start) ? "sample rate" : "start frame",
                             fits_float32(start) ? rate : start);
    if ((uint64_t)num_vertices * 12u > (uint64_t)((size_t)-1))
        return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size,
                             "frame too large");
    w = (stm_aio_pc2_writer *)calloc(1, sizeof *w);
    if (!w)
        return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
    w->path = stm_aio__dup_string(path);
    /* Only a big-endian host converts its frames; a little-endian one writes the
     * caller's as they are. */
    if (!PC2_HOST_IS_LE)
        w->buf = (unsigned char *)malloc((size_t)num_vertices * 12u);
    if (!w->path || (!PC2_HOST_IS_LE && !w->buf)) {
        pc2_writer_destroy(w, 0);
        return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
    }
    w->num_vertices = num_vertices;
    w->num_frames = num_frames;
    {
        stm_aio_status st = stm_aio__create_temporary(path, &w->partial, &w->fp, err,
                                                      err_size);
        if (st != STM_AIO_OK) {
            pc2_writer_destroy(w, 0);
            return st;
        }
    }
    memcpy(h, stm_aio__pc2_signature, 12);
    store_le32(h + 12, 1);
    store_le32(h + 16, num_vertices);
    store_le32(h + 20, float_to_bits((float)start));
    store_le32(h + 24, float_to_bits((float)rate));
    store_le32(h + 28, (uint32_t)num_frames);
    if (fwrite(h, 1, 32, w->fp) != 32) {
        stm_aio_status st = stm_aio__fail(STM_AIO_ERROR_IO, err, err_size,
                                          "cannot write %s: %s", w->partial,
                                          strerror(errno));
        pc2_writer_destroy(w, 1);
        return st;
    }
    w->offset = 32;
    *out = w;
    stm_aio__clear_err(err, err_size);
    return STM_AIO_OK;
}

stm_aio_status stm_aio_pc2_writer_write(stm_aio_pc2_writer *w, const float *xyz,
                                        size_t num_frames, char *err, size_t err_size)
{
    size_t f, i, n;
    if (!w || (!xyz && num_frames > 0))
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "PC2 writer: NULL writer or frames");
    if (w->failed)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "PC2 writer: an earlier write failed");
    if (num_frames > w->num_frames - w->written) {
        w->failed = 1;
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "PC2 writer: more frames than the %llu announced",
                             (unsigned long long)w->num_frames);
    }
    n = (size_t)w->num_vertices * 3;
    /* Every frame is checked before any is written, so a frame with a NaN leaves the
     * frames before it of this call unwritten too (the writer has failed either way,
     * and close removes its file). */
    for (f = 0; f < num_frames; ++f)
        if (stm_aio__check_finite_frame(xyz + f * n, w->num_vertices, w->written + f, err,
                                        err_size) != STM_AIO_OK) {
            w->failed = 1;
            return STM_AIO_ERROR_INVALID_ARGUMENT;
        }
    for (f = 0; f < num_frames; ++f) {
        const float *src = xyz + f * n;
        size_t count = n;
        const void *bytes = src;
        if (PC2_HOST_IS_LE) {
            count = n * (num_frames - f); /* the rest of the call at once */
        } else {
            for (i = 0; i < n; ++i)
                store_le32(w->buf + 4 * i, float_to_bits(src[i]));
            bytes = w->buf;
        }
        if (fwrite(bytes, 4, count, w->fp) != count) {
            w->failed = 1;
            return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "cannot write %s: %s",
                                 w->partial, strerror(errno));
        }
        w->offset += 4 * (uint64_t)count;
        w->written += count / n;
        f += count / n - 1;
    }
    if (w->offset - w->writeback_end >= WRITEBACK_BYTES) {
        if (stm_aio__start_writeback(w->fp, w->writeback_end,
                                     w->offset - w->writeback_end) != 0) {
            w->failed = 1;
            return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "cannot write %s: %s",
                                 w->partial, strerror(errno));
        }
        w->writeback_end = w->offset;
    }
    stm_aio__clear_err(err, err_size);
    return STM_AIO_OK;
}

stm_aio_status stm_aio_pc2_writer_close(stm_aio_pc2_writer *w, char *err, size_t err_size)
{
    stm_aio_status st = STM_AIO_OK;
    FILE *fp;
    if (!w)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "writer is NULL");
    if (w->failed) {
        st = stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                           "PC2 writer: an earlier write failed; %s removed", w->partial);
        pc2_writer_destroy(w, 1);
        return st;
    }
    if (w->written != w->num_frames) {
        st = stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                           "PC2 writer: %llu of the %llu announced frames written; %s "
                           "removed", (unsigned long long)w->written,
                           (unsigned long long)w->num_frames, w->partial);
        pc2_writer_destroy(w, 1);
        return st;
    }
    fp = w->fp;
    w->fp = NULL;
    st = stm_aio__commit_temporary(fp, w->partial, w->path, err, err_size);
    pc2_writer_destroy(w, 0); /* on failure, commit removed the temporary file */
    if (st != STM_AIO_OK)
        return st;
    stm_aio__clear_err(err, err_size);
    return STM_AIO_OK;
}

const char *stm_aio_pc2_writer_temporary_path(const stm_aio_pc2_writer *w)
{
    return w ? w->partial : NULL;
}
