/*
 * payload_traj.c - the bytes of payload codec 3 (docs/format.md, traj.h).
 *
 * Per group: the steps and the per-column choices in the clear, then one range-coded
 * stream with the mean trajectory, the basis columns (each predicted along time with
 * the order recorded for it) and the coefficient columns (each predicted on the mesh
 * with the predictor recorded for it, traj_predict.c).  Model 0 (formats 1.0-1.7):
 * one adaptive integer model per column and per sequence (range_coder.h), started
 * afresh each time.  Model 1 (format 1.8, counted_model.h): one counted two-rate model
 * for the group's sequences and one for its coefficient columns, each carried from
 * column to column, finer contexts, sign contexts, the cubic order for a sequence, and
 * orders and predictors chosen by coded size; 1.5-6.0 % smaller files on the shared
 * sets at the default (bench/prototypes/coef_model).  The error-bounded mode appends a
 * correction block cut into chunks of frames, each its own range-coded stream, so that
 * reading one frame decodes one chunk.
 */
#include "coding/counted_model.h"
#include "coding/range_coder.h"
#include "traj/traj.h"

#include <math.h>

#define QMAX STM__TRAJ_QMAX

stm_status stm__traj_codes_alloc(const stm__mem *mem, stm__traj_codes *c, uint32_t nv,
                                 uint32_t tau, uint32_t k)
{
    memset(c, 0, sizeof(*c));
    c->nv = nv;
    c->tau = tau;
    c->k = k;
    c->basis_step = (float *)stm__alloc_array(mem, (size_t)k + 1, sizeof(float));
    c->mean_q = (int32_t *)stm__alloc_array(mem, 3 * (size_t)tau, sizeof(int32_t));
    c->basis_q = (int32_t *)stm__alloc_array(mem, 3 * (size_t)tau * k + 1, sizeof(int32_t));
    c->coeff_q = (int32_t *)stm__alloc_array(mem, (size_t)k * nv + 1, sizeof(int32_t));
    if (!c->basis_step || !c->mean_q || !c->basis_q || !c->coeff_q) {
        stm__traj_codes_free(mem, c);
        return STM_ERROR_OUT_OF_MEMORY;
    }
    return STM_OK;
}

void stm__traj_codes_free(const stm__mem *mem, stm__traj_codes *c)
{
    stm__free(mem, c->basis_step);
    stm__free(mem, c->mean_q);
    stm__free(mem, c->basis_q);
    stm__free(mem, c->coeff_q);
    memset(c, 0, sizeof(*c));
}

stm_status stm__traj_codes_dequantize(const stm__mem *mem, const stm__traj_codes *c,
                                      stm__traj_group *out)
{
    size_t i, n3 = 3 * (size_t)c->tau;
    uint32_t j;
    stm_status st;
    /* Each coefficient column in the narrowest form that holds its integers
     * (traj.h): int8, int16, or the dequantized floats, when the group's floats would
     * outgrow STM__TRAJ_COMPACT_BYTES; a smaller group stays in cache, where a frame
     * is bound by arithmetic rather than traffic and the conversion would cost (A/B on
     * the shared sets: 3-20 % slower full decodes with every group compact). */
    const int compact = (size_t)c->k * c->nv * sizeof(float) >= STM__TRAJ_COMPACT_BYTES;
    uint8_t *width = (uint8_t *)stm__alloc_array(mem, (size_t)c->k + 1, 1);
    if (!width)
        return STM_ERROR_OUT_OF_MEMORY;
    for (j = 0; j < c->k; j++) {
        const int32_t *q = c->coeff_q + (size_t)j * c->nv;
        int32_t lo = 0, hi = 0;
        for (i = 0; i < c->nv; i++) {
            lo = q[i] < lo ? q[i] : lo;
            hi = q[i] > hi ? q[i] : hi;
        }
        width[j] = (uint8_t)(!compact                              ? 4
                             : lo >= INT8_MIN && hi <= INT8_MAX     ? 1
                             : lo >= INT16_MIN && hi <= INT16_MAX ? 2
                                                                  : 4);
    }
    st = stm__traj_group_alloc_cols(mem, out, c->nv, c->tau, c->k, width, c->step);
    stm__free(mem, width);
    if (st != STM_OK)
        return st;
    for (i = 0; i < n3; i++)
        out->mean[i] = (float)c->mean_q[i] * c->mean_step;
    for (j = 0; j < c->k; j++)
        for (i = 0; i < n3; i++)
            out->basis[i * c->k + j] = (float)c->basis_q[j * n3 + i] * c->basis_step[j];
    for (j = 0; j < c->k; j++) {
        const int32_t *q = c->coeff_q + (size_t)j * c->nv;
        unsigned char *col = out->col_data + out->col_offset[j];
        if (out->col_width[j] == 1) {
            int8_t *d = (int8_t *)col;
            for (i = 0; i < c->nv; i++)
                d[i] = (int8_t)q[i];
        } else if (out->col_width[j] == 2) {
            int16_t *d = (int16_t *)(void *)col;
            for (i = 0; i < c->nv; i++)
                d[i] = (int16_t)q[i];
        } else {
            float *d = (float *)(void *)col;
            for (i = 0; i < c->nv; i++)
                d[i] = (float)q[i] * c->step;
        }
    }
    return STM_OK;
}

/* ---- temporal sequences (mean axes, basis columns) ---- */

static int64_t time_pred(const int32_t *s, size_t stride, uint32_t t, uint32_t order)
{
    if (order == 0 || t == 0)
        return 0;
    if (order == 1 || t == 1)
        return s[(t - 1) * stride];
    if (order == 2 || t == 2)
        return 2 * (int64_t)s[(t - 1) * stride] - s[(t - 2) * stride];
    return 3 * (int64_t)s[(t - 1) * stride] - 3 * (int64_t)s[(t - 2) * stride] +
           s[(t - 3) * stride]; /* order 3 (model 1 only) */
}

static unsigned mag_ctx(int64_t r)
{
    if (r == 0)
        return 0;
    return (r >= -2 && r <= 2) ? 1 : 2;
}

