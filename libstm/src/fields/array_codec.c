/*
 * array_codec.c - one block of array values: symbols, prediction, range coding
 * (array_codec.h says what each step is; docs/format.md has the block's bytes).
 */
#include "fields/array_codec.h"

#include <math.h>

enum { MODE_EXACT = 0, MODE_GRID = 1 };
enum { PRED_NONE = 0, PRED_TUPLE = 1, PRED_FRAME = 2, PRED_LORENZO = 3, NUM_PREDICTORS = 4 };

#define GRID_MAX 1125899906842624.0 /* 2^50: the largest |g| of a bounded value */
#define ESCAPE_CLASS 63             /* a residual class only exact blocks can reach */

/* ---- values and symbols ---- */

static int is_float(stm_dtype d)
{
    return d == STM_DTYPE_FLOAT32 || d == STM_DTYPE_FLOAT64;
}

/* The element at index k, as its 64-bit pattern: integers sign- or zero-extended,
 * floats as their raw bits. */
static uint64_t load_bits(stm_dtype d, const void *values, size_t k)
{
    const uint8_t *p = (const uint8_t *)values;
    switch (d) {
    case STM_DTYPE_INT8: return (uint64_t)(int64_t)((const int8_t *)p)[k];
    case STM_DTYPE_UINT8: return p[k];
    case STM_DTYPE_INT16: { int16_t v; memcpy(&v, p + 2 * k, 2); return (uint64_t)(int64_t)v; }
    case STM_DTYPE_UINT16: { uint16_t v; memcpy(&v, p + 2 * k, 2); return v; }
    case STM_DTYPE_INT32: { int32_t v; memcpy(&v, p + 4 * k, 4); return (uint64_t)(int64_t)v; }
    case STM_DTYPE_UINT32:
    case STM_DTYPE_FLOAT32: { uint32_t v; memcpy(&v, p + 4 * k, 4); return v; }
    default: { uint64_t v; memcpy(&v, p + 8 * k, 8); return v; }
    }
}

static void store_bits(stm_dtype d, void *values, size_t k, uint64_t bits)
{
    uint8_t *p = (uint8_t *)values;
    switch (d) {
    case STM_DTYPE_INT8:
    case STM_DTYPE_UINT8: p[k] = (uint8_t)bits; break;
    case STM_DTYPE_INT16:
    case STM_DTYPE_UINT16: { uint16_t v = (uint16_t)bits; memcpy(p + 2 * k, &v, 2); break; }
    case STM_DTYPE_INT32:
    case STM_DTYPE_UINT32:
    case STM_DTYPE_FLOAT32: { uint32_t v = (uint32_t)bits; memcpy(p + 4 * k, &v, 4); break; }
    default: memcpy(p + 8 * k, &bits, 8); break;
    }
}

static double bits_to_double(stm_dtype d, uint64_t bits)
{
    if (d == STM_DTYPE_FLOAT32) {
        uint32_t u = (uint32_t)bits;
        float f;
        memcpy(&f, &u, 4);
        return (double)f;
    } else {
        double x;
        memcpy(&x, &bits, 8);
        return x;
    }
}

/* Float bits to an ordered integer and back (exact mode). */
static uint64_t order_float(stm_dtype d, uint64_t bits)
{
    if (d == STM_DTYPE_FLOAT32) {
        uint32_t u = (uint32_t)bits;
        return (u & 0x80000000u) ? (uint32_t)~u : (u | 0x80000000u);
    }
    return (bits >> 63) ? ~bits : (bits | ((uint64_t)1 << 63));
}

static uint64_t unorder_float(stm_dtype d, uint64_t s)
{
    if (d == STM_DTYPE_FLOAT32) {
        uint32_t u = (uint32_t)s;
        return (u & 0x80000000u) ? (u & 0x7FFFFFFFu) : (uint32_t)~u;
    }
    return (s >> 63) ? (s & ~((uint64_t)1 << 63)) : ~s;
}

/* The grid index of x: a function of x alone, so that the decoder computes the same
 * one for an escaped value from its stored bits. */
static int64_t grid_index(double x, double step)
{
    double q;
    if (!isfinite(x))
        return 0;
    q = x / step;
    if (!(fabs(q) <= GRID_MAX))
        return 0;
    return (int64_t)llround(q);
}

