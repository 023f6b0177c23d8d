/*
 * counted_model.c - the counted two-rate integer model of counted_model.h.
 */
#include "coding/counted_model.h"

#include <math.h>

/* {max(r, 4096), max(r, 512)} with r = round(131072 / (2n + 3)), n = 0..127
 * (tests/test_range_coder.cpp checks it against the formula). */
const stm__cint_rates stm__cint_rate[STM__CINT_COUNT_MAX + 1] = {
    {43691, 43691}, {26214, 26214}, {18725, 18725}, {14564, 14564}, {11916, 11916},
    {10082, 10082}, {8738, 8738}, {7710, 7710}, {6899, 6899}, {6242, 6242},
    {5699, 5699}, {5243, 5243}, {4855, 4855}, {4520, 4520}, {4228, 4228}, {4096, 3972},
    {4096, 3745}, {4096, 3542}, {4096, 3361}, {4096, 3197}, {4096, 3048}, {4096, 2913},
    {4096, 2789}, {4096, 2675}, {4096, 2570}, {4096, 2473}, {4096, 2383}, {4096, 2300},
    {4096, 2222}, {4096, 2149}, {4096, 2081}, {4096, 2016}, {4096, 1956}, {4096, 1900},
    {4096, 1846}, {4096, 1796}, {4096, 1748}, {4096, 1702}, {4096, 1659}, {4096, 1618},
    {4096, 1579}, {4096, 1542}, {4096, 1507}, {4096, 1473}, {4096, 1440}, {4096, 1409},
    {4096, 1380}, {4096, 1351}, {4096, 1324}, {4096, 1298}, {4096, 1273}, {4096, 1248},
    {4096, 1225}, {4096, 1202}, {4096, 1181}, {4096, 1160}, {4096, 1140}, {4096, 1120},
    {4096, 1101}, {4096, 1083}, {4096, 1066}, {4096, 1049}, {4096, 1032}, {4096, 1016},
    {4096, 1001}, {4096, 986}, {4096, 971}, {4096, 957}, {4096, 943}, {4096, 930},
    {4096, 917}, {4096, 904}, {4096, 892}, {4096, 880}, {4096, 868}, {4096, 857},
    {4096, 846}, {4096, 835}, {4096, 824}, {4096, 814}, {4096, 804}, {4096, 794},
    {4096, 785}, {4096, 776}, {4096, 767}, {4096, 758}, {4096, 749}, {4096, 741},
    {4096, 732}, {4096, 724}, {4096, 716}, {4096, 708}, {4096, 701}, {4096, 694},
    {4096, 686}, {4096, 679}, {4096, 672}, {4096, 665}, {4096, 659}, {4096, 652},
    {4096, 646}, {4096, 639}, {4096, 633}, {4096, 627}, {4096, 621}, {4096, 615},
    {4096, 610}, {4096, 604}, {4096, 599}, {4096, 593}, {4096, 588}, {4096, 583},
    {4096, 577}, {4096, 572}, {4096, 567}, {4096, 563}, {4096, 558}, {4096, 553},
    {4096, 548}, {4096, 544}, {4096, 539}, {4096, 535}, {4096, 531}, {4096, 526},
    {4096, 522}, {4096, 518}, {4096, 514}, {4096, 512}};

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
        c[i].q = stm__cint_q_of(32768, 32768);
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
