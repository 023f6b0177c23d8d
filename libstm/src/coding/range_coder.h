/*
 * range_coder.h - an adaptive binary range coder and, on top of it, an adaptive model
 * for signed 32-bit integers (one model per data column).
 *
 * The coder is the classic carry-propagating range coder (as in LZMA's rc): a 32-bit
 * range, a 64-bit low whose bit 32 is a pending carry, and a cached byte followed by a
 * run of 0xFF bytes that a carry may still change.  The range is renormalised by a
 * byte whenever it drops below 2^24.  Binary contexts hold P(bit == 0) in 12 bits and
 * move 1/32 of the way towards each coded bit.
 *
 * Stream layout: only the bytes that carry information.  The first byte of LZMA's
 * stream (always 0) is not written, and the flush writes only as many bytes of the
 * final interval (0 to 4) as are needed for the zero bytes the decoder feeds itself
 * past the end to land inside it.  The empty stream (finish right after init) is 0
 * bytes.  A decoder of a valid stream therefore reads at most STM__RC_SLACK bytes past
 * the end; more than that means the stream was truncated or corrupt.
 *
 * The encoder is deterministic and allocates only through its output buffer.  The
 * decoder never reads outside its input and never fails: garbage decodes to garbage
 * of the documented ranges, reported by stm__rc_dec_overrun() where it runs out.
 */
#ifndef STM_RANGE_CODER_H
#define STM_RANGE_CODER_H

#include "internal.h"

/* ---- Binary range coder ------------------------------------------------------- */

#define STM__RC_PROB_BITS 12 /* probabilities are 12-bit: P(bit==0) = p / 4096 */
#define STM__RC_PROB_INIT (1u << (STM__RC_PROB_BITS - 1))
#define STM__RC_MOVE 5 /* adaptation: a context moves 1/32 of the way towards each bit */
/* Zero bytes a decoder of a valid stream may feed itself past the end. */
#define STM__RC_SLACK 4

typedef uint16_t stm__rc_prob; /* one adaptive binary context, init STM__RC_PROB_INIT */

/* Sets every context of an array to STM__RC_PROB_INIT. */
void stm__rc_prob_init(stm__rc_prob *p, size_t count);

typedef struct stm__rc_enc {
    stm__buf *out;
    uint64_t low;        /* bits 0-31: low end of the interval; bit 32: carry */
    uint32_t range;
    uint8_t cache;       /* last byte that a carry may still increment */
    uint64_t cache_size; /* cache plus pending 0xFF bytes; 0 before the first byte */
    int failed;          /* an append to out failed; later bytes are dropped */
} stm__rc_enc;

/* Starts a stream appended to `out` (its current contents are kept). */
void stm__rc_enc_init(stm__rc_enc *e, stm__buf *out);
/* Codes `bit` (0 or nonzero) with the adaptive context *p, and updates *p. */
void stm__rc_enc_bit(stm__rc_enc *e, stm__rc_prob *p, int bit);
/* Codes `bit` with P(bit == 0) = q / 4096, q in [31, 4065] (the models that keep their
 * own state, counted_model.h); nothing is updated. */
void stm__rc_enc_bit_q(stm__rc_enc *e, uint32_t q, int bit);
/* Codes the low `nbits` bits of value (nbits in 0..32) as equiprobable bits, MSB first. */
void stm__rc_enc_direct(stm__rc_enc *e, uint32_t value, int nbits);
/* Flushes the stream; STM_ERROR_OUT_OF_MEMORY if any append failed (out then holds an
 * unusable stream).  Nothing more may be coded with e afterwards. */
stm_status stm__rc_enc_finish(stm__rc_enc *e);

typedef struct stm__rc_dec {
    const uint8_t *p, *end;
    uint32_t range, code;
    uint32_t overrun; /* zero bytes fed past the end (saturating) */
} stm__rc_dec;

/* Starts decoding the `size` bytes at data (data may be NULL when size is 0). */
void stm__rc_dec_init(stm__rc_dec *d, const uint8_t *data, size_t size);
/* Decodes one bit (0 or 1) with the adaptive context *p, and updates *p. */
int stm__rc_dec_bit(stm__rc_dec *d, stm__rc_prob *p);
/* Decodes nbits (0..32) equiprobable bits, MSB first. */
uint32_t stm__rc_dec_direct(stm__rc_dec *d, int nbits);
/* 1 if the decoder needed more bytes than the stream had beyond what the encoder's
 * flush guarantees (STM__RC_SLACK), i.e. the stream was corrupt or truncated. */
