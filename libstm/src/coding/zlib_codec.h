/*
 * zlib_codec.h - the lossless stage of Section 4.4 (Eq. 6: X_bs = ZLib(X_bs~);
 * Eq. 7: its inverse), with allocations routed through the object's allocator.
 */
#ifndef STM_ZLIB_CODEC_H
#define STM_ZLIB_CODEC_H

#include "internal.h"

/* Incremental compression of several pieces into one zlib stream appended to `out`. */
typedef struct stm__deflater {
    void *stream;            /* z_stream, allocated through mem */
    const stm__mem *mem;
    stm__buf *out;
    uint64_t raw_size;
} stm__deflater;

stm_status stm__deflate_begin(stm__deflater *d, const stm__mem *mem, stm__buf *out,
                              int level, size_t expected_raw_size);
stm_status stm__deflate_piece(stm__deflater *d, const void *data, size_t size);
stm_status stm__deflate_end(stm__deflater *d);
/* Releases the stream (safe after end or after a failure). */
void stm__deflate_discard(stm__deflater *d);

/* One-shot compression of `size` bytes, appended to `out`. */
stm_status stm__deflate_all(const stm__mem *mem, stm__buf *out, const void *data,
                            size_t size, int level);

/* Inflates `src` into exactly `raw_size` bytes at `dst`; STM_ERROR_CORRUPT if the
 * stream is invalid or its length differs. */
stm_status stm__inflate_exact(const stm__mem *mem, const void *src, size_t src_size,
                              void *dst, size_t raw_size);

/* CRC32 (zlib polynomial) of a byte range, chained from `crc` (start with 0). */
uint32_t stm__crc32(uint32_t crc, const void *data, size_t size);

/* The largest inflated size a zlib stream of `size` bytes can have (1032:1 + slack). */
uint64_t stm__inflate_bound(uint64_t size);

#endif