/* The decoded value of grid index g in the dtype, as its bits. */
static uint64_t grid_bits(stm_dtype d, int64_t g, double step)
{
    double x = (double)g * step;
    if (d == STM_DTYPE_FLOAT32) {
        float f = (float)x;
        uint32_t u;
        memcpy(&u, &f, 4);
        return u;
    } else {
        uint64_t u;
        memcpy(&u, &x, 8);
        return u;
    }
}

/* ---- prediction ---- */

/* The prediction of tuple i's component from the previous frame's symbols (prev, or
 * NULL in a block's first frame) and the current frame's previous tuple (cur_prev,
 * valid when i > 0; prev_prev is the previous frame's at i - 1). */
static uint64_t predict(unsigned predictor, int has_prev_frame, uint64_t i, uint64_t prev,
                        uint64_t cur_prev, uint64_t prev_prev)
{
    switch (predictor) {
    case PRED_TUPLE:
        return i ? cur_prev : 0;
    case PRED_FRAME:
        return has_prev_frame ? prev : (i ? cur_prev : 0);
    case PRED_LORENZO:
        if (has_prev_frame)
            return i ? prev + cur_prev - prev_prev : prev;
        return i ? cur_prev : 0;
    default:
        return 0;
    }
}

/* ---- the residual model ---- */

static void model_init(stm__array_model *m)
{
    stm__rc_prob_init(m->zero, 3);
    stm__rc_prob_init(&m->sign, 1);
    stm__rc_prob_init(&m->cls[0][0], 3 * 64);
    stm__rc_prob_init(&m->mant[0][0], 64 * 3);
}

static unsigned bit_class(uint64_t m) /* floor(log2 m), m >= 1 */
{
    unsigned e = 0;
    while (m >>= 1)
        e++;
    return e;
}

static unsigned next_ctx(unsigned zero, unsigned e)
{
    return zero ? 0 : (e < 3 ? 1 : 2);
}

/* Codes residual r; escape codes the escape mark instead (class 63, no mantissa). */
static void enc_residual(stm__rc_enc *e, stm__array_model *m, unsigned *ctx, uint64_t r,
                         int escape)
{
    unsigned cls, node = 1, b;
    uint64_t mag;
    int neg;
    if (!escape && r == 0) {
        stm__rc_enc_bit(e, &m->zero[*ctx], 1);
        *ctx = 0;
        return;
    }
    stm__rc_enc_bit(e, &m->zero[*ctx], 0);
    neg = !escape && (r >> 63);
    mag = neg ? (uint64_t)0 - r : r;
    stm__rc_enc_bit(e, &m->sign, neg);
    cls = escape ? ESCAPE_CLASS : bit_class(mag);
    for (b = 6; b-- > 0;) {
        int bit = (int)((cls >> b) & 1u);
        stm__rc_enc_bit(e, &m->cls[*ctx][node], bit);
        node = 2 * node + (unsigned)bit;
    }
    *ctx = next_ctx(0, cls);
    if (escape)
        return;
    if (cls >= 1) {
        int b1 = (int)((mag >> (cls - 1)) & 1u);
        stm__rc_enc_bit(e, &m->mant[cls][0], b1);
        if (cls >= 2) {
            int rest = (int)cls - 2;
            stm__rc_enc_bit(e, &m->mant[cls][1 + b1], (int)((mag >> (cls - 2)) & 1u));
            if (rest > 32) {
                stm__rc_enc_direct(e, (uint32_t)(mag >> 32) & ((1u << (rest - 32)) - 1u),
                                   rest - 32);
                rest = 32;
            }
            if (rest > 0)
                stm__rc_enc_direct(e, (uint32_t)mag & (rest == 32 ? 0xFFFFFFFFu
                                                                   : ((1u << rest) - 1u)),
                                   rest);
        }
    }
}

