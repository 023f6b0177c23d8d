/*
 * zlib_codec.c - zlib streams for the payloads (Section 4.4, Eq. 6-7), the labels and
 * the connectivity; CRC32 for the container.
 */
#include "coding/zlib_codec.h"

#include <limits.h>
#include <zlib.h>

static voidpf zalloc_hook(voidpf opaque, uInt items, uInt size)
{
    return stm__alloc_array((const stm__mem *)opaque, items, size);
}

static void zfree_hook(voidpf opaque, voidpf address)
{
    stm__free((const stm__mem *)opaque, address);
}

uint32_t stm__crc32(uint32_t crc, const void *data, size_t size)
{
    const Bytef *p = (const Bytef *)data;
    uLong c = crc;
    while (size > 0) {
        uInt n = size > UINT_MAX ? UINT_MAX : (uInt)size;
        c = crc32(c, p, n);
        p += n;
        size -= n;
    }
    return (uint32_t)c;
}

uint64_t stm__inflate_bound(uint64_t size)
{
    return size * 1032u + 1024u;
}

stm_status stm__deflate_begin(stm__deflater *d, const stm__mem *mem, stm__buf *out,
                              int level, size_t expected_raw_size)
{
    z_stream *zs = (z_stream *)stm__alloc(mem, sizeof(z_stream));
    d->stream = NULL;
    d->mem = mem;
    d->out = out;
    d->raw_size = 0;
    if (!zs)
        return STM_ERROR_OUT_OF_MEMORY;
    memset(zs, 0, sizeof(*zs));
    zs->zalloc = zalloc_hook;
    zs->zfree = zfree_hook;
    zs->opaque = (voidpf)mem;
    if (deflateInit(zs, level) != Z_OK) {
        stm__free(mem, zs);
        return STM_ERROR_OUT_OF_MEMORY;
    }
    d->stream = zs;
    /* Reserve the bound up front so that the usual case needs one allocation. */
    if (expected_raw_size && expected_raw_size < ULONG_MAX &&
        !stm__buf_reserve(out, deflateBound(zs, (uLong)expected_raw_size))) {
        stm__deflate_discard(d);
        return STM_ERROR_OUT_OF_MEMORY;
    }
    return STM_OK;
}

static stm_status run_deflate(stm__deflater *d, int flush)
{
    z_stream *zs = (z_stream *)d->stream;
    for (;;) {
        int rc;
        size_t room;
        if (d->out->capacity - d->out->size < 4096 && !stm__buf_reserve(d->out, 65536))
            return STM_ERROR_OUT_OF_MEMORY;
        room = d->out->capacity - d->out->size;
        if (room > UINT_MAX)
            room = UINT_MAX;
        zs->next_out = d->out->data + d->out->size;
        zs->avail_out = (uInt)room;
        rc = deflate(zs, flush);
        d->out->size += room - zs->avail_out;
        if (rc == Z_STREAM_END)
            return STM_OK;
        if (rc != Z_OK && rc != Z_BUF_ERROR)
            return STM_ERROR_OUT_OF_MEMORY;
        if (flush == Z_NO_FLUSH && zs->avail_in == 0)
            return STM_OK;
    }
}

stm_status stm__deflate_piece(stm__deflater *d, const void *data, size_t size)
{
    z_stream *zs = (z_stream *)d->stream;
    const Bytef *p = (const Bytef *)data;
    d->raw_size += size;
    while (size > 0) {
        stm_status st;
        uInt n = size > UINT_MAX / 2 ? UINT_MAX / 2 : (uInt)size;
        zs->next_in = (Bytef *)p;
        zs->avail_in = n;
        st = run_deflate(d, Z_NO_FLUSH);
        if (st != STM_OK)
            return st;
        p += n;
        size -= n;
    }
    return STM_OK;
}

stm_status stm__deflate_end(stm__deflater *d)
{
    z_stream *zs = (z_stream *)d->stream;
    stm_status st;
    zs->next_in = NULL;
    zs->avail_in = 0;
    st = run_deflate(d, Z_FINISH);
    stm__deflate_discard(d);
    return st;
}

void stm__deflate_discard(stm__deflater *d)
{
    if (d->stream) {
        deflateEnd((z_stream *)d->stream);
        stm__free(d->mem, d->stream);
        d->stream = NULL;
    }
}

stm_status stm__deflate_all(const stm__mem *mem, stm__buf *out, const void *data,
                            size_t size, int level)
{
    stm__deflater d;
    stm_status st = stm__deflate_begin(&d, mem, out, level, size);
    if (st != STM_OK)
        return st;
    st = stm__deflate_piece(&d, data, size);
    if (st != STM_OK) {
        stm__deflate_discard(&d);
        return st;
    }
    return stm__deflate_end(&d);
}

stm_status stm__inflate_exact(const stm__mem *mem, const void *src, size_t src_size,
                              void *dst, size_t raw_size)
{
    z_stream zs;
    int rc;
    const Bytef *in = (const Bytef *)src;
    Bytef *out = (Bytef *)dst;
    size_t in_left = src_size, out_left = raw_size;
    memset(&zs, 0, sizeof(zs));
    zs.zalloc = zalloc_hook;
    zs.zfree = zfree_hook;
    zs.opaque = (voidpf)mem;
    rc = inflateInit(&zs);
    if (rc == Z_MEM_ERROR)
        return STM_ERROR_OUT_OF_MEMORY;
    if (rc != Z_OK)
        return STM_ERROR_CORRUPT;
    for (;;) {
        uInt a_in = in_left > UINT_MAX ? UINT_MAX : (uInt)in_left;
        uInt a_out = out_left > UINT_MAX ? UINT_MAX : (uInt)out_left;
        /* One spare byte of output detects a stream longer than announced. */
        Bytef spare;
        if (a_out == 0) {
            zs.next_out = &spare;
            zs.avail_out = 1;
        } else {
            zs.next_out = out;
            zs.avail_out = a_out;
        }
        zs.next_in = (Bytef *)in;
        zs.avail_in = a_in;
        rc = inflate(&zs, Z_NO_FLUSH);
        if (a_out == 0) {
            if (zs.avail_out == 0) {
                rc = Z_DATA_ERROR; /* produced more than raw_size */
                break;
            }
        } else {
            out += a_out - zs.avail_out;
            out_left -= a_out - zs.avail_out;
        }
        in += a_in - zs.avail_in;
        in_left -= a_in - zs.avail_in;
        if (rc == Z_STREAM_END || rc == Z_MEM_ERROR || rc == Z_DATA_ERROR ||
            rc == Z_NEED_DICT || rc == Z_STREAM_ERROR)
            break;
        if (rc == Z_BUF_ERROR && in_left == 0)
            break;
    }
    inflateEnd(&zs);
    if (rc == Z_MEM_ERROR)
        return STM_ERROR_OUT_OF_MEMORY;
    if (rc != Z_STREAM_END || out_left != 0 || in_left != 0)
        return STM_ERROR_CORRUPT;
    return STM_OK;
}