int stm__rc_dec_overrun(const stm__rc_dec *d);
/* The same, inline: a decoder that keeps its state in a local (in registers) would
 * have to store it for a call (stm__rc_dec_overrun is this). */
static inline int stm__rc_dec_overrun_fast(const stm__rc_dec *d)
{
    return d->overrun > STM__RC_SLACK;
}

/*
 * Inline decoding of one adaptive bit, for the decoders' inner loops (the functions
 * above do the same).  A context always holds a probability in [31, 4065] (the
 * adaptation below cannot leave it), and range >= 2^24 before a bit, so both
 * outcomes leave range >= (2^24 >> 12) * 31 > 2^16: one byte always renormalises, and
 * the `if` below is the `while` of the generic decoder.  The bit is returned by a
 * branch (for bits that steer the caller); stm__rc_dec_bit_data computes it without
 * one (for bits that are data), the same bit and the same state.
 */
static inline void stm__rc_dec_norm1(stm__rc_dec *d)
{
    if (d->range < (1u << 24)) {
        uint8_t byte = 0;
        if (d->p < d->end)
            byte = *d->p++;
        else if (d->overrun < UINT32_MAX)
            d->overrun++;
        d->range <<= 8;
        d->code = (d->code << 8) | byte;
    }
}

static inline int stm__rc_dec_bit_fast(stm__rc_dec *d, stm__rc_prob *p)
{
    const uint32_t q = *p;
    const uint32_t bound = (d->range >> STM__RC_PROB_BITS) * q;
    int bit;
    if (d->code < bound) {
        d->range = bound;
        *p = (stm__rc_prob)(q + (((1u << STM__RC_PROB_BITS) - q) >> STM__RC_MOVE));
        bit = 0;
    } else {
        d->code -= bound;
        d->range -= bound;
        *p = (stm__rc_prob)(q - (q >> STM__RC_MOVE));
        bit = 1;
    }
    stm__rc_dec_norm1(d);
    return bit;
}

/* The bit of stm__rc_enc_bit_q: q in [31, 4065], as a context's (same renormalisation). */
static inline int stm__rc_dec_bit_q(stm__rc_dec *d, uint32_t q)
{
    const uint32_t bound = (d->range >> STM__RC_PROB_BITS) * q;
    int bit;
    if (d->code < bound) {
        d->range = bound;
        bit = 0;
    } else {
        d->code -= bound;
        d->range -= bound;
        bit = 1;
    }
    stm__rc_dec_norm1(d);
    return bit;
}

/* stm__rc_dec_bit_q without a branch on the bit (as stm__rc_dec_bit_data below, for
 * the bits that are data: counted_model.h's sign and mantissa bits); the same bit and
 * the same state. */
static inline int stm__rc_dec_bit_q_data(stm__rc_dec *d, uint32_t q)
{
    const uint32_t bound = (d->range >> STM__RC_PROB_BITS) * q;
    const uint32_t one = 0u - (uint32_t)(d->code >= bound); /* all ones for a 1 */
    d->code -= bound & one;
    d->range = (bound & ~one) | ((d->range - bound) & one);
    stm__rc_dec_norm1(d);
    return (int)(one & 1u);
}

static inline int stm__rc_dec_bit_data(stm__rc_dec *d, stm__rc_prob *p)
{
    const uint32_t q = *p;
    const uint32_t bound = (d->range >> STM__RC_PROB_BITS) * q;
    const uint32_t one = 0u - (uint32_t)(d->code >= bound); /* all ones for a 1 */
    const uint32_t q0 = q + (((1u << STM__RC_PROB_BITS) - q) >> 5), q1 = q - (q >> STM__RC_MOVE);
    d->code -= bound & one;
    d->range = (bound & ~one) | ((d->range - bound) & one);
    *p = (stm__rc_prob)((q0 & ~one) | (q1 & one));
    stm__rc_dec_norm1(d);
    return (int)(one & 1u);
}

