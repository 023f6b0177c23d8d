/*
 * range_coder.c - the adaptive binary range coder and the signed integer model of
 * range_coder.h.
 *
 * Encoder invariant: the code value lies in [low, low + range) where low is read as
 * the bytes already written, the cached byte, cache_size - 1 bytes 0xFF and then the
 * 32-bit window of low.  Adding to low can carry out of the window (bit 32); the carry
 * then increments the cached byte and turns the pending 0xFF bytes into 0x00, which is
 * why they are held back until a byte that cannot overflow arrives.
 *
 * Leaving out LZMA's leading 0 byte: every interval is nested in the initial one,
 * [0, 2^32 - 1) in units of the first window, so no carry can ever reach past the
 * first byte written; the first byte therefore simply becomes the cache.
 */
#include "coding/range_coder.h"

#include <math.h>

#define RC_TOP (1u << 24)
#define RC_ONE (1u << STM__RC_PROB_BITS) /* probability 1.0 */
#define RC_MOVE STM__RC_MOVE

void stm__rc_prob_init(stm__rc_prob *p, size_t count)
{
    size_t i;
    for (i = 0; i < count; i++)
        p[i] = (stm__rc_prob)STM__RC_PROB_INIT;
}

/* ---- Encoder ------------------------------------------------------------------ */

static void rc_put(stm__rc_enc *e, uint8_t byte)
{
    stm__buf *b = e->out;
    if (e->failed)
        return;
    if (b->size < b->capacity)
        b->data[b->size++] = byte;
    else if (!stm__buf_append(b, &byte, 1))
        e->failed = 1;
}

static void rc_shift_low(stm__rc_enc *e)
{
    if (e->cache_size == 0) {
        /* The first byte: no carry can reach it (see the top of the file). */
        e->cache = (uint8_t)(e->low >> 24);
        e->cache_size = 1;
    } else if ((uint32_t)e->low < 0xFF000000u || (e->low >> 32) != 0) {
        uint8_t carry = (uint8_t)(e->low >> 32);
        rc_put(e, (uint8_t)(e->cache + carry));
        for (; e->cache_size > 1; e->cache_size--)
            rc_put(e, (uint8_t)(0xFFu + carry));
        e->cache = (uint8_t)(e->low >> 24);
        e->cache_size = 1;
    } else {
        e->cache_size++; /* top byte 0xFF without carry: it may still overflow */
    }
    e->low = (e->low & 0x00FFFFFFu) << 8;
}

static inline void rc_enc_bit(stm__rc_enc *e, stm__rc_prob *p, int bit)
{
    uint32_t bound = (e->range >> STM__RC_PROB_BITS) * *p;
    if (!bit) {
        e->range = bound;
        *p = (stm__rc_prob)(*p + ((RC_ONE - *p) >> RC_MOVE));
    } else {
        e->low += bound;
        e->range -= bound;
        *p = (stm__rc_prob)(*p - (*p >> RC_MOVE));
    }
    while (e->range < RC_TOP) {
        e->range <<= 8;
        rc_shift_low(e);
    }
}

static inline void rc_enc_direct(stm__rc_enc *e, uint32_t value, int nbits)
{
    while (nbits > 0) {
        nbits--;
        e->range >>= 1;
        e->low += e->range & (0u - ((value >> nbits) & 1u));
        while (e->range < RC_TOP) {
            e->range <<= 8;
            rc_shift_low(e);
        }
    }
}

void stm__rc_enc_init(stm__rc_enc *e, stm__buf *out)
{
    e->out = out;
    e->low = 0;
    e->range = 0xFFFFFFFFu;
    e->cache = 0;
    e->cache_size = 0;
    e->failed = 0;
}

void stm__rc_enc_bit(stm__rc_enc *e, stm__rc_prob *p, int bit)
{
    rc_enc_bit(e, p, bit);
}

void stm__rc_enc_bit_q(stm__rc_enc *e, uint32_t q, int bit)
{
    uint32_t bound = (e->range >> STM__RC_PROB_BITS) * q;
    if (!bit) {
        e->range = bound;
    } else {
        e->low += bound;
        e->range -= bound;
    }
    while (e->range < RC_TOP) {
        e->range <<= 8;
        rc_shift_low(e);
    }
}

void stm__rc_enc_direct(stm__rc_enc *e, uint32_t value, int nbits)
{
    if (nbits > 32)
        nbits = 32;
    rc_enc_direct(e, value, nbits);
}

stm_status stm__rc_enc_finish(stm__rc_enc *e)
{
    /* Choose the value in [low, low + range) with the most trailing zero bytes in the
     * window; only its first k window bytes are written, the decoder supplies the
     * zeros.  k = 4 (the value low itself) always works. */
    uint64_t end = e->low + e->range;
    int k, i;
    for (k = 0; k < 4; k++) {
        uint64_t g = (uint64_t)1 << (32 - 8 * k);
        uint64_t v = (e->low + g - 1) & ~(g - 1);
        if (v < end) {
            e->low = v;
            break;
        }
    }
    /* k shifts move the chosen bytes into the cache; one more (window now 0, so the
     * pending bytes cannot change any more) writes them all. */
    for (i = 0; i <= k; i++)
        rc_shift_low(e);
    e->range = 0xFFFFFFFFu;
    return e->failed ? STM_ERROR_OUT_OF_MEMORY : STM_OK;
}

/* ---- Decoder ------------------------------------------------------------------ */