/* The order (0, 1 or 2) with the smallest estimated cost. */
static uint32_t choose_order(const int32_t *s, size_t stride, uint32_t tau)
{
    double best = HUGE_VAL;
    uint32_t o, t, pick = 0;
    for (o = 0; o < 3; o++) {
        double cost = 0;
        for (t = 0; t < tau; t++) {
            int64_t r = s[t * stride] - time_pred(s, stride, t, o);
            cost += log2(1.0 + 2.0 * fabs((double)r));
        }
        if (cost < best) {
            best = cost;
            pick = o;
        }
    }
    return pick;
}

static void enc_sequence(stm__rc_enc *e, const int32_t *s, size_t stride, uint32_t tau,
                         uint32_t order)
{
    stm__int_model m;
    uint32_t t;
    unsigned ctx = 1;
    stm__int_model_init(&m);
    for (t = 0; t < tau; t++) {
        int64_t r = s[t * stride] - time_pred(s, stride, t, order);
        stm__rc_enc_int(e, &m, ctx, (int32_t)r);
        ctx = mag_ctx(r);
    }
}

static int dec_sequence(stm__rc_dec *d, int32_t *s, size_t stride, uint32_t tau,
                        uint32_t order)
{
    /* The decoder's state in a local copy (registers) for the whole sequence, the
     * integer decoder inline (range_coder.h): the same bits as stm__rc_dec_int.  The
     * previous two values are carried along rather than read back. */
    stm__rc_dec dl = *d;
    stm__int_model m;
    uint32_t t;
    unsigned ctx = 1;
    int64_t prev = 0, prev2 = 0;
    int ok = 1;
    stm__int_model_init(&m);
    for (t = 0; t < tau; t++) {
        const int64_t r = stm__rc_dec_int_fast(&dl, &m, ctx);
        const int64_t p = order == 0 || t == 0 ? 0
                          : order == 1 || t == 1 ? prev
                                                 : 2 * prev - prev2;
        const int64_t v = p + r;
        if (v > QMAX || v < -QMAX) {
            ok = 0;
            break;
        }
        s[t * stride] = (int32_t)v;
        prev2 = prev;
        prev = v;
        ctx = mag_ctx(r);
    }
    *d = dl;
    return ok;
}

/* Model 1's sequence context: the previous two residuals' magnitudes. */
static unsigned seq_ctx1(int64_t r1, int64_t r2)
{
    uint64_t m = (uint64_t)(r1 < 0 ? -r1 : r1) + (uint64_t)(r2 < 0 ? -r2 : r2);
    return m == 0 ? 0 : m <= 2 ? 1 : m <= 6 ? 2 : 3;
}

/* Model 1: codes the sequence, or with e NULL returns its cost and updates m alone. */
static double enc_sequence1(stm__rc_enc *e, stm__cint_model *m, const stm__cint_costs *costs,
                            const int32_t *s, size_t stride, uint32_t tau, uint32_t order)
{
    uint32_t t;
    int64_t r1 = 0, r2 = 0;
    unsigned ctx = 1;
    double bits = 0;
    for (t = 0; t < tau; t++) {
        int64_t r = s[t * stride] - time_pred(s, stride, t, order);
        if (e)
            stm__rc_enc_cint(e, m, ctx, stm__cint_sign_ctx(r1), (int32_t)r);
        else
            bits += stm__cint_cost_update(m, costs, ctx, stm__cint_sign_ctx(r1), (int32_t)r);
        r2 = r1;
        r1 = r;
        ctx = seq_ctx1(r1, r2);
    }
    return bits;
}

static int dec_sequence1(stm__rc_dec *d, stm__cint_model *m, int32_t *s, size_t stride,
                         uint32_t tau, uint32_t order)
{
    /* In registers for the whole sequence (as dec_sequence): the decoder's state and
     * the previous three values, carried along rather than read back through the
     * stride (time_pred's integers: the same 64-bit sums, lower orders at t < order). */
    stm__rc_dec dl = *d;
    uint32_t t;
    int64_t r1 = 0, r2 = 0, p1 = 0, p2 = 0, p3 = 0;
    unsigned ctx = 1;
    int ok = 1;
    for (t = 0; t < tau; t++) {
        const int64_t r = stm__rc_dec_cint(&dl, m, ctx, stm__cint_sign_ctx(r1));
        const uint32_t o = t < order ? t : order;
        const int64_t p = o == 0 ? 0 : o == 1 ? p1 : o == 2 ? 2 * p1 - p2 : 3 * p1 - 3 * p2 + p3;
        const int64_t v = p + r;
        if (v > QMAX || v < -QMAX) {
            ok = 0;
            break;
        }
        s[t * stride] = (int32_t)v;
        p3 = p2;
        p2 = p1;
        p1 = v;
        r2 = r1;
        r1 = r;
        {
            /* seq_ctx1 without branches (the residuals are data): the same level. */
            const uint64_t m2 = (uint64_t)(r1 < 0 ? -r1 : r1) + (uint64_t)(r2 < 0 ? -r2 : r2);
            ctx = (unsigned)(m2 != 0) + (unsigned)(m2 > 2) + (unsigned)(m2 > 6);
        }
    }
    *d = dl;
    return ok;
}

/* Model 1: the order (0..3) of least cost for `axes` sequences (stride 3) coded one
 * after the other from m's state (m itself is not changed). */
static uint32_t choose_order1(const stm__cint_model *m, const stm__cint_costs *costs,
                              const int32_t *s, uint32_t axes, uint32_t tau)
{
    double best = HUGE_VAL;
    uint32_t o, a, pick = 0;
    for (o = 0; o < 4; o++) {
        stm__cint_model trial = *m;
        double cost = 0;
        for (a = 0; a < axes; a++)
            cost += enc_sequence1(NULL, &trial, costs, s + a, 3, tau, o);
        if (cost < best) {
            best = cost;
            pick = o;
        }
    }
    return pick;
}

/* ---- coefficient columns ---- */

static uint32_t choose_pred(const stm__traversal *trav, const int32_t *vals,
                            stm__pg_state *pg)
{
    double best = HUGE_VAL;
    uint32_t p, i, pick = STM__PRED_NONE;
    for (p = 0; p < STM__PRED_COUNT; p++) {
        double cost = 0;
        stm__pg_state_reset(pg);
        for (i = 0; i < trav->n; i++) {
            int64_t r = vals[i] - stm__predict(trav, p, vals, i, pg);
            if (p == STM__PRED_PARALLELOGRAM)
                stm__predict_decoded(trav, vals, i, pg);
            cost += log2(1.0 + 2.0 * fabs((double)r));
        }
        if (cost < best) {
            best = cost;
            pick = p;
        }
    }
    return pick;
}

