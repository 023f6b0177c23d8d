/*
 * counted_model.c - the counted two-rate integer model of counted_model.h.
 */
#include "coding/counted_model.h"

#include <math.h>

const uint16_t stm__cint_rate[STM__CINT_COUNT_MAX + 1] = {
    43691, 26214, 18725, 14564, 11916, 10082, 8738, 7710, 6899, 6242, 5699, 5243, 4855,
    4520, 4228, 3972, 3745, 3542, 3361, 3197, 3048, 2913, 2789, 2675, 2570, 2473, 2383,
    2300, 2222, 2149, 2081, 2016, 1956, 1900, 1846, 1796, 1748, 1702, 1659, 1618, 1579,
    1542, 1507, 1473, 1440, 1409, 1380, 1351, 1324, 1298, 1273, 1248, 1225, 1202, 1181,
    1160, 1140, 1120, 1101, 1083, 1066, 1049, 1032, 1016, 1001, 986, 971, 957, 943, 930,
    917, 904, 892, 880, 868, 857, 846, 835, 824, 814, 804, 794, 785, 776, 767, 758, 749,
    741, 732, 724, 716, 708, 701, 694, 686, 679, 672, 665, 659, 652, 646, 639, 633, 627,
    621, 615, 610, 604, 599, 593, 588, 583, 577, 572, 567, 563, 558, 553, 548, 544, 539,
    535, 531, 526, 522, 518, 514, 510};

static inline void enc_bit(stm__rc_enc *e, stm__cint_ctx *c, int bit)
{
    stm__rc_enc_bit_q(e, stm__cint_q(c), bit);
    stm__cint_update(c, bit);
}

static double cost_bit(const stm__cint_costs *costs, stm__cint_ctx *c, int bit)
{
    uint32_t q = stm__cint_q(c);
    stm__cint_update(c, bit);
    return costs->bits[bit ? (1u << STM__RC_PROB_BITS) - q : q];
}

void stm__cint_costs_init(stm__cint_costs *c)
{
    uint32_t q;
    c->bits[0] = 32.0f; /* never looked up: q stays in [31, 4065] */
    for (q = 1; q <= (1u << STM__RC_PROB_BITS); q++)
        c->bits[q] = (float)((double)STM__RC_PROB_BITS - log2((double)q));
}

void stm__cint_model_init(stm__cint_model *m)
{
    stm__cint_ctx *c = (stm__cint_ctx *)m;
    size_t i, n = sizeof(*m) / sizeof(*c);
    for (i = 0; i < n; i++) {
        c[i].fast = c[i].slow = 32768;
        c[i].n = 0;
    }
}

static unsigned clamp_ctx(unsigned ctx)
{
    return ctx < STM__CINT_CTX ? ctx : STM__CINT_CTX - 1;
}

static unsigned clamp_sign(unsigned sctx)
{
    return sctx < STM__CINT_SIGN_CTX ? sctx : STM__CINT_SIGN_CTX - 1;
}

static uint32_t magnitude(int32_t v) /* |v|, INT32_MIN taken as -(2^31-1) */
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

void stm__rc_enc_cint(stm__rc_enc *e, stm__cint_model *m, unsigned ctx, unsigned sctx,
                      int32_t v)
{
    uint32_t mag;
    int cls, i, node;
    ctx = clamp_ctx(ctx);
    sctx = clamp_sign(sctx);
    if (v == 0) {
        enc_bit(e, &m->zero[ctx], 0);
        return;
    }
    enc_bit(e, &m->zero[ctx], 1);
    enc_bit(e, &m->sign[sctx], v < 0);
    mag = magnitude(v);
    cls = bit_class(mag);
    for (i = 0; i < STM__INT_CLASSES - 1; i++) {
        enc_bit(e, &m->cls[ctx][i], cls > i);
        if (cls == i)
            break;
    }
    node = 1;
    for (i = cls - 1; i >= 0 && i >= cls - 2; i--) {
        int bit = (int)((mag >> i) & 1u);
        enc_bit(e, &m->mant[cls][node - 1], bit);
        node = 2 * node + bit;
    }
    if (cls > 2)
        stm__rc_enc_direct(e, mag, cls - 2);
}

double stm__cint_cost_update(stm__cint_model *m, const stm__cint_costs *costs, unsigned ctx,
                             unsigned sctx, int32_t v)
{
    uint32_t mag;
    int cls, i, node;
    double bits;
    ctx = clamp_ctx(ctx);
    sctx = clamp_sign(sctx);
    if (v == 0)
        return cost_bit(costs, &m->zero[ctx], 0);
    bits = cost_bit(costs, &m->zero[ctx], 1) + cost_bit(costs, &m->sign[sctx], v < 0);
    mag = magnitude(v);
    cls = bit_class(mag);
    for (i = 0; i < STM__INT_CLASSES - 1; i++) {
        bits += cost_bit(costs, &m->cls[ctx][i], cls > i);
        if (cls == i)
            break;
    }
    node = 1;
    for (i = cls - 1; i >= 0 && i >= cls - 2; i--) {
        int bit = (int)((mag >> i) & 1u);
        bits += cost_bit(costs, &m->mant[cls][node - 1], bit);
        node = 2 * node + bit;
    }
    if (cls > 2)
        bits += cls - 2;
    return bits;
}