/* Decodes a residual; *escape is set for the escape mark. */
static uint64_t dec_residual(stm__rc_dec *d, stm__array_model *m, unsigned *ctx, int grid,
                             int *escape)
{
    unsigned cls = 0, node = 1, b;
    uint64_t mag;
    int neg;
    *escape = 0;
    if (stm__rc_dec_bit(d, &m->zero[*ctx])) {
        *ctx = 0;
        return 0;
    }
    neg = stm__rc_dec_bit(d, &m->sign);
    for (b = 0; b < 6; b++) {
        int bit = stm__rc_dec_bit(d, &m->cls[*ctx][node]);
        node = 2 * node + (unsigned)bit;
        cls = 2 * cls + (unsigned)bit;
    }
    *ctx = next_ctx(0, cls);
    if (grid && cls == ESCAPE_CLASS) {
        *escape = 1;
        return 0;
    }
    mag = (uint64_t)1 << cls;
    if (cls >= 1) {
        int b1 = stm__rc_dec_bit(d, &m->mant[cls][0]);
        mag |= (uint64_t)b1 << (cls - 1);
        if (cls >= 2) {
            int rest = (int)cls - 2;
            mag |= (uint64_t)stm__rc_dec_bit(d, &m->mant[cls][1 + b1]) << (cls - 2);
            if (rest > 32) {
                mag |= (uint64_t)stm__rc_dec_direct(d, rest - 32) << 32;
                rest = 32;
            }
            if (rest > 0)
                mag |= stm__rc_dec_direct(d, rest);
        }
    }
    return neg ? (uint64_t)0 - mag : mag;
}

/* ---- encoding ---- */

/* The symbol of element k (exact or grid mode), and for the grid whether it escapes. */
static uint64_t symbol(const stm__array_shape *s, const void *values, size_t k, int mode,
                       double step, double bound, int *escape)
{
    uint64_t bits = load_bits(s->dtype, values, k);
    *escape = 0;
    if (mode == MODE_EXACT)
        return is_float(s->dtype) ? order_float(s->dtype, bits) : bits;
    {
        double x = bits_to_double(s->dtype, bits);
        int64_t g = grid_index(x, step);
        if (!isfinite(x) || !(fabs(x / step) <= GRID_MAX) ||
            !(fabs(bits_to_double(s->dtype, grid_bits(s->dtype, g, step)) - x) <= bound))
            *escape = 1;
        return (uint64_t)g;
    }
}

/* Estimated bits of every predictor over the block, to choose one. */
static stm_status choose_predictor(const stm__mem *mem, const stm__array_shape *s,
                                   const void *values, int mode, double step, double bound,
                                   unsigned *best)
{
    size_t row = (size_t)s->num_tuples * s->components, i;
    uint64_t *prev = (uint64_t *)stm__alloc_array(mem, row ? row : 1, sizeof(uint64_t));
    double cost[NUM_PREDICTORS] = {0, 0, 0, 0};
    uint32_t f, c, p;
    if (!prev)
        return STM_ERROR_OUT_OF_MEMORY;
    for (f = 0; f < s->num_frames; f++) {
        for (c = 0; c < s->components; c++) {
            uint64_t cur_prev = 0, prev_prev = 0;
            for (i = 0; i < s->num_tuples; i++) {
                size_t k = i * s->components + c;
                int escape;
                uint64_t sym = symbol(s, values, (size_t)f * row + k, mode, step, bound,
                                      &escape);
                for (p = 0; p < NUM_PREDICTORS; p++) {
                    uint64_t r = sym - predict(p, f > 0, i, prev[k], cur_prev, prev_prev);
                    uint64_t mag = (r >> 63) ? (uint64_t)0 - r : r;
                    cost[p] += r == 0 ? 0.2 : 8.0 + bit_class(mag);
                }
                prev_prev = f > 0 ? prev[k] : 0;
                cur_prev = sym;
                prev[k] = sym;
            }
        }
    }
    stm__free(mem, prev);
    *best = PRED_NONE;
    for (p = 1; p < NUM_PREDICTORS; p++)
        if (cost[p] < cost[*best])
            *best = p;
    return STM_OK;
}