/* Model 1: the coded cost of column vals (traversal order) with predictor p from m's
 * state, m updated as coding would; resid is scratch of trav->n values. */
static double column_cost1(const stm__traversal *trav, uint32_t p, const int32_t *vals,
                           stm__pg_state *pg, stm__cint_model *m, const stm__cint_costs *costs,
                           int32_t *resid)
{
    double bits = 0;
    uint32_t i;
    stm__pg_state_reset(pg);
    for (i = 0; i < trav->n; i++) {
        int64_t r = vals[i] - stm__predict(trav, p, vals, i, pg);
        unsigned sc, cx = stm__predict_ctx5(trav, resid, i, &sc);
        bits += stm__cint_cost_update(m, costs, cx, sc, (int32_t)r);
        if (p == STM__PRED_PARALLELOGRAM)
            stm__predict_decoded(trav, vals, i, pg);
        resid[i] = (int32_t)r;
    }
    return bits;
}

/* Model 1: the predictor of least coded cost for the column from m's state; m is
 * left as coding the column with it leaves it. */
static uint32_t choose_pred1(const stm__traversal *trav, const int32_t *vals, stm__pg_state *pg,
                             stm__cint_model *m, const stm__cint_costs *costs, int32_t *resid)
{
    double best = HUGE_VAL;
    uint32_t p, pick = STM__PRED_NONE;
    stm__cint_model after = *m;
    for (p = 0; p < STM__PRED_COUNT; p++) {
        stm__cint_model trial = *m;
        double cost = column_cost1(trav, p, vals, pg, &trial, costs, resid);
        if (cost < best) {
            best = cost;
            pick = p;
            after = trial;
        }
    }
    *m = after;
    return pick;
}

/* Pads the coded stream that started at `at` with zero bytes to `min_bytes`. */
static int pad_stream(stm__buf *out, size_t at, size_t min_bytes)
{
    static const uint8_t zeros[64] = {0};
    while (out->size - at < min_bytes) {
        size_t n = min_bytes - (out->size - at);
        if (!stm__buf_append(out, zeros, n < sizeof(zeros) ? n : sizeof(zeros)))
            return 0;
    }
    return 1;
}

/* The fewest bytes a stream of `ints` coded integers may have. */
static size_t min_bytes_for(uint64_t ints)
{
    return (size_t)((ints + STM__TRAJ_INTS_PER_BYTE - 1) / STM__TRAJ_INTS_PER_BYTE);
}

stm_status stm__traj_write_group(const stm__mem *mem, const stm__traj_codes *c,
                                 const stm__traversal *trav, unsigned model, size_t min_stream,
                                 stm__buf *out, char *detail)
{
    size_t n3 = 3 * (size_t)c->tau, size_at;
    uint32_t j, i, a;
    uint8_t *orders = NULL, *preds = NULL;
    int32_t *byp = NULL, *resid = NULL;
    uint8_t mean_order[4] = {0, 0, 0, 0};
    stm__pg_state pg;
    stm__rc_enc e;
    stm__cint_model sm1, cm1; /* model 1: the sequences', the coefficients' */
    stm_status st = STM_OK;
    int ok = 1;

    memset(&pg, 0, sizeof(pg));
    orders = (uint8_t *)stm__alloc(mem, (size_t)c->k + 1);
    preds = (uint8_t *)stm__alloc(mem, (size_t)c->k + 1);
    byp = (int32_t *)stm__alloc_array(mem, (size_t)c->nv + 1, sizeof(int32_t));
    resid = (int32_t *)stm__alloc_array(mem, (size_t)c->nv + 1, sizeof(int32_t));
    if (!orders || !preds || !byp || !resid || stm__pg_state_alloc(mem, trav, &pg) != STM_OK) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (codec 3 payload)");
        goto done;
    }
    for (a = 0; a < 3 && model == 0; a++)
        mean_order[a] = (uint8_t)choose_order(c->mean_q + a, 3, c->tau);
    mean_order[3] = (uint8_t)model;
    for (j = 0; j < c->k; j++) {
        /* Model 0: one order per column, judged on its x axis sequence (model 1 judges
         * all three axes by their coded cost, below). */
        orders[j] = model == 0 ? (uint8_t)choose_order(c->basis_q + j * n3, 3, c->tau) : 0;
        preds[j] = 0;
        if (model != 0)
            continue; /* model 1 judges the predictors by their coded cost, below */
        for (i = 0; i < trav->n; i++)
            byp[i] = c->coeff_q[(size_t)j * c->nv + trav->order[i]];
        preds[j] = (uint8_t)choose_pred(trav, byp, &pg);
    }
    if (model == 1) {
        /* The orders of model 1 depend on the model's state as the sequences before
         * them leave it: chosen first by pricing each on a copy of a scratch model that
         * goes through what the coding below goes through (the header, written
         * before the stream, must carry them). */
        stm__cint_model sm;
        stm__cint_costs *costs = (stm__cint_costs *)stm__alloc(mem, sizeof(*costs));
        if (!costs) {
            st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (codec 3 payload)");
            goto done;
        }
        stm__cint_costs_init(costs);
        stm__cint_model_init(&sm);
        for (a = 0; a < 3; a++) {
            mean_order[a] = (uint8_t)choose_order1(&sm, costs, c->mean_q + a, 1, c->tau);
            enc_sequence1(NULL, &sm, costs, c->mean_q + a, 3, c->tau, mean_order[a]);
        }
        for (j = 0; j < c->k; j++) {
            orders[j] = (uint8_t)choose_order1(&sm, costs, c->basis_q + j * n3, 3, c->tau);
            for (a = 0; a < 3; a++)
                enc_sequence1(NULL, &sm, costs, c->basis_q + j * n3 + a, 3, c->tau, orders[j]);
        }
        /* The spatial predictors likewise, by their coded cost. */
        stm__cint_model_init(&cm1);
        for (j = 0; j < c->k; j++) {
            for (i = 0; i < trav->n; i++)
                byp[i] = c->coeff_q[(size_t)j * c->nv + trav->order[i]];
            preds[j] = (uint8_t)choose_pred1(trav, byp, &pg, &cm1, costs, resid);
        }
        stm__free(mem, costs);
    }
    ok &= stm__buf_put_u32(out, c->k);
    ok &= stm__buf_put_f32(out, c->step);
    ok &= stm__buf_put_f32(out, c->mean_step);
    ok &= stm__buf_append(out, mean_order, 4) != NULL;
    for (j = 0; j < c->k; j++)
        ok &= stm__buf_put_f32(out, c->basis_step[j]);
    if (c->k) {
        ok &= stm__buf_append(out, orders, c->k) != NULL;
        ok &= stm__buf_append(out, preds, c->k) != NULL;
    }
    size_at = out->size;
    ok &= stm__buf_put_u64(out, 0);
    if (!ok) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (codec 3 payload)");
        goto done;
    }
    stm__rc_enc_init(&e, out);
    if (model == 0) {
        for (a = 0; a < 3; a++)
            enc_sequence(&e, c->mean_q + a, 3, c->tau, mean_order[a]);
        for (j = 0; j < c->k; j++)
            for (a = 0; a < 3; a++)
                enc_sequence(&e, c->basis_q + j * n3 + a, 3, c->tau, orders[j]);
    } else {
        stm__cint_model_init(&sm1);
        for (a = 0; a < 3; a++)
            enc_sequence1(&e, &sm1, NULL, c->mean_q + a, 3, c->tau, mean_order[a]);
        for (j = 0; j < c->k; j++)
            for (a = 0; a < 3; a++)
                enc_sequence1(&e, &sm1, NULL, c->basis_q + j * n3 + a, 3, c->tau, orders[j]);
        stm__cint_model_init(&cm1); /* one coefficient model for every column */
    }
    for (j = 0; j < c->k; j++) {
        stm__int_model m;
        stm__int_model_init(&m);
        for (i = 0; i < trav->n; i++)
            byp[i] = c->coeff_q[(size_t)j * c->nv + trav->order[i]];
        stm__pg_state_reset(&pg);
        for (i = 0; i < trav->n; i++) {
            int64_t r = byp[i] - stm__predict(trav, preds[j], byp, i, &pg);
            if (model == 0) {
                stm__rc_enc_int(&e, &m, stm__predict_ctx(trav, resid, i), (int32_t)r);
            } else {
                unsigned sc, cx = stm__predict_ctx5(trav, resid, i, &sc);
                stm__rc_enc_cint(&e, &cm1, cx, sc, (int32_t)r);
            }
            if (preds[j] == STM__PRED_PARALLELOGRAM)
                stm__predict_decoded(trav, byp, i, &pg);
            resid[i] = (int32_t)r;
        }
    }
    st = stm__rc_enc_finish(&e);
    if (st == STM_OK) {
        size_t need = min_bytes_for((uint64_t)c->k * c->nv + 3 * (uint64_t)c->tau * (c->k + 1));
        if (!pad_stream(out, size_at + 8, need > min_stream ? need : min_stream))
            st = STM_ERROR_OUT_OF_MEMORY;
    }
    if (st != STM_OK) {
        stm__fail(detail, st, "out of memory (codec 3 payload)");
        goto done;
    }
    stm__put_u64(out->data + size_at, (uint64_t)(out->size - size_at - 8));
