/*
 * fuzz_common.h - checks shared by the fuzz targets.  A failed check aborts, which
 * libFuzzer (and the regression driver's caller, ctest) reports as a crash.
 */
#ifndef STM_FUZZ_COMMON_H
#define STM_FUZZ_COMMON_H

#include "stm.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <zlib.h>

/* Widest stream whose frames are read back, and the most floats read per input:
 * keeps each input well under libFuzzer's default 2 GB RSS limit and fast. */
#define FUZZ_MAX_VERTICES (1u << 20)
#define FUZZ_MAX_FLOATS (1u << 22)

#define FUZZ_CHECK(cond)                                                                 \
    do {                                                                                 \
        if (!(cond)) {                                                                   \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond);     \
            abort();                                                                     \
        }                                                                                \
    } while (0)

/* A failure must be a documented status with a detail message. */
static inline void fuzz_check_failure(stm_status st, const char *detail)
{
    if (!(st == STM_ERROR_CORRUPT || st == STM_ERROR_TRUNCATED ||
          st == STM_ERROR_UNSUPPORTED || st == STM_ERROR_OUT_OF_MEMORY)) {
        fprintf(stderr, "unexpected status %d (%s): %s\n", (int)st, stm_status_string(st),
                detail);
        abort();
    }
    if (!detail || !detail[0]) {
        fprintf(stderr, "status %d (%s) without a detail message\n", (int)st,
                stm_status_string(st));
        abort();
    }
}

/* Rewrites every CRC of a .stm stream (docs/format.md) in place: the header's, each
 * chunk's header and body CRC as far as the chunks fit, and the trailer's.  Random
 * mutations almost never pass a CRC; on the repaired copy they reach the parsers
 * behind it (sizes, segment tables, labels, payloads). */
static inline uint32_t fuzz_get32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static inline void fuzz_put32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}
static inline void fuzz_fix_crcs(uint8_t *p, size_t size)
{
    uint64_t at, h;
    if (size < 48 || memcmp(p, "\x89STM\r\n\x1a\n", 8) != 0)
        return;
    h = fuzz_get32(p + 12);
    if (h < 48 || h > size)
        return;
    fuzz_put32(p + h - 4, (uint32_t)crc32(0, p, (uInt)(h - 4)));
    for (at = h; at + 24 <= size;) {
        uint64_t body = (uint64_t)fuzz_get32(p + at + 8) | (uint64_t)fuzz_get32(p + at + 12) << 32;
        int fits = body <= size - at - 24;
        if (fits)
            fuzz_put32(p + at + 16, (uint32_t)crc32(0, p + at + 24, (uInt)body));
        fuzz_put32(p + at + 20, (uint32_t)crc32(0, p + at, 20));
        if (!fits)
            break;
        at += 24 + body;
    }
    if (size >= 16 + 48 && memcmp(p + size - 4, "STME", 4) == 0)
        fuzz_put32(p + size - 8, (uint32_t)crc32(0, p + size - 16, 8));
}

/* Counting allocator: the decoder's memory must stay linear in the input's size, and
 * everything it allocates must be freed.  The rule (docs/robustness.md): a declared
 * size is believed up to 1032:1 (zlib's largest expansion; the connectivity coder's is
 * 1024:1), and decoding the connectivity takes a fixed multiple of what it declares:
 * the coder's edge lists 32 bytes per 4-byte point id (8x), the trajectory codec's
 * triangles, incidences, edges and predictor lists about 82 bytes per corner at their
 * peak (20x at 1024:1; 9.2x measured on seed-patho-cycle, the densest connectivity
 * the writer makes, 445:1).  Until 0.2 the rule said 2x and 8x, which such a polygon
 * broke (found by fuzz_decode in CI). */
typedef struct fuzz_counter {
    size_t live_blocks, live_bytes, peak_bytes, largest;
} fuzz_counter;

static inline void *fuzz_alloc(void *opaque, size_t size)
{
    fuzz_counter *c = (fuzz_counter *)opaque;
    unsigned char *p;
    if (size > (size_t)-1 - 16)
        return NULL;
    p = (unsigned char *)malloc(size + 16);
    if (!p)
        return NULL;
    memcpy(p, &size, sizeof(size));
    c->live_blocks++;
    c->live_bytes += size;
    if (c->live_bytes > c->peak_bytes)
        c->peak_bytes = c->live_bytes;
    if (size > c->largest)
        c->largest = size;
    return p + 16;
}

static inline void fuzz_free(void *opaque, void *ptr)
{
    fuzz_counter *c = (fuzz_counter *)opaque;
    size_t size;
    if (!ptr)
        return;
    memcpy(&size, (unsigned char *)ptr - 16, sizeof(size));
    c->live_blocks--;
    c->live_bytes -= size;
    free((unsigned char *)ptr - 16);
}

static inline stm_allocator fuzz_counting_allocator(fuzz_counter *c)
{
    stm_allocator a;
    memset(c, 0, sizeof(*c));
    a.alloc = fuzz_alloc;
    a.free = fuzz_free;
    a.opaque = c;
    return a;
}

/* After the decoder is freed: nothing left, and no more than the stream allows. */
static inline void fuzz_check_memory(const fuzz_counter *c, size_t input_size)
{
    const double expanded = 1032.0 * (double)input_size + 1024.0;
    if (c->live_blocks != 0 || c->live_bytes != 0) {
        fprintf(stderr, "leak: %zu blocks, %zu bytes\n", c->live_blocks, c->live_bytes);
        abort();
    }
    if ((double)c->largest > 8 * expanded + 65536 ||
        (double)c->peak_bytes > 32 * expanded + 262144) {
        fprintf(stderr, "input of %zu bytes: largest allocation %zu, peak %zu bytes\n",
                input_size, c->largest, c->peak_bytes);
        abort();
    }
}

/* The time rule (issue 19): decoding costs O(input + output) whatever the mesh, the
 * cells being output too (a file of a few KB may declare a million polygon corners:
 * the connectivity coder believes 1024:1), so the CPU time of one input stays within
 * 1 s, plus 50 us per input byte, plus 200 ns per float decoded, plus 4 us per
 * declared cell and point id (seed-patho-cycle spends 2.2 us per corner under ASan);
 * generous for a sanitizer build, far below what a quadratic decoder needs on crafted
 * connectivity (15 KB of repeated triangles took 2.7 s in 0.1). */
static inline void fuzz_check_time(clock_t start, size_t input_size, uint64_t floats,
                                   uint64_t cell_entries)
{
    double spent = (double)(clock() - start) / CLOCKS_PER_SEC;
    double allowed = 1.0 + 50e-6 * (double)input_size + 200e-9 * (double)floats +
                     4e-6 * (double)cell_entries;
    if (spent > allowed) {
        fprintf(stderr,
                "input of %zu bytes, %llu floats decoded, %llu cells and point ids: %.2f s "
                "of CPU, more than the %.2f s allowed\n",
                input_size, (unsigned long long)floats, (unsigned long long)cell_entries,
                spent, allowed);
        abort();
    }
}

#endif