static inline uint8_t rc_next(stm__rc_dec *d)
{
    if (d->p < d->end)
        return *d->p++;
    if (d->overrun < UINT32_MAX)
        d->overrun++;
    return 0;
}

/* One adaptive bit: the header's inline decoder (one byte always renormalises after a
 * bit, range_coder.h says why), so that there is one definition of the bit. */
static inline int rc_dec_bit(stm__rc_dec *d, stm__rc_prob *p)
{
    return stm__rc_dec_bit_fast(d, p);
}

static inline uint32_t rc_dec_direct(stm__rc_dec *d, int nbits)
{
    return stm__rc_dec_direct_fast(d, nbits);
}

void stm__rc_dec_init(stm__rc_dec *d, const uint8_t *data, size_t size)
{
    int i;
    d->p = data;
    d->end = data ? data + size : data;
    d->range = 0xFFFFFFFFu;
    d->code = 0;
    d->overrun = 0;
    for (i = 0; i < 4; i++)
        d->code = (d->code << 8) | rc_next(d);
}

int stm__rc_dec_bit(stm__rc_dec *d, stm__rc_prob *p)
{
    return rc_dec_bit(d, p);
}

uint32_t stm__rc_dec_direct(stm__rc_dec *d, int nbits)
{
    if (nbits > 32)
        nbits = 32;
    return rc_dec_direct(d, nbits);
}

int stm__rc_dec_overrun(const stm__rc_dec *d)
{
    return stm__rc_dec_overrun_fast(d);
}

/* ---- Signed integers ---------------------------------------------------------- */

void stm__int_model_init(stm__int_model *m)
{
    stm__rc_prob_init(m->zero, STM__INT_CTX);
    m->sign = (stm__rc_prob)STM__RC_PROB_INIT;
    stm__rc_prob_init(&m->cls[0][0], sizeof m->cls / sizeof m->cls[0][0]);
    stm__rc_prob_init(&m->mant[0][0], sizeof m->mant / sizeof m->mant[0][0]);
}

static unsigned int_ctx(unsigned ctx)
{
    return ctx < STM__INT_CTX ? ctx : STM__INT_CTX - 1;
}

/* |v| as unsigned, INT32_MIN taken as -(2^31-1). */
static uint32_t int_magnitude(int32_t v)
{
    if (v == INT32_MIN)
        return 0x7FFFFFFFu;
    return v < 0 ? (uint32_t)-v : (uint32_t)v;
}

static int bit_class(uint32_t m) /* floor(log2 m), m >= 1 */
{
    int e = 0;
    while (m >> (e + 1))
        e++;
    return e;
}

void stm__rc_enc_int(stm__rc_enc *e, stm__int_model *m, unsigned ctx, int32_t v)
{
    uint32_t mag;
    int cls, i, node;
    ctx = int_ctx(ctx);
    if (v == 0) {
        rc_enc_bit(e, &m->zero[ctx], 0);
        return;
    }
    rc_enc_bit(e, &m->zero[ctx], 1);
    rc_enc_bit(e, &m->sign, v < 0);
    mag = int_magnitude(v);
    cls = bit_class(mag);
    for (i = 0; i < STM__INT_CLASSES - 1; i++) {
        rc_enc_bit(e, &m->cls[ctx][i], cls > i);
        if (cls == i)
            break;
    }
    /* The bits below the leading one: two through the context tree, then direct. */
    node = 1;
    for (i = cls - 1; i >= 0 && i >= cls - 2; i--) {
        int bit = (int)((mag >> i) & 1u);
        rc_enc_bit(e, &m->mant[cls][node - 1], bit);
        node = 2 * node + bit;
    }
    if (cls > 2)
        rc_enc_direct(e, mag, cls - 2);
}

int32_t stm__rc_dec_int(stm__rc_dec *d, stm__int_model *m, unsigned ctx)
{
    /* The decoder's state is held in a local copy (registers) and written back once;
     * the bits are those of stm__rc_dec_bit and rc_dec_direct, in the same order
     * (range_coder.h's inline decoder, the one definition). */
    stm__rc_dec s = *d;
    const int32_t v = stm__rc_dec_int_fast(&s, m, ctx);
    *d = s;
    return v;
}

/* Cost in bits of coding `bit` with context p. */
static double bit_cost(stm__rc_prob p, int bit)
{
    unsigned q = bit ? RC_ONE - p : p;
    return (double)STM__RC_PROB_BITS - log2((double)q);
}

double stm__int_model_cost(const stm__int_model *m, unsigned ctx, int32_t v)
{
    uint32_t mag;
    int cls, i, node;
    double bits;
    ctx = int_ctx(ctx);
    if (v == 0)
        return bit_cost(m->zero[ctx], 0);
    bits = bit_cost(m->zero[ctx], 1) + bit_cost(m->sign, v < 0);
    mag = int_magnitude(v);
    cls = bit_class(mag);
    for (i = 0; i < STM__INT_CLASSES - 1; i++) {
        bits += bit_cost(m->cls[ctx][i], cls > i);
        if (cls == i)
            break;
    }
    node = 1;
    for (i = cls - 1; i >= 0 && i >= cls - 2; i--) {
        int bit = (int)((mag >> i) & 1u);
        bits += bit_cost(m->mant[cls][node - 1], bit);
        node = 2 * node + bit;
    }
    if (cls > 2)
        bits += cls - 2;
    return bits;
}
