/*
 * bench_util.h - helpers shared by the benchmarks (not part of libstm): clocks, the
 * median of repeated timings, and an in-memory write callback for the encoder.
 * Header-only, static functions: each benchmark is one translation unit.
 */
#ifndef STM_BENCH_UTIL_H
#define STM_BENCH_UTIL_H

#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Wall clock, seconds. */
static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* Median of n values (sorts v). */
static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof(double), cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* Growable buffer for stm_encoder_open_callback. */
typedef struct membuf {
    unsigned char *data;
    size_t size, cap;
} membuf;

static int membuf_write(void *opaque, const void *data, size_t size)
{
    membuf *m = (membuf *)opaque;
    if (m->size + size > m->cap) {
        size_t cap = m->cap ? m->cap : 1 << 20;
        unsigned char *p;
        while (cap < m->size + size)
            cap *= 2;
        p = (unsigned char *)realloc(m->data, cap);
        if (!p)
            return 1;
        m->data = p;
        m->cap = cap;
    }
    memcpy(m->data + m->size, data, size);
    m->size += size;
    return 0;
}

#endif