/* ---- Adaptive signed integers ------------------------------------------------- */

/*
 * Binarization of v: a zero flag; for v != 0 a sign; the magnitude m = |v| >= 1 as
 * its bit length class e = floor(log2 m) in 0..30 (unary: e ones then a zero, the
 * zero left out for e = 30; one context per position), then the e bits below the
 * leading one, MSB first: the first two adaptive (a context tree of 3 nodes per e, so
 * the second bit is conditioned on the first), the rest direct.
 *
 * ctx (0..STM__INT_CTX-1; larger values act as STM__INT_CTX-1) selects the context set
 * of the zero flag and of the class; the caller derives it from the magnitudes of
 * already coded neighbours.  Values lie in [-(2^31-1), 2^31-1]; INT32_MIN is never
 * passed (it is coded as -(2^31-1)).
 */
#define STM__INT_CTX 3
#define STM__INT_CLASSES 31 /* e = 0..30 */

typedef struct stm__int_model {
    stm__rc_prob zero[STM__INT_CTX];
    stm__rc_prob sign;
    stm__rc_prob cls[STM__INT_CTX][STM__INT_CLASSES - 1]; /* unary position i: e > i? */
    stm__rc_prob mant[STM__INT_CLASSES][3]; /* tree nodes 1, 2, 3 stored at 0, 1, 2 */
} stm__int_model;

void stm__int_model_init(stm__int_model *m);
void stm__rc_enc_int(stm__rc_enc *e, stm__int_model *m, unsigned ctx, int32_t v);
/* Never fails on garbage: returns a value in [-(2^31-1), 2^31-1]. */
int32_t stm__rc_dec_int(stm__rc_dec *d, stm__int_model *m, unsigned ctx);

/* nbits (0..32) equiprobable bits, MSB first, inline (stm__rc_dec_direct is this).
 * Branchless: code < 2 * range in a valid stream, so the subtraction wraps (top bit
 * set) exactly when the bit is 0; garbage only gives garbage bits. */
static inline uint32_t stm__rc_dec_direct_fast(stm__rc_dec *d, int nbits)
{
    uint32_t v = 0;
    while (nbits-- > 0) {
        uint32_t zero;
        d->range >>= 1;
        d->code -= d->range;
        zero = 0u - (d->code >> 31);
        d->code += d->range & zero;
        v = (v << 1) | (zero + 1u);
        stm__rc_dec_norm1(d); /* range >= 2^23 here: one byte is enough */
    }
    return v;
}

/* stm__rc_dec_int inline, for a decoder's inner loop that keeps *d in registers
 * across many integers (the coefficient columns of codec 3, payload_traj.c): the same
 * bits in the same order, so the same value and state (stm__rc_dec_int is this). */
static inline int32_t stm__rc_dec_int_fast(stm__rc_dec *d, stm__int_model *m, unsigned ctx)
{
    uint32_t mag;
    int negative, cls, node;
    ctx = ctx < STM__INT_CTX ? ctx : STM__INT_CTX - 1;
    if (!stm__rc_dec_bit_fast(d, &m->zero[ctx]))
        return 0;
    /* The sign and the mantissa bits without a branch: the least predictable. */
    negative = stm__rc_dec_bit_data(d, &m->sign);
    cls = 0;
    while (cls < STM__INT_CLASSES - 1 && stm__rc_dec_bit_fast(d, &m->cls[ctx][cls]))
        cls++;
    node = 1;
    if (cls > 0) {
        node = 2 + stm__rc_dec_bit_data(d, &m->mant[cls][0]);
        if (cls > 1)
            node = 2 * node + stm__rc_dec_bit_data(d, &m->mant[cls][node - 1]);
    }
    /* node now holds the leading one and the adaptive bits; cls <= 30, so mag fits in
     * 31 bits. */
    mag = (uint32_t)node;
    if (cls > 2)
        mag = (mag << (cls - 2)) | stm__rc_dec_direct_fast(d, cls - 2);
    return negative ? -(int32_t)mag : (int32_t)mag;
}
/* Estimated cost in bits of coding v in the model's current state (for encoder
 * decisions); the model is not updated. */
double stm__int_model_cost(const stm__int_model *m, unsigned ctx, int32_t v);

#endif /* STM_RANGE_CODER_H */