done:
    stm__free(mem, orders);
    stm__free(mem, preds);
    stm__free(mem, byp);
    stm__free(mem, resid);
    stm__pg_state_free(mem, &pg);
    return st;
}

static int step_ok(float s)
{
    return isfinite(s) && s > 0 && s <= STM__TRAJ_STEP_MAX;
}

/* The contexts of a group's columns, pushed rather than pulled: stm__predict_ctx sums
 * the magnitudes of the earlier neighbours' residuals when position i is reached,
 * which puts a loop of loads before the first decision of every integer.  Here each
 * residual is added, once decoded, to the sums of the later positions it neighbours
 * (later[later_start[p] ..] lists them, one entry per entry of nb), so that position
 * i's sum (of the same integers, modulo 2^64 like stm__predict_ctx's) is ready when
 * it is reached.  The lists are made once per group (O(entries of nb)). */
typedef struct ctx_acc {
    uint64_t sum;  /* the magnitudes pushed so far */
    int64_t ssum;  /* the residuals themselves (model 1's sign context; model 0: 0) */
} ctx_acc;

typedef struct ctx_push {
    size_t *later_start; /* n + 1 */
    uint32_t *later;
    /* n: per position, both sums side by side, so that a push touches one line per
     * later neighbour and model 1 pushes both in one loop.  Zero at the start of every
     * column: zeroed once (calloc), and each position's sums are cleared when they
     * are read, after which nothing pushes to it again in that column (pushes go to
     * later positions only), so no column needs a memset of its own. */
    ctx_acc *acc;
    int signs; /* model 1: the signed sums too */
} ctx_push;

static int ctx_push_init(const stm__mem *mem, const stm__traversal *trav, int signs,
                         ctx_push *cp)
{
    const uint32_t n = trav->n;
    const size_t entries = trav->nb_start[n];
    size_t x, *fill;
    uint32_t i;
    cp->later_start = (size_t *)stm__calloc_array(mem, (size_t)n + 1, sizeof(size_t));
    cp->later = (uint32_t *)stm__alloc_array(mem, entries + 1, sizeof(uint32_t));
    cp->acc = (ctx_acc *)stm__calloc_array(mem, (size_t)n + 1, sizeof(ctx_acc));
    cp->signs = signs;
    fill = (size_t *)stm__alloc_array(mem, (size_t)n + 1, sizeof(size_t));
    if (!cp->later_start || !cp->later || !cp->acc || !fill) {
        stm__free(mem, fill);
        return 0;
    }
    for (x = 0; x < entries; x++)
        cp->later_start[trav->nb[x] + 1]++; /* nb entries are earlier positions < n */
    for (i = 0; i < n; i++)
        cp->later_start[i + 1] += cp->later_start[i];
    memcpy(fill, cp->later_start, ((size_t)n + 1) * sizeof(size_t));
    for (i = 0; i < n; i++)
        for (x = trav->nb_start[i]; x < trav->nb_start[i + 1]; x++)
            cp->later[fill[trav->nb[x]]++] = i;
    stm__free(mem, fill);
    return 1;
}

