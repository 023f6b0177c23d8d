/*
 * internal.h - helpers shared by the libstm sources; not installed.
 *
 * Everything here is prefixed stm__ (two underscores) and has hidden visibility: the
 * library is compiled with -fvisibility=hidden and only STM_API names are exported.
 */
#ifndef STM_INTERNAL_H
#define STM_INTERNAL_H

#define STM_BUILDING_LIBRARY 1
#include "stm.h"

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#define STM__DETAIL_SIZE 256

/* Allocator: a copy of the caller's hooks or malloc/free. */
typedef struct stm__mem {
    stm_allocator hooks;
} stm__mem;

void stm__mem_init(stm__mem *mem, const stm_allocator *allocator);
void *stm__alloc(const stm__mem *mem, size_t size);
/* Allocates count*size bytes; NULL on overflow or failure. */
void *stm__alloc_array(const stm__mem *mem, size_t count, size_t size);
void *stm__calloc_array(const stm__mem *mem, size_t count, size_t size);
void stm__free(const stm__mem *mem, void *ptr);

/* Overflow-checked size arithmetic: returns 0 on overflow. */
int stm__mul_size(size_t a, size_t b, size_t *out);
int stm__add_size(size_t a, size_t b, size_t *out);

/* Writes a formatted detail message into buf (STM__DETAIL_SIZE bytes) and returns
 * status, so that callers can write `return stm__fail(buf, STATUS, "...", ...)`. */
stm_status stm__fail(char *buf, stm_status status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* Little-endian byte access, independent of the host's byte order. */
static inline void stm__put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}
static inline void stm__put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}
static inline void stm__put_u64(uint8_t *p, uint64_t v)
{
    stm__put_u32(p, (uint32_t)v);
    stm__put_u32(p + 4, (uint32_t)(v >> 32));
}
static inline uint16_t stm__get_u16(const uint8_t *p)
{
    return (uint16_t)(p[0] | (p[1] << 8));
}
static inline uint32_t stm__get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}
static inline uint64_t stm__get_u64(const uint8_t *p)
{
    return (uint64_t)stm__get_u32(p) | ((uint64_t)stm__get_u32(p + 4) << 32);
}
static inline void stm__put_f32(uint8_t *p, float v)
{
    uint32_t u;
    memcpy(&u, &v, 4);
    stm__put_u32(p, u);
}
static inline float stm__get_f32(const uint8_t *p)
{
    uint32_t u = stm__get_u32(p);
    float v;
    memcpy(&v, &u, 4);
    return v;
}
static inline void stm__put_f64(uint8_t *p, double v)
{
    uint64_t u;
    memcpy(&u, &v, 8);
    stm__put_u64(p, u);
}
static inline double stm__get_f64(const uint8_t *p)
{
    uint64_t u = stm__get_u64(p);
    double v;
    memcpy(&v, &u, 8);
    return v;
}

/* 1 when the host stores floats little-endian, so arrays can be copied as bytes. */
int stm__host_is_little_endian(void);

/* Growable byte buffer. */
typedef struct stm__buf {
    uint8_t *data;
    size_t size;
    size_t capacity;
    const stm__mem *mem;
} stm__buf;

void stm__buf_init(stm__buf *b, const stm__mem *mem);
void stm__buf_free(stm__buf *b);
/* Ensure room for `extra` more bytes; 0 on allocation failure. */
int stm__buf_reserve(stm__buf *b, size_t extra);
/* Append bytes (returns a pointer to them inside the buffer, or NULL). */
uint8_t *stm__buf_append(stm__buf *b, const void *data, size_t size);
int stm__buf_put_u32(stm__buf *b, uint32_t v);
int stm__buf_put_u64(stm__buf *b, uint64_t v);
int stm__buf_put_f32(stm__buf *b, float v);
int stm__buf_put_f64(stm__buf *b, double v);

/* Bounds-checked reader over a byte range; any read past the end sets `bad`. */
typedef struct stm__cursor {
    const uint8_t *p;
    size_t left;
    int bad;
} stm__cursor;

static inline const uint8_t *stm__take(stm__cursor *c, size_t n)
{
    const uint8_t *p;
    if (c->bad || n > c->left) {
        c->bad = 1;
        return NULL;
    }
    p = c->p;
    c->p += n;
    c->left -= n;
    return p;
}
static inline uint32_t stm__take_u32(stm__cursor *c)
{
    const uint8_t *p = stm__take(c, 4);
    return p ? stm__get_u32(p) : 0;
}
static inline uint64_t stm__take_u64(stm__cursor *c)
{
    const uint8_t *p = stm__take(c, 8);
    return p ? stm__get_u64(p) : 0;
}
static inline double stm__take_f64(stm__cursor *c)
{
    const uint8_t *p = stm__take(c, 8);
    return p ? stm__get_f64(p) : 0.0;
}

/* A view of buffered frames, shared by the segmenters and every payload codec: frame t
 * (of tau) is frames + t * stride, 3 * num_vertices floats laid out x0 y0 z0 x1 ... */
typedef struct stm__frames_view {
    const float *frames;
    size_t stride;     /* floats between frames, >= 3V */
    uint32_t tau;
    uint32_t num_vertices;
} stm__frames_view;

#endif /* STM_INTERNAL_H */