stm_status stm__array_encode(const stm__mem *mem, const stm__array_shape *shape,
                             const void *values, double bound, stm__buf *out,
                             stm__array_figures *fig, char *detail)
{
    size_t row = (size_t)shape->num_tuples * shape->components, i, start = out->size;
    int mode = (bound > 0 && is_float(shape->dtype)) ? MODE_GRID : MODE_EXACT;
    /* Just under twice the bound, so that rounding the product rarely escapes. */
    double step = mode == MODE_GRID ? 2.0 * bound * (1.0 - 1.0 / 1048576.0) : 0.0;
    unsigned predictor, ctx[STM_ARRAY_MAX_COMPONENTS];
    stm__array_model *model;
    uint64_t *prev;
    uint8_t header[STM__ARRAY_BLOCK_HEADER];
    stm__rc_enc rc;
    uint32_t f, c;
    stm_status st;
    memset(fig, 0, sizeof(*fig));
    st = choose_predictor(mem, shape, values, mode, step, bound, &predictor);
    if (st != STM_OK)
        return stm__fail(detail, st, "out of memory (array block)");
    memset(header, 0, sizeof(header));
    header[0] = (uint8_t)predictor;
    header[1] = (uint8_t)mode;
    stm__put_f64(header + 8, step);
    if (!stm__buf_append(out, header, sizeof(header)))
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (array block)");
    model = (stm__array_model *)stm__alloc_array(mem, shape->components, sizeof(*model));
    prev = (uint64_t *)stm__alloc_array(mem, row ? row : 1, sizeof(uint64_t));
    if (!model || !prev) {
        stm__free(mem, model);
        stm__free(mem, prev);
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (array block)");
    }
    for (c = 0; c < shape->components; c++) {
        model_init(&model[c]);
        ctx[c] = 0;
    }
    stm__rc_enc_init(&rc, out);
    for (f = 0; f < shape->num_frames; f++) {
        for (c = 0; c < shape->components; c++) {
            uint64_t cur_prev = 0, prev_prev = 0;
            for (i = 0; i < shape->num_tuples; i++) {
                size_t k = i * shape->components + c;
                size_t at = (size_t)f * row + k;
                int escape;
                uint64_t sym = symbol(shape, values, at, mode, step, bound, &escape);
                uint64_t pred = predict(predictor, f > 0, i, prev[k], cur_prev, prev_prev);
                enc_residual(&rc, &model[c], &ctx[c], sym - pred, escape);
                if (escape) {
                    uint64_t bits = load_bits(shape->dtype, values, at);
                    if (shape->dtype == STM_DTYPE_FLOAT64)
                        stm__rc_enc_direct(&rc, (uint32_t)(bits >> 32), 32);
                    stm__rc_enc_direct(&rc, (uint32_t)bits, 32);
                    fig->exact_values++;
                }
                prev_prev = f > 0 ? prev[k] : 0;
                cur_prev = sym;
                prev[k] = sym;
            }
        }
    }
    stm__free(mem, model);
    stm__free(mem, prev);
    st = stm__rc_enc_finish(&rc);
    if (st != STM_OK)
        return stm__fail(detail, st, "out of memory (array block)");

    /* Decode it again, as a reader will, and compare every value. */
    {
        stm__array_cursor cur;
        size_t bytes = row * stm_dtype_size(shape->dtype);
        uint8_t *frame = (uint8_t *)stm__alloc(mem, bytes ? bytes : 1);
        if (!frame)
            return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (array block)");
        st = stm__array_cursor_start(&cur, mem, shape, out->data + start, out->size - start,
                                     detail);
        for (f = 0; st == STM_OK && f < shape->num_frames; f++) {
            st = stm__array_cursor_next(&cur, frame, detail);
            for (i = 0; st == STM_OK && i < row; i++) {
                size_t at = (size_t)f * row + i;
                uint64_t a = load_bits(shape->dtype, values, at);
                uint64_t b = load_bits(shape->dtype, frame, i);
                if (mode == MODE_EXACT) {
                    if (a != b)
                        fig->mismatch = 1;
                } else {
                    double x = bits_to_double(shape->dtype, a);
                    double y = bits_to_double(shape->dtype, b);
                    if (isfinite(x)) {
                        double err = fabs(y - x);
                        if (!(err <= bound))
                            fig->mismatch = 1;
                        if (err > fig->max_error)
                            fig->max_error = err;
                        fig->sse += err * err;
                    } else if (a != b) {
                        fig->mismatch = 1;
                    }
                }
            }
        }
        stm__array_cursor_free(&cur);
        stm__free(mem, frame);
        if (st == STM_ERROR_CORRUPT)
            return stm__fail(detail, STM_ERROR_NUMERIC,
                             "internal error: an array block does not decode");
        return st;
    }
}