static void ctx_push_free(const stm__mem *mem, ctx_push *cp)
{
    stm__free(mem, cp->later_start);
    stm__free(mem, cp->later);
    stm__free(mem, cp->acc);
}

/* stm__predict_ctx of position i from the pushed sum, which it clears (ctx_push). */
static unsigned ctx_pushed(const stm__traversal *trav, ctx_push *cp, uint32_t i)
{
    const uint64_t count = (uint64_t)(trav->nb_start[i + 1] - trav->nb_start[i]);
    const uint64_t sum = cp->acc[i].sum;
    cp->acc[i].sum = 0;
    if (count == 0)
        return 1;
    if (sum == 0)
        return 0;
    return sum <= count ? 1 : 2;
}

/* stm__predict_ctx5 of position i from the pushed sums (model 1), which it clears. */
static unsigned ctx5_pushed(const stm__traversal *trav, ctx_push *cp, uint32_t i,
                            unsigned *sign_ctx)
{
    const uint64_t count = (uint64_t)(trav->nb_start[i + 1] - trav->nb_start[i]);
    const ctx_acc a = cp->acc[i];
    cp->acc[i].sum = 0;
    cp->acc[i].ssum = 0;
    *sign_ctx = stm__cint_sign_ctx(a.ssum);
    if (count == 0)
        return 1;
    /* stm__predict_level5 without branches (the same wrapped 64-bit comparisons; with
     * count >= 1 a zero sum passes none of them): the level is data. */
    return (unsigned)(a.sum != 0) + (unsigned)(4 * a.sum >= 3 * count) +
           (unsigned)(4 * a.sum >= 5 * count) + (unsigned)(4 * a.sum >= 11 * count);
}

/* Pushes residual r of position i to the later positions it neighbours. */
static void ctx_push_resid(ctx_push *cp, int64_t r, uint32_t i)
{
    if (r != 0) {
        const uint64_t m = (uint64_t)(r < 0 ? -r : r);
        const size_t b = cp->later_start[i], e = cp->later_start[i + 1];
        size_t x;
        if (cp->signs)
            for (x = b; x < e; x++) {
                ctx_acc *a = &cp->acc[cp->later[x]];
                a->sum += m;
                a->ssum += r;
            }
        else
            for (x = b; x < e; x++)
                cp->acc[cp->later[x]].sum += m;
    }
}

/* One residual of a column: model 0 (its fresh model m) or model 1 (m1).  Always
 * inline (counted_model.h's macro): called, it takes the decoder's state out of the
 * column loop's registers. */
static STM__CINT_INLINE int64_t dec_resid(stm__rc_dec *d, const stm__traversal *trav, ctx_push *cp,
                                          stm__int_model *m, stm__cint_model *m1, uint32_t i,
                                          const int model1)
{
    if (!model1)
        return stm__rc_dec_int_fast(d, m, ctx_pushed(trav, cp, i));
    {
        unsigned sc, cx = ctx5_pushed(trav, cp, i, &sc);
        return stm__rc_dec_cint(d, m1, cx, sc);
    }
}

/* The column decoders are instantiated once per model (model1 a constant; the
 * dec_column*0 and dec_column*1 functions below) and kept out of stm__traj_read_group:
 * with both models' decoders in one loop, or inlined into that large function, GCC
 * kept the decoder's range, code and pointer on the stack, a store and a load in
 * every bit's chain, where alone (as dec_sequence1) they stay in registers. */
#if defined(__GNUC__) || defined(__clang__)
#define DEC_NOINLINE __attribute__((noinline))
#else
#define DEC_NOINLINE
#endif

/* Decodes one coefficient column predicted with the parallelograms into vals (by
 * position): per position the context from the earlier residuals, the residual, the
 * prediction plus the residual, the edges' sums.  The decoder's state is a local copy
 * for the whole column (registers), written back at the end; every step is
 * traj_predict.c's and range_coder.c's, inline.  Model 0's fresh model is set up only
 * when it is used.  0 when a value leaves +-QMAX. */
static STM__CINT_INLINE int column_pg(stm__rc_dec *dp, const stm__traversal *trav,
                                      stm__pg_state *pg, ctx_push *cp, stm__cint_model *m1,
                                      int32_t *vals, const int model1)
{
    stm__rc_dec d = *dp;
    stm__int_model m;
    uint32_t i;
    int ok = 1;
    if (!model1)
        stm__int_model_init(&m);
    for (i = 0; i < trav->n; i++) {
        const int64_t r = dec_resid(&d, trav, cp, &m, m1, i, model1);
        const int64_t v = stm__predict_inline(trav, STM__PRED_PARALLELOGRAM, vals, i, pg) + r;
        if (v > QMAX || v < -QMAX) {
            ok = 0;
            break;
        }
        vals[i] = (int32_t)v;
        ctx_push_resid(cp, r, i);
        stm__predict_decoded_inline(trav, (int32_t)v, i, pg);
    }
    *dp = d;
    return ok;
}

/* The same for a column predicted from the neighbours (pred NEIGHBOURS) or not at all
 * (NONE): no edge sums. */
static STM__CINT_INLINE int column_nb(stm__rc_dec *dp, const stm__traversal *trav,
                                      uint32_t pred, ctx_push *cp, stm__cint_model *m1,
                                      int32_t *vals, const int model1)
{
    stm__rc_dec d = *dp;
    stm__int_model m;
    uint32_t i;
    int ok = 1;
    if (!model1)
        stm__int_model_init(&m);
    for (i = 0; i < trav->n; i++) {
        const int64_t r = dec_resid(&d, trav, cp, &m, m1, i, model1);
        const int64_t v =
            (pred == STM__PRED_NEIGHBOURS ? stm__predict_inline(trav, STM__PRED_NEIGHBOURS,
                                                                vals, i, NULL)
                                          : 0) +
            r;
        if (v > QMAX || v < -QMAX) {
            ok = 0;
            break;
        }
        vals[i] = (int32_t)v;
        ctx_push_resid(cp, r, i);
    }
    *dp = d;
    return ok;
}

DEC_NOINLINE static int dec_column_pg0(stm__rc_dec *dp, const stm__traversal *trav,
                                       stm__pg_state *pg, ctx_push *cp, int32_t *vals)
{
    return column_pg(dp, trav, pg, cp, NULL, vals, 0);
}

