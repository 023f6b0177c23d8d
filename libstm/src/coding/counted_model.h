/*
 * counted_model.h - the counted two-rate model for signed integers: codec 3's model 1
 * (format 1.8, docs/format.md "Codec 3 payload"; the measurements behind it are in
 * bench/prototypes/coef_model/README.md).
 *
 * The binarization is range_coder.h's (a zero flag, a sign, the bit-length class in
 * unary, two adaptive bits below the leading one, the rest direct); what differs is
 * the probability of each binary decision.  A context holds two estimates of
 * P(bit == 0) in 16 bits and the count n of bits it has seen (at most 127).  After each
 * bit both move towards it by a rate of 1/(n + 1.5) (so the first bits of a context
 * count as much as a running mean would give them) that never falls below 1/16 for
 * the fast estimate and 1/128 for the slow one; a bit is coded with their mean.  A
 * context that has seen few bits therefore learns fast, where range_coder.h's fixed
 * 1/32 needs tens of bits to leave 1/2, and an old one follows both recent and long
 * statistics.  The sign has contexts of its own (from a neighbour's sign, which the
 * caller gives), where range_coder.h's model has one.  codec 3 keeps one such model for
 * a group's coefficient columns and one for its mean and basis sequences, carried from
 * column to column, where model 0 started every column and every sequence afresh.
 *
 * Every operation of coding is integer arithmetic on fixed tables: the decoder's bits
 * are the encoder's on every machine.  Only the encoder's cost estimates
 * (stm__cint_cost_update) use log2, which steers its choices, never a coded bit.
 */
#ifndef STM_COUNTED_MODEL_H
#define STM_COUNTED_MODEL_H

#include "coding/range_coder.h"

/* Contexts of the zero flag and of the class, and of the sign (larger values act as
 * the last). */
#define STM__CINT_CTX 5
#define STM__CINT_SIGN_CTX 3

typedef struct stm__cint_ctx {
    uint16_t fast, slow; /* P(bit == 0) in 1/65536, both in [1, 65535] */
    /* The 12-bit probability the next bit is coded with, clamp((fast + slow) >> 5,
     * 31, 4065), kept by the update: the decoder's next bit of this context then loads
     * it ready instead of waiting for an add, a shift and two clamps (a context is
     * often used again a few bits later: the zero flag, the first classes). */
    uint16_t q;
    uint8_t n; /* bits seen, at most STM__CINT_COUNT_MAX */
} stm__cint_ctx;

#define STM__CINT_COUNT_MAX 127

typedef struct stm__cint_model {
    stm__cint_ctx zero[STM__CINT_CTX];
    stm__cint_ctx sign[STM__CINT_SIGN_CTX];
    stm__cint_ctx cls[STM__CINT_CTX][STM__INT_CLASSES - 1]; /* unary position i: e > i? */
    stm__cint_ctx mant[STM__INT_CLASSES][3];                /* tree nodes 1, 2, 3 */
} stm__cint_model;

/* The rates of a context that has seen n bits, in 1/65536: with r = the rate
 * 1/(n + 1.5) = round(131072 / (2n + 3)), fast = max(r, 1/16) and slow = max(r, 1/128),
 * n = 0..127 (counted_model.c; a table rather than two max operations per bit). */
typedef struct stm__cint_rates {
    uint16_t fast, slow;
} stm__cint_rates;
extern const stm__cint_rates stm__cint_rate[STM__CINT_COUNT_MAX + 1];
#define STM__CINT_FAST_FLOOR 4096u /* 1/16 */
#define STM__CINT_SLOW_FLOOR 512u  /* 1/128 */

/* The probability a context codes with: the mean of its estimates in 12 bits, within
 * the coder's [31, 4065] (the update keeps it in c->q). */
static inline uint32_t stm__cint_q(const stm__cint_ctx *c)
{
    return c->q;
}

static inline uint16_t stm__cint_q_of(uint32_t fast, uint32_t slow)
{
    const uint32_t q = (fast + slow) >> 5;
    return (uint16_t)(q < 31 ? 31 : (q > 4065 ? 4065 : q));
}

/* Both estimates move towards the bit; (65536 - p) r < 2^32 and r < 65536 keep them
 * in [1, 65535].  For the bits that steer the decoder (a branch decides them anyway,
 * and each arm then holds its own update). */
static inline void stm__cint_update(stm__cint_ctx *c, int bit)
{
    const stm__cint_rates r = stm__cint_rate[c->n];
    uint32_t f = c->fast, s = c->slow;
    if (!bit) {
        f += ((65536u - f) * r.fast) >> 16;
        s += ((65536u - s) * r.slow) >> 16;
    } else {
        f -= (f * r.fast) >> 16;
        s -= (s * r.slow) >> 16;
    }
    c->fast = (uint16_t)f;
    c->slow = (uint16_t)s;
    c->q = stm__cint_q_of(f, s);
    c->n = (uint8_t)(c->n + (c->n < STM__CINT_COUNT_MAX));
}

/* The same update without a branch on the bit, for the bits that are data (below):
 * the distance to the target is the estimate itself for a 1 and 65536 minus it for a
 * 0, and its scaled part is subtracted or added, the same integers as either arm. */