/* ---- decoding ---- */

stm_status stm__array_cursor_start(stm__array_cursor *c, const stm__mem *mem,
                                   const stm__array_shape *shape, const uint8_t *block,
                                   size_t size, char *detail)
{
    size_t row;
    double values;
    uint32_t k;
    memset(c, 0, sizeof(*c));
    c->mem = mem;
    c->shape = *shape;
    if (size < STM__ARRAY_BLOCK_HEADER)
        return stm__fail(detail, STM_ERROR_CORRUPT, "an array block is cut short");
    c->predictor = block[0];
    c->mode = block[1];
    c->step = stm__get_f64(block + 8);
    if (c->predictor >= NUM_PREDICTORS || c->mode > MODE_GRID || block[2] || block[3] ||
        stm__get_u32(block + 4) ||
        (c->mode == MODE_GRID ? !(is_float(shape->dtype) && isfinite(c->step) && c->step > 0)
                              : c->step != 0))
        return stm__fail(detail, STM_ERROR_CORRUPT, "an array block's header is invalid");
    values = (double)shape->num_tuples * shape->components * shape->num_frames;
    if (values > 1024.0 * (double)(size - STM__ARRAY_BLOCK_HEADER) + 4096.0)
        return stm__fail(detail, STM_ERROR_CORRUPT,
                         "an array block of %zu bytes cannot hold %.0f values", size, values);
    row = (size_t)shape->num_tuples * shape->components;
    c->prev = (uint64_t *)stm__calloc_array(mem, row ? row : 1, sizeof(uint64_t));
    if (!c->prev)
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (array values)");
    for (k = 0; k < shape->components; k++)
        model_init(&c->model[k]);
    stm__rc_dec_init(&c->rc, block + STM__ARRAY_BLOCK_HEADER, size - STM__ARRAY_BLOCK_HEADER);
    return STM_OK;
}

stm_status stm__array_cursor_next(stm__array_cursor *c, void *out, char *detail)
{
    const stm__array_shape *s = &c->shape;
    int has_prev = c->next_frame > 0, grid = c->mode == MODE_GRID;
    uint64_t i;
    uint32_t k;
    if (c->next_frame >= s->num_frames)
        return stm__fail(detail, STM_ERROR_CORRUPT, "internal error: past an array block");
    for (k = 0; k < s->components; k++) {
        uint64_t cur_prev = 0, prev_prev = 0;
        for (i = 0; i < s->num_tuples; i++) {
            size_t at = (size_t)i * s->components + k;
            int escape;
            uint64_t pred = predict(c->predictor, has_prev, i, c->prev[at], cur_prev, prev_prev);
            uint64_t r = dec_residual(&c->rc, &c->model[k], &c->ctx[k], grid, &escape);
            uint64_t sym, bits;
            if (escape) {
                bits = 0;
                if (s->dtype == STM_DTYPE_FLOAT64)
                    bits = (uint64_t)stm__rc_dec_direct(&c->rc, 32) << 32;
                bits |= stm__rc_dec_direct(&c->rc, 32);
                sym = (uint64_t)grid_index(bits_to_double(s->dtype, bits), c->step);
            } else {
                sym = pred + r;
                if (grid) {
                    /* A valid block's indices lie within 2^50; garbage is clamped so
                     * that the product stays finite and defined. */
                    int64_t g = (int64_t)sym;
                    if (g > (int64_t)GRID_MAX || g < -(int64_t)GRID_MAX)
                        g = 0;
                    sym = (uint64_t)g;
                    bits = grid_bits(s->dtype, g, c->step);
                } else {
                    bits = is_float(s->dtype) ? unorder_float(s->dtype, sym) : sym;
                }
            }
            if (out)
                store_bits(s->dtype, out, at, bits);
            prev_prev = has_prev ? c->prev[at] : 0;
            cur_prev = sym;
            c->prev[at] = sym;
        }
    }
    c->next_frame++;
    if (stm__rc_dec_overrun(&c->rc))
        return stm__fail(detail, STM_ERROR_CORRUPT, "an array block runs out before its end");
    return STM_OK;
}

void stm__array_cursor_free(stm__array_cursor *c)
{
    stm__free(c->mem, c->prev);
    c->prev = NULL;
}