DEC_NOINLINE static int dec_column_pg1(stm__rc_dec *dp, const stm__traversal *trav,
                                       stm__pg_state *pg, ctx_push *cp, stm__cint_model *m1,
                                       int32_t *vals)
{
    return column_pg(dp, trav, pg, cp, m1, vals, 1);
}

DEC_NOINLINE static int dec_column0(stm__rc_dec *dp, const stm__traversal *trav, uint32_t pred,
                                    ctx_push *cp, int32_t *vals)
{
    return column_nb(dp, trav, pred, cp, NULL, vals, 0);
}

DEC_NOINLINE static int dec_column1(stm__rc_dec *dp, const stm__traversal *trav, uint32_t pred,
                                    ctx_push *cp, stm__cint_model *m1, int32_t *vals)
{
    return column_nb(dp, trav, pred, cp, m1, vals, 1);
}

stm_status stm__traj_read_group(const stm__mem *mem, stm__cursor *c, uint32_t nv,
                                uint32_t tau, uint32_t k, const stm__traversal *trav,
                                unsigned format_minor, stm__traj_codes *out, char *detail)
{
    size_t n3 = 3 * (size_t)tau;
    uint32_t j, i, a, kk;
    const uint8_t *mean_order, *orders = NULL, *preds = NULL, *p, *stream;
    uint64_t stream_size;
    int32_t *byp = NULL;
    stm__pg_state pg;
    int pg_used = 0; /* a parallelogram column has left sums in pg */
    ctx_push cp;
    stm__rc_dec d;
    stm__cint_model m1; /* model 1 */
    unsigned model, max_order;
    stm_status st;

    memset(out, 0, sizeof(*out));
    memset(&pg, 0, sizeof(pg));
    memset(&cp, 0, sizeof(cp));
    kk = stm__take_u32(c);
    if (c->bad || kk != k)
        return stm__fail(detail, STM_ERROR_CORRUPT,
                         "codec 3: the group's component count disagrees with the segment");
    /* Check that the byte counts the header implies are present before allocating. */
    if (c->left < 12 + 6 * (size_t)k + 8)
        return stm__fail(detail, STM_ERROR_CORRUPT, "codec 3: the group is cut short");
    st = stm__traj_codes_alloc(mem, out, nv, tau, k);
    if (st != STM_OK)
        return stm__fail(detail, st, "out of memory (codec 3 group)");
    p = stm__take(c, 4);
    out->step = p ? stm__get_f32(p) : 0;
    p = stm__take(c, 4);
    out->mean_step = p ? stm__get_f32(p) : 0;
    mean_order = stm__take(c, 4);
    for (j = 0; j < k; j++) {
        p = stm__take(c, 4);
        out->basis_step[j] = p ? stm__get_f32(p) : 0;
    }
    if (k) {
        orders = stm__take(c, k);
        preds = stm__take(c, k);
    }
    stream_size = stm__take_u64(c);
    if (c->bad || stream_size > c->left) {
        st = stm__fail(detail, STM_ERROR_CORRUPT, "codec 3: the group is cut short");
        goto fail;
    }
    stream = stm__take(c, (size_t)stream_size);
    /* The writer pads every stream to STM__TRAJ_INTS_PER_BYTE integers per byte at
     * most: more are not believed (checked before anything large is allocated). */
    if ((uint64_t)k * nv + 3 * (uint64_t)tau * (k + 1) >
        STM__TRAJ_INTS_PER_BYTE * stream_size + 4096) {
        st = stm__fail(detail, STM_ERROR_CORRUPT, "codec 3: the group is larger than its stream");
        goto fail;
    }
    /* The fourth byte is the model: 0, or 1 in format 1.8 and later. */
    model = mean_order[3];
    if (model > 1 || (model == 1 && format_minor < STM__TRAJ_MODEL1_MINOR)) {
        st = stm__fail(detail, STM_ERROR_CORRUPT,
                       "codec 3: model %u of a group in a format 1.%u file (model 1 needs "
                       "1.8)", model, format_minor);
        goto fail;
    }
    max_order = model == 1 ? 3 : 2;
    if (!step_ok(out->step) || !step_ok(out->mean_step) || mean_order[0] > max_order ||
        mean_order[1] > max_order || mean_order[2] > max_order) {
        st = stm__fail(detail, STM_ERROR_CORRUPT, "codec 3: invalid steps or orders");
        goto fail;
    }
    for (j = 0; j < k; j++)
        if (!step_ok(out->basis_step[j]) || orders[j] > max_order ||
            preds[j] >= STM__PRED_COUNT) {
            st = stm__fail(detail, STM_ERROR_CORRUPT, "codec 3: invalid column %u", j);
            goto fail;
        }
    byp = (int32_t *)stm__alloc_array(mem, (size_t)nv + 1, sizeof(int32_t));
    if (!byp || stm__pg_state_alloc(mem, trav, &pg) != STM_OK ||
        (k > 0 && !ctx_push_init(mem, trav, model == 1, &cp))) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (codec 3 group)");
        goto fail;
    }
    stm__rc_dec_init(&d, stream, (size_t)stream_size);
    if (model == 0) {
        for (a = 0; a < 3; a++)
            if (!dec_sequence(&d, out->mean_q + a, 3, tau, mean_order[a]))
                goto bad_values;
        for (j = 0; j < k; j++)
            for (a = 0; a < 3; a++)
                if (!dec_sequence(&d, out->basis_q + j * n3 + a, 3, tau, orders[j]))
                    goto bad_values;
    } else {
        stm__cint_model_init(&m1);
        for (a = 0; a < 3; a++)
            if (!dec_sequence1(&d, &m1, out->mean_q + a, 3, tau, mean_order[a]))
                goto bad_values;
        for (j = 0; j < k; j++)
            for (a = 0; a < 3; a++)
                if (!dec_sequence1(&d, &m1, out->basis_q + j * n3 + a, 3, tau, orders[j]))
                    goto bad_values;
        stm__cint_model_init(&m1); /* the coefficients' model, for every column */
    }
    for (j = 0; j < k; j++) {
        /* The edge sums start from zero in every parallelogram column (allocated so);
         * the other columns do not read them. */
        if (preds[j] == STM__PRED_PARALLELOGRAM && pg_used)
            stm__pg_state_reset(&pg);
        pg_used |= preds[j] == STM__PRED_PARALLELOGRAM;
        if (!(preds[j] == STM__PRED_PARALLELOGRAM
                  ? (model ? dec_column_pg1(&d, trav, &pg, &cp, &m1, byp)
                           : dec_column_pg0(&d, trav, &pg, &cp, byp))
                  : (model ? dec_column1(&d, trav, preds[j], &cp, &m1, byp)
                           : dec_column0(&d, trav, preds[j], &cp, byp))))
            goto bad_values;
        for (i = 0; i < trav->n; i++)
            out->coeff_q[(size_t)j * nv + trav->order[i]] = byp[i];
    }
    if (stm__rc_dec_overrun(&d)) {
        st = stm__fail(detail, STM_ERROR_CORRUPT, "codec 3: the coded stream is cut short");
        goto fail;
    }
    stm__free(mem, byp);
    ctx_push_free(mem, &cp);
    stm__pg_state_free(mem, &pg);
    return STM_OK;