static inline void stm__cint_update_data(stm__cint_ctx *c, int bit)
{
    const stm__cint_rates r = stm__cint_rate[c->n];
    const uint32_t one = 0u - (uint32_t)(bit != 0); /* all ones for a 1 */
    const uint32_t f = c->fast, s = c->slow;
    const uint32_t df = ((((65536u - f) & ~one) | (f & one)) * r.fast) >> 16;
    const uint32_t ds = ((((65536u - s) & ~one) | (s & one)) * r.slow) >> 16;
    const uint32_t f2 = f + ((df ^ one) - one), s2 = s + ((ds ^ one) - one);
    c->fast = (uint16_t)f2;
    c->slow = (uint16_t)s2;
    c->q = stm__cint_q_of(f2, s2);
    c->n = (uint8_t)(c->n + (c->n < STM__CINT_COUNT_MAX));
}

static inline int stm__cint_dec_bit(stm__rc_dec *d, stm__cint_ctx *c)
{
    const int bit = stm__rc_dec_bit_q(d, stm__cint_q(c));
    stm__cint_update(c, bit);
    return bit;
}

/* The same bit without a branch on it, for the bits that are data rather than steer
 * the decoder (the sign, the two mantissa bits): they are the least predictable, and
 * a mispredicted branch costs more than the few operations of both outcomes. */
static inline int stm__cint_dec_bit_data(stm__rc_dec *d, stm__cint_ctx *c)
{
    const int bit = stm__rc_dec_bit_q_data(d, stm__cint_q(c));
    stm__cint_update_data(c, bit);
    return bit;
}

/* Every context at P = 1/2, n = 0. */
void stm__cint_model_init(stm__cint_model *m);
/* Codes v (INT32_MIN is coded as -(2^31-1)) with context set ctx and sign context
 * sctx, and updates m. */
void stm__rc_enc_cint(stm__rc_enc *e, stm__cint_model *m, unsigned ctx, unsigned sctx,
                      int32_t v);
/* Decodes what stm__rc_enc_cint coded; never fails on garbage: returns a value in
 * [-(2^31-1), 2^31-1].  Always inline, for decoders that keep *d in registers across
 * many integers (codec 3's sequences and columns, payload_traj.c): a compiler left to
 * itself calls it from the column decoders once its data bits are branchless, and
 * the call puts the decoder's state back in memory for every integer. */
#if defined(__GNUC__) || defined(__clang__)
#define STM__CINT_INLINE __attribute__((always_inline)) inline
#else
#define STM__CINT_INLINE inline
#endif
static STM__CINT_INLINE int32_t stm__rc_dec_cint(stm__rc_dec *d, stm__cint_model *m, unsigned ctx,
                                       unsigned sctx)
{
    uint32_t mag;
    int negative, cls, node;
    ctx = ctx < STM__CINT_CTX ? ctx : STM__CINT_CTX - 1;
    sctx = sctx < STM__CINT_SIGN_CTX ? sctx : STM__CINT_SIGN_CTX - 1;
    if (!stm__cint_dec_bit(d, &m->zero[ctx]))
        return 0;
    negative = stm__cint_dec_bit_data(d, &m->sign[sctx]);
    cls = 0;
    while (cls < STM__INT_CLASSES - 1 && stm__cint_dec_bit(d, &m->cls[ctx][cls]))
        cls++;
    node = 1;
    if (cls > 0) {
        node = 2 + stm__cint_dec_bit_data(d, &m->mant[cls][0]);
        if (cls > 1)
            node = 2 * node + stm__cint_dec_bit_data(d, &m->mant[cls][node - 1]);
    }
    /* cls <= 30, so mag fits in 31 bits; the sign is applied without a branch (it is
     * the least predictable bit): (mag ^ -1) + 1 = -mag. */
    mag = (uint32_t)node;
    if (cls > 2)
        mag = (mag << (cls - 2)) | stm__rc_dec_direct_fast(d, cls - 2);
    {
        const uint32_t neg = 0u - (uint32_t)negative;
        return (int32_t)((mag ^ neg) + (neg & 1u));
    }
}
/* The cost in bits of coding a 0 with each 12-bit probability q (a 1 costs
 * bits[4096 - q]): the encoder's trials look it up instead of calling log2. */
typedef struct stm__cint_costs {
    float bits[(1u << STM__RC_PROB_BITS) + 1];
} stm__cint_costs;
void stm__cint_costs_init(stm__cint_costs *c);

/* The bits coding v would cost in m's state, updating m as coding would (the
 * encoder's trials on a copy of a model). */
double stm__cint_cost_update(stm__cint_model *m, const stm__cint_costs *costs, unsigned ctx,
                             unsigned sctx, int32_t v);

/* The sign context of a value from a signed neighbour (a sum or the previous value):
 * 0 for 0, 1 for positive, 2 for negative. */
static inline unsigned stm__cint_sign_ctx(int64_t x)
{
    return (unsigned)(x != 0) + (unsigned)(x < 0); /* no branch: signs are data */
}

#endif /* STM_COUNTED_MODEL_H */
