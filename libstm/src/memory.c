/*
 * memory.c - allocator hooks, size arithmetic, byte buffers and detail messages.
 */
#include "internal.h"

#include <stdio.h>
#include <stdlib.h>

static void *default_alloc(void *opaque, size_t size)
{
    (void)opaque;
    return malloc(size ? size : 1);
}

static void default_free(void *opaque, void *ptr)
{
    (void)opaque;
    free(ptr);
}

void stm__mem_init(stm__mem *mem, const stm_allocator *allocator)
{
    if (allocator && allocator->alloc && allocator->free) {
        mem->hooks = *allocator;
    } else {
        mem->hooks.alloc = default_alloc;
        mem->hooks.free = default_free;
        mem->hooks.opaque = NULL;
    }
}

void *stm__alloc(const stm__mem *mem, size_t size)
{
    return mem->hooks.alloc(mem->hooks.opaque, size ? size : 1);
}

int stm__mul_size(size_t a, size_t b, size_t *out)
{
    if (b != 0 && a > SIZE_MAX / b)
        return 0;
    *out = a * b;
    return 1;
}

int stm__add_size(size_t a, size_t b, size_t *out)
{
    if (a > SIZE_MAX - b)
        return 0;
    *out = a + b;
    return 1;
}

void *stm__alloc_array(const stm__mem *mem, size_t count, size_t size)
{
    size_t total;
    if (!stm__mul_size(count, size, &total))
        return NULL;
    return stm__alloc(mem, total);
}

void *stm__calloc_array(const stm__mem *mem, size_t count, size_t size)
{
    size_t total;
    void *p;
    if (!stm__mul_size(count, size, &total))
        return NULL;
    p = stm__alloc(mem, total);
    if (p)
        memset(p, 0, total);
    return p;
}

void stm__free(const stm__mem *mem, void *ptr)
{
    if (ptr)
        mem->hooks.free(mem->hooks.opaque, ptr);
}

stm_status stm__fail(char *buf, stm_status status, const char *fmt, ...)
{
    if (buf) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(buf, STM__DETAIL_SIZE, fmt, ap);
        va_end(ap);
    }
    return status;
}

int stm__host_is_little_endian(void)
{
    const uint32_t one = 1;
    uint8_t first;
    memcpy(&first, &one, 1);
    return first == 1;
}

void stm__buf_init(stm__buf *b, const stm__mem *mem)
{
    b->data = NULL;
    b->size = 0;
    b->capacity = 0;
    b->mem = mem;
}

void stm__buf_free(stm__buf *b)
{
    stm__free(b->mem, b->data);
    b->data = NULL;
    b->size = b->capacity = 0;
}

int stm__buf_reserve(stm__buf *b, size_t extra)
{
    size_t need, cap;
    uint8_t *p;
    if (!stm__add_size(b->size, extra, &need))
        return 0;
    if (need <= b->capacity)
        return 1;
    cap = b->capacity ? b->capacity : 256;
    while (cap < need) {
        if (cap > SIZE_MAX / 2) {
            cap = need;
            break;
        }
        cap *= 2;
    }
    p = (uint8_t *)stm__alloc(b->mem, cap);
    if (!p)
        return 0;
    if (b->size)
        memcpy(p, b->data, b->size);
    stm__free(b->mem, b->data);
    b->data = p;
    b->capacity = cap;
    return 1;
}

uint8_t *stm__buf_append(stm__buf *b, const void *data, size_t size)
{
    uint8_t *p;
    if (!stm__buf_reserve(b, size))
        return NULL;
    p = b->data + b->size;
    if (data && size)
        memcpy(p, data, size);
    b->size += size;
    return p;
}

int stm__buf_put_u32(stm__buf *b, uint32_t v)
{
    uint8_t *p = stm__buf_append(b, NULL, 4);
    if (!p)
        return 0;
    stm__put_u32(p, v);
    return 1;
}

int stm__buf_put_u64(stm__buf *b, uint64_t v)
{
    uint8_t *p = stm__buf_append(b, NULL, 8);
    if (!p)
        return 0;
    stm__put_u64(p, v);
    return 1;
}

int stm__buf_put_f32(stm__buf *b, float v)
{
    uint8_t *p = stm__buf_append(b, NULL, 4);
    if (!p)
        return 0;
    stm__put_f32(p, v);
    return 1;
}

int stm__buf_put_f64(stm__buf *b, double v)
{
    uint8_t *p = stm__buf_append(b, NULL, 8);
    if (!p)
        return 0;
    stm__put_f64(p, v);
    return 1;
}
