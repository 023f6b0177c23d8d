/*
 * mdd.c - MDD (LightWave / Blender): big-endian int32 frames, int32 points, float32
 * time per frame, then float32 x,y,z per point per frame.  The reader's opener and
 * the one-shot writer.
 */
#include "aio_internal.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* ---------------------------------------------------------------------------------
 * Reading
 * ------------------------------------------------------------------------------ */

stm_aio_status stm_aio__open_mdd(stm_aio_reader *r, char *err, size_t err_size)
{
    unsigned char h[8];
    uint64_t size, after_times, i;
    int32_t frames, points;
    unsigned char *tbuf;
    stm_aio_status st = stm_aio__open_sized(r->path, &r->fp, &size, err, err_size);
    if (st != STM_AIO_OK)
        return st;
    if (size < 8 || fread(h, 1, 8, r->fp) != 8)
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, err, err_size,
                             "%s: too short for an MDD header (%llu bytes, need 8)",
                             r->path, (unsigned long long)size);
    frames = as_int32(load_be32(h));
    points = as_int32(load_be32(h + 4));
    if (frames < 0)
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, err, err_size,
                             "%s: malformed MDD header: frame count %ld", r->path,
                             (long)frames);
    if (points <= 0)
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, err, err_size,
                             "%s: malformed MDD header: point count %ld", r->path,
                             (long)points);
    if ((uint64_t)frames * 4u > size - 8)
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, err, err_size,
                             "%s: truncated or malformed MDD: the header announces %ld "
                             "frames but the file (%llu bytes) cannot even hold their "
                             "times", r->path, (long)frames, (unsigned long long)size);
    after_times = size - 8 - (uint64_t)frames * 4u;
    st = stm_aio__check_data_size(r->path, "MDD", (uint64_t)frames, (uint32_t)points,
                                  (uint64_t)points * 12u, after_times, size, err,
                                  err_size);
    if (st != STM_AIO_OK)
        return st;
    r->mdd_times = (float *)malloc(frames > 0 ? (size_t)frames * sizeof(float) : 1);
    tbuf = (unsigned char *)r->mdd_times;
    if (!tbuf)
        return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size,
                             "%s: out of memory for the frame times", r->path);
    if (frames > 0 && fread(tbuf, 4, (size_t)frames, r->fp) != (size_t)frames)
        return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size,
                             "%s: cannot read the frame times", r->path);
    for (i = 0; i < (uint64_t)frames; ++i) {
        float t = bits_to_float(load_be32(tbuf + 4 * i));
        if (!isfinite(t))
            return stm_aio__fail(STM_AIO_ERROR_FORMAT, err, err_size,
                                 "%s: malformed MDD: the time of frame %llu is not "
                                 "finite", r->path, (unsigned long long)i);
        r->mdd_times[i] = t;
    }
    r->num_vertices = (uint32_t)points;
    r->num_frames = (uint64_t)frames;
    r->data_offset = 8 + (uint64_t)frames * 4u;
    r->big_endian = 1;
    return STM_AIO_OK;
}

/* ---------------------------------------------------------------------------------
 * Writer (one shot: the frame times come before every position)
 * ------------------------------------------------------------------------------ */

stm_aio_status stm_aio_write_mdd(const char *path, uint32_t num_vertices, uint64_t num_frames,
                                 const float *xyz, const float *times, char *err,
                                 size_t err_size)
{
    unsigned char *buf;
    char *partial = NULL;
    FILE *fp = NULL;
    size_t n = 3 * (size_t)num_vertices, i;
    uint64_t f;
    stm_aio_status st = STM_AIO_OK;
    if (!path || !*path || num_vertices == 0 || num_frames == 0 || !xyz)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "MDD writer: empty path, no vertex, no frame or no data");
    if (num_vertices > 0x7fffffffu || num_frames > 0x7fffffffu)
        return stm_aio__fail(STM_AIO_ERROR_UNSUPPORTED, err, err_size,
                             "MDD cannot hold %lu vertices x %llu frames (int32 counts)",
                             (unsigned long)num_vertices, (unsigned long long)num_frames);
    for (f = 0; f < num_frames; ++f) {
        if (times && !isfinite(times[f]))
            return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                                 "MDD writer: the time of frame %llu is not finite",
                                 (unsigned long long)f);
        if (stm_aio__check_finite_frame(xyz + f * n, num_vertices, f, err, err_size) !=
            STM_AIO_OK)
            return STM_AIO_ERROR_INVALID_ARGUMENT;
    }
    buf = (unsigned char *)malloc(n * 4 > 8 ? n * 4 : 8);
    if (!buf)
        return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
    st = stm_aio__create_temporary(path, &partial, &fp, err, err_size);
    if (st != STM_AIO_OK) {
        free(buf);
        return st;
    }
    store_be32(buf, (uint32_t)num_frames);
    store_be32(buf + 4, num_vertices);
    if (fwrite(buf, 1, 8, fp) != 8)
        st = STM_AIO_ERROR_IO;
    for (f = 0; st == STM_AIO_OK && f < num_frames; ++f) {
        store_be32(buf, float_to_bits(times ? times[f] : (float)f));
        if (fwrite(buf, 1, 4, fp) != 4)
            st = STM_AIO_ERROR_IO;
    }
    for (f = 0; st == STM_AIO_OK && f < num_frames; ++f) {
        const float *src = xyz + f * n;
        for (i = 0; i < n; ++i)
            store_be32(buf + 4 * i, float_to_bits(src[i]));
        if (fwrite(buf, 4, n, fp) != n)
            st = STM_AIO_ERROR_IO;
    }
    if (st == STM_AIO_OK) {
        st = stm_aio__commit_temporary(fp, partial, path, err, err_size);
    } else {
        stm_aio__fail(st, err, err_size, "cannot write %s: %s", partial, strerror(errno));
        fclose(fp);
        unlink(partial);
    }
    if (st == STM_AIO_OK)
        stm_aio__clear_err(err, err_size);
    free(partial);
    free(buf);
    return st;
}