bad_values:
    st = stm__fail(detail, STM_ERROR_CORRUPT, "codec 3: a decoded value is out of range");
fail:
    stm__free(mem, byp);
    ctx_push_free(mem, &cp);
    stm__pg_state_free(mem, &pg);
    stm__traj_codes_free(mem, out);
    return st;
}

/* ---- the correction block of the error-bounded mode ---- */

/* Codes frames [t0, t1) of the corrections (corr is the whole segment). */
/* Codes the chunk; returns the integers it coded plus the vertex flags. */
static uint64_t enc_corr_chunk(stm__rc_enc *e, const int32_t *corr, uint32_t num_vertices,
                               uint32_t t0, uint32_t t1)
{
    uint64_t coded = num_vertices;
    stm__rc_prob any = STM__RC_PROB_INIT;
    stm__int_model m;
    uint32_t v, t, a;
    size_t fv = 3 * (size_t)num_vertices;
    stm__int_model_init(&m);
    for (v = 0; v < num_vertices; v++) {
        int has = 0;
        for (t = t0; t < t1 && !has; t++)
            for (a = 0; a < 3; a++)
                if (corr[t * fv + 3 * (size_t)v + a]) {
                    has = 1;
                    break;
                }
        stm__rc_enc_bit(e, &any, has);
        if (!has)
            continue;
        coded += 3 * (uint64_t)(t1 - t0);
        for (t = t0; t < t1; t++)
            for (a = 0; a < 3; a++) {
                const int32_t *q = corr + t * fv + 3 * (size_t)v + a;
                unsigned ctx = (t > t0 && q[-(ptrdiff_t)fv] != 0) + (a > 0 && q[-1] != 0);
                stm__rc_enc_int(e, &m, ctx, *q);
            }
    }
    return coded;
}

stm_status stm__traj_write_corr(const stm__mem *mem, float step, uint32_t chunk_frames,
                                uint32_t tau, uint32_t num_vertices, const int32_t *corr,
                                stm__buf *out, char *detail)
{
    uint32_t chunks = (tau + chunk_frames - 1) / chunk_frames, ci;
    size_t table;
    int ok = 1;
    (void)mem;
    ok &= stm__buf_put_f32(out, step);
    ok &= stm__buf_put_u32(out, chunk_frames);
    ok &= stm__buf_put_u32(out, chunks);
    table = out->size;
    for (ci = 0; ci < chunks; ci++)
        ok &= stm__buf_put_u64(out, 0);
    if (!ok)
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (corrections)");
    for (ci = 0; ci < chunks; ci++) {
        size_t at = out->size;
        uint32_t t0 = ci * chunk_frames;
        uint32_t t1 = t0 + chunk_frames < tau ? t0 + chunk_frames : tau;
        stm__rc_enc e;
        uint64_t coded;
        stm__rc_enc_init(&e, out);
        coded = enc_corr_chunk(&e, corr, num_vertices, t0, t1);
        if (stm__rc_enc_finish(&e) != STM_OK || !pad_stream(out, at, min_bytes_for(coded)))
            return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (corrections)");
        stm__put_u64(out->data + table + 8 * (size_t)ci, (uint64_t)(out->size - at));
    }
    return STM_OK;
}

stm_status stm__traj_read_corr_index(const stm__mem *mem, stm__cursor *c, uint32_t tau,
                                     stm__traj_corr_index *out, char *detail)
{
    const uint8_t *p;
    uint32_t ci;
    memset(out, 0, sizeof(*out));
    p = stm__take(c, 4);
    out->step = p ? stm__get_f32(p) : 0;
    out->chunk_frames = stm__take_u32(c);
    out->num_chunks = stm__take_u32(c);
    if (c->bad || !step_ok(out->step) || out->chunk_frames == 0 ||
        out->chunk_frames > STM__TRAJ_CORR_CHUNK_MAX ||
        out->num_chunks != (tau + out->chunk_frames - 1) / out->chunk_frames ||
        (size_t)out->num_chunks * 8 > c->left)
        return stm__fail(detail, STM_ERROR_CORRUPT, "codec 3: invalid correction block");
    out->chunk = (const uint8_t **)stm__calloc_array(mem, out->num_chunks, sizeof(uint8_t *));
    out->chunk_size = (size_t *)stm__calloc_array(mem, out->num_chunks, sizeof(size_t));
    if (!out->chunk || !out->chunk_size) {
        stm__traj_corr_index_free(mem, out);
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (corrections)");
    }
    for (ci = 0; ci < out->num_chunks; ci++) {
        uint64_t s = stm__take_u64(c);
        out->chunk_size[ci] = (size_t)s;
        if (s > SIZE_MAX)
            c->bad = 1;
    }
    for (ci = 0; ci < out->num_chunks && !c->bad; ci++)
        out->chunk[ci] = stm__take(c, out->chunk_size[ci]);
    if (c->bad) {
        stm__traj_corr_index_free(mem, out);
        return stm__fail(detail, STM_ERROR_CORRUPT, "codec 3: the correction block is cut short");
    }
    out->present = 1;
    return STM_OK;
}

void stm__traj_corr_index_free(const stm__mem *mem, stm__traj_corr_index *ci)
{
    stm__free(mem, (void *)ci->chunk);
    stm__free(mem, ci->chunk_size);
    memset(ci, 0, sizeof(*ci));
}

void stm__traj_corr_chunk_free(const stm__mem *mem, stm__traj_corr_chunk *c)
{
    stm__free(mem, c->frame_start);
    stm__free(mem, c->index);
    stm__free(mem, c->value);
    stm__free(mem, c->frame);
    memset(c, 0, sizeof(*c));
}

/* Appends one entry (growing the arrays). */
static int corr_push(const stm__mem *mem, stm__traj_corr_chunk *c, uint8_t frame,
                     uint32_t index, int32_t v)
{
    if (c->count == c->capacity) {
        size_t cap = c->capacity ? 2 * c->capacity : 256;
        uint32_t *ni = (uint32_t *)stm__alloc_array(mem, cap, sizeof(uint32_t));
        int32_t *nv = (int32_t *)stm__alloc_array(mem, cap, sizeof(int32_t));
        uint8_t *nf = (uint8_t *)stm__alloc(mem, cap);
        if (!ni || !nv || !nf) {
            stm__free(mem, ni);
            stm__free(mem, nv);
            stm__free(mem, nf);
            return 0;
        }
        if (c->count) {
            memcpy(ni, c->index, c->count * sizeof(uint32_t));
            memcpy(nv, c->value, c->count * sizeof(int32_t));
            memcpy(nf, c->frame, c->count);
        }
        stm__free(mem, c->index);
        stm__free(mem, c->value);
        stm__free(mem, c->frame);
        c->index = ni;
        c->value = nv;
        c->frame = nf;
        c->capacity = cap;
    }
    c->index[c->count] = index;
    c->value[c->count] = v;
    c->frame[c->count] = frame;
    c->count++;
    return 1;
}

stm_status stm__traj_decode_corr_chunk(const stm__mem *mem, const stm__traj_corr_index *idx,
                                       uint32_t chunk, uint32_t tau, uint32_t num_vertices,
                                       stm__traj_corr_chunk *out, char *detail)
{
    stm__rc_dec d;
    stm__rc_prob any = STM__RC_PROB_INIT;
    stm__int_model m;
    uint32_t v, t, a, f, t0 = chunk * idx->chunk_frames;
    uint32_t t1 = t0 + idx->chunk_frames < tau ? t0 + idx->chunk_frames : tau;
    uint32_t frames = t1 - t0;
    /* The integers of the flagged vertex being decoded: its previous frame and axis
     * give the contexts. */
    int32_t prev[3 * STM__TRAJ_CORR_CHUNK_MAX];
    uint64_t coded = num_vertices, limit = STM__TRAJ_INTS_PER_BYTE *
                                               (uint64_t)idx->chunk_size[chunk] + 4096;
    uint32_t *count_of = NULL;
    stm_status st = STM_OK;
    if (coded > limit)
        return stm__fail(detail, STM_ERROR_CORRUPT,
                         "codec 3: a correction chunk is too short for its vertices");
    if (!out->frame_start) {
        out->frame_start = (uint32_t *)stm__alloc_array(mem, STM__TRAJ_CORR_CHUNK_MAX + 1,
                                                        sizeof(uint32_t));
        if (!out->frame_start)
            return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (corrections)");
    }
    out->count = 0;
    out->frames = frames;
    stm__int_model_init(&m);
    stm__rc_dec_init(&d, idx->chunk[chunk], idx->chunk_size[chunk]);
    for (v = 0; v < num_vertices && st == STM_OK; v++) {
        if (!stm__rc_dec_bit_fast(&d, &any))
            continue;
        coded += 3 * (uint64_t)frames;
        if (coded > limit || stm__rc_dec_overrun(&d)) {
            st = stm__fail(detail, STM_ERROR_CORRUPT,
                           "codec 3: a correction chunk is too short for its integers");
            break;
        }
        for (t = 0; t < frames && st == STM_OK; t++)
            for (a = 0; a < 3; a++) {
                unsigned ctx = (t > 0 && prev[3 * (t - 1) + a] != 0) + (a > 0 && prev[3 * t + a - 1] != 0);
                int32_t val = stm__rc_dec_int(&d, &m, ctx);
                if (val > QMAX || val < -QMAX) {
                    st = stm__fail(detail, STM_ERROR_CORRUPT,
                                   "codec 3: a correction is out of range");
                    break;
                }
                prev[3 * t + a] = val;
                if (val && !corr_push(mem, out, (uint8_t)t, 3 * v + a, val)) {
                    st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (corrections)");
                    break;
                }
            }
    }
    if (st == STM_OK && stm__rc_dec_overrun(&d))
        st = stm__fail(detail, STM_ERROR_CORRUPT, "codec 3: the correction chunk is cut short");
    if (st != STM_OK) {
        out->count = 0;
        return st;
    }
    /* By frame: a stable counting sort of the entries (decoded vertex by vertex). */
    count_of = (uint32_t *)stm__calloc_array(mem, frames + 1, sizeof(uint32_t));
    if (!count_of) {
        out->count = 0;
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (corrections)");
    }
    {
        size_t i;
        uint32_t *si = NULL;
        int32_t *sv = NULL;
        for (i = 0; i < out->count; i++)
            count_of[out->frame[i] + 1]++;
        for (f = 0; f < frames; f++)
            count_of[f + 1] += count_of[f];
        memcpy(out->frame_start, count_of, (frames + 1) * sizeof(uint32_t));
        if (out->count) {
            si = (uint32_t *)stm__alloc_array(mem, out->count, sizeof(uint32_t));
            sv = (int32_t *)stm__alloc_array(mem, out->count, sizeof(int32_t));
            if (!si || !sv) {
                stm__free(mem, si);
                stm__free(mem, sv);
                stm__free(mem, count_of);
                out->count = 0;
                return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (corrections)");
            }
            for (i = 0; i < out->count; i++) {
                uint32_t fr = out->frame[i];
                si[count_of[fr]] = out->index[i];
                sv[count_of[fr]++] = out->value[i];
            }
            stm__free(mem, out->index);
            stm__free(mem, out->value);
            stm__free(mem, out->frame);
            out->index = si;
            out->value = sv;
            out->frame = NULL;
            out->capacity = 0; /* the next push reallocates all three */
        }
    }
    stm__free(mem, count_of);
    return STM_OK;
}
