/*
 * traj_rate.c - the trajectory codec's encoding of one segment (traj_encode.h): every
 * group fitted (traj_fit.c), then the step searched.  The rate control (by target KG
 * or STED) searches D: a noise model gives a first D, then closed-loop evaluations of
 * the true error of the decoded segment move it to the coarsest step that meets the
 * target.  In the error-bounded mode a sparse integer correction brings every
 * coordinate within the bound, checked on the decoder's own floats.
 */
#include "parallel.h"
#include "traj/traj_encode.h"

#include <float.h>
#include <math.h>

/* What the visual default's estimate aims at (below 1: the estimate is taken on a
 * part of the frames). */
#define VISUAL_AIM 0.985

/* ---- the segment ---- */

typedef struct seg_work {
    const stm__mem *mem;
    const stm__frames_view *view;
    const stm__graph *graph;
    const stm__tri_mesh *tri;
    uint32_t G;
    stm__traj_group_fit *fits;
    stm__traj_codes *codes;   /* per group, for the current D */
    double *sse;              /* per group */
    char (*details)[STM__DETAIL_SIZE];
    double D;
    double D_min;             /* the finest step worth trying: float32 resolution */
    double D_max;             /* the coarsest the format allows: STM__TRAJ_STEP_MAX */
    double max_abs;           /* the largest |coordinate| of the segment */
    const double *prior;      /* stm__traj_settings.prior */
    uint32_t prior_rank;
    double floor_sse;         /* the squared error of float32 rounding, about */
} seg_work;

static stm_status fit_task(void *ctx, uint32_t g)
{
    seg_work *w = (seg_work *)ctx;
    if (w->prior)
        return stm__traj_fit_in(w->mem, w->view, &w->fits[g], w->prior, w->prior_rank,
                            w->details[g]);
    return stm__traj_fit(w->mem, w->view, &w->fits[g], w->details[g]);
}

static stm_status quantize_task(void *ctx, uint32_t g)
{
    seg_work *w = (seg_work *)ctx;
    stm__traj_fit_basis(&w->fits[g], stm__traj_components_at(&w->fits[g], w->D));
    stm__traj_codes_free(w->mem, &w->codes[g]);
    return stm__traj_quantize_group(w->mem, w->view, &w->fits[g], w->D, &w->codes[g], &w->sse[g],
                          w->details[g]);
}

static stm_status first_detail(seg_work *w, stm_status st, char *detail)
{
    uint32_t g;
    for (g = 0; g < w->G; g++)
        if (w->details[g][0]) {
            memcpy(detail, w->details[g], STM__DETAIL_SIZE);
            return st;
        }
    return stm__fail(detail, st, "codec 3 failed");
}

/* Quantizes every group at w->D; returns the segment's squared error. */
static stm_status evaluate(seg_work *w, uint32_t threads, double *sse, char *detail)
{
    uint32_t g;
    stm_status st = stm__parallel_for(threads, w->G, quantize_task, w);
    if (st != STM_OK)
        return first_detail(w, st, detail);
    *sse = 0;
    for (g = 0; g < w->G; g++)
        *sse += w->sse[g];
    return STM_OK;
}

/* Decodes the segment from the current codes into out (tau frames of 3V floats,
 * frame-major) with the decoder's own reconstruction; with stride > 1 only frames t
 * with t % stride == 0 and the frames before them. */
static stm_status decode_frames(seg_work *w, float *out, uint32_t stride, char *detail);

static stm_status decode_codes(seg_work *w, float *out, char *detail)
{
    return decode_frames(w, out, 1, detail);
}

static stm_status decode_frames(seg_work *w, float *out, uint32_t stride, char *detail)
{
    uint32_t g, t;
    size_t fv = 3 * (size_t)w->view->num_vertices;
    stm_status st = STM_OK;
    for (g = 0; g < w->G && st == STM_OK; g++) {
        stm__traj_group dg;
        const stm__traj_group_fit *f = &w->fits[g];
        st = stm__traj_codes_dequantize(w->mem, &w->codes[g], &dg);
        if (st != STM_OK) {
            stm__fail(detail, st, "out of memory (codec 3)");
            break;
        }
        for (t = 0; t < f->tau; t++) {
            if (stride > 1 && t % stride != 0 && (t + 1) % stride != 0)
                continue;
            stm__traj_reconstruct(&dg, t, w->G > 1 ? f->verts : NULL, out + (size_t)t * fv);
        }
        stm__traj_group_free(w->mem, &dg);
    }
    return st;
}

/* Checks what the decoder will compute from the codes before they are written: every
 * step within the format's limits (docs/format.md) and every reconstructed coordinate
 * a finite float32, even in its partial sums (|mean| + sum_j |coeff_j| |basis_j| at
 * most FLT_MAX / 4).  Coordinates too large for that are refused, never written as a
 * file that cannot be decoded. */
static stm_status check_codes(const seg_work *w, char *detail)
{
    uint32_t g, j;
    size_t i;
    for (g = 0; g < w->G; g++) {
        const stm__traj_codes *c = &w->codes[g];
        size_t n3 = 3 * (size_t)c->tau;
        double mean = 0, bound;
        int ok = c->step > 0 && c->step <= STM__TRAJ_STEP_MAX && c->mean_step > 0 &&
                 c->mean_step <= STM__TRAJ_STEP_MAX;
        for (i = 0; i < n3; i++)
            if (fabs((double)c->mean_q[i]) > mean)
                mean = fabs((double)c->mean_q[i]);
        bound = mean * c->mean_step;
        for (j = 0; ok && j < c->k; j++) {
            double cmax = 0, bmax = 0;
            ok = c->basis_step[j] > 0 && c->basis_step[j] <= STM__TRAJ_STEP_MAX;
            for (i = 0; i < c->nv; i++)
                if (fabs((double)c->coeff_q[(size_t)j * c->nv + i]) > cmax)
                    cmax = fabs((double)c->coeff_q[(size_t)j * c->nv + i]);
            for (i = 0; i < n3; i++)
                if (fabs((double)c->basis_q[j * n3 + i]) > bmax)
                    bmax = fabs((double)c->basis_q[j * n3 + i]);
            bound += cmax * c->step * bmax * c->basis_step[j];
        }
        if (!ok || !(bound <= FLT_MAX / 4))
            return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                             "coordinates up to %g are beyond what the trajectory codec can "
                             "code (its steps are at most %g and its decoded values must stay "
                             "finite in float32): scale them down",
                             w->max_abs, (double)STM__TRAJ_STEP_MAX);
    }
    return STM_OK;
}

/* The payload: flags, the groups, and the correction block when corr != NULL. */
static stm_status write_payload(seg_work *w, const int32_t *corr, float corr_step,
                                stm__buf *out, char *detail)
{
    uint32_t g;
    stm_status st = check_codes(w, detail);
    if (st != STM_OK)
        return st;
    if (!stm__buf_put_u32(out, corr ? 1u : 0u))
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (codec 3)");
    for (g = 0; g < w->G && st == STM_OK; g++) {
        stm__traversal trav;
        st = stm__traversal_build(w->mem, w->graph, w->tri, w->fits[g].verts, w->fits[g].nv,
                                  &trav);
        if (st != STM_OK)
            return stm__fail(detail, st, "out of memory (codec 3 traversal)");
        /* The first group's stream also pads the payload to the vertex count
         * (STM__TRAJ_INTS_PER_BYTE vertices per payload byte at most). */
        size_t min_stream = g == 0 ? (w->view->num_vertices + STM__TRAJ_INTS_PER_BYTE - 1) /
                                         STM__TRAJ_INTS_PER_BYTE
                                   : 0;
        st = stm__traj_write_group(w->mem, &w->codes[g], &trav, STM__TRAJ_MODEL_WRITTEN,
                                   min_stream, out, detail);
        stm__traversal_free(w->mem, &trav);
    }
    if (st == STM_OK && corr)
        st = stm__traj_write_corr(w->mem, corr_step, CORR_CHUNK, w->view->tau,
                                  w->view->num_vertices, corr, out, detail);
    return st;
}

/* Sum over the segment's frames and every vertex of |x - frame centroid|^2: the
 * segment's share of the KG denominator (docs/metrics.md). */
static double kg_denominator(const stm__frames_view *view)
{
    double total = 0;
    uint32_t t, v, a;
    for (t = 0; t < view->tau; t++) {
        const float *fr = view->frames + (size_t)t * view->stride;
        double c[3] = {0, 0, 0}, s2 = 0;
        for (v = 0; v < view->num_vertices; v++)
            for (a = 0; a < 3; a++) {
                double x = fr[3 * (size_t)v + a];
                c[a] += x;
                s2 += x * x;
            }
        for (a = 0; a < 3; a++)
            s2 -= c[a] * c[a] / view->num_vertices;
        total += s2 > 0 ? s2 : 0;
    }
    return total;
}

/* A measure of the decoded segment at the current codes (squared error or STED). */
typedef stm_status (*measure_fn)(seg_work *w, void *ctx, double *value, char *detail);

static stm_status measure_sse(seg_work *w, void *ctx, double *value, char *detail)
{
    (void)ctx;
    (void)detail;
    *value = 0;
    for (uint32_t g = 0; g < w->G; g++)
        *value += w->sse[g];
    return STM_OK;
}

typedef struct sted_ctx {
    const stm__cells *cells;
    float *decoded;
} sted_ctx;

static stm_status measure_sted(seg_work *w, void *ctx, double *value, char *detail)
{
    sted_ctx *c = (sted_ctx *)ctx;
    stm_status st = decode_codes(w, c->decoded, detail);
    if (st != STM_OK)
        return st;
    st = stm_metric_sted(w->view->num_vertices, w->view->tau, w->view->frames, c->decoded,
                         c->cells->num_cells, c->cells->types, c->cells->offsets,
                         c->cells->points, NULL, value, NULL, NULL);
    return st == STM_OK ? STM_OK : stm__fail(detail, st, "codec 3: STED of the segment failed");
}

typedef struct visual_ctx {
    const stm__traj_settings *set;
    float *decoded;
    double target_sse; /* the KG target's squared error */
} visual_ctx;

/* The visual estimate against 1, or the KG error against its target where that is
 * worse (both grow about linearly with the step). */
static stm_status measure_visual(seg_work *w, void *ctx, double *value, char *detail)
{
    visual_ctx *c = (visual_ctx *)ctx;
    double excess = 0, sse = 0, kg;
    uint32_t g;
    stm_status st = decode_frames(w, c->decoded, c->set->probe_stride, detail);
    if (st != STM_OK)
        return st;
    st = c->set->probe(c->set->probe_ctx, c->decoded, c->set->probe_stride, &excess);
    if (st != STM_OK)
        return stm__fail(detail, st, "codec 3: the visual estimate failed");
    for (g = 0; g < w->G; g++)
        sse += w->sse[g];
    kg = c->target_sse > 0 ? sqrt(sse / c->target_sse) : 0;
    *value = excess > kg ? excess : kg;
    return STM_OK;
}

/*
 * The visual default's search below the KG target's step D_kg (the codes of which
 * are in w): the coarsest step whose measure is within [0.97, 1] VISUAL_AIM, or D_kg
 * if its measure is at most VISUAL_AIM.  It starts at the power of 2 at or below D_kg,
 * not at D_kg itself (which the KG search leaves anywhere within 3 % of its target):
 * its path, and so the step it finds, is then the same for the same frames translated
 * or scaled (tests/test_placement.cpp: within 0.5 % of the bytes).  The measure grows
 * as D^p with p about 0.6-0.9 (samba: 0.66 near the target), so each next step is the
 * secant's in log-log of the last two (p = 0.75 from the first), kept inside the
 * bracket; at most 10 evaluations or a bracket within 2 % (the PCA's truncation makes
 * the measure jump: bone), then the coarsest that met it (or halving until one does).
 * Leaves the codes of the chosen step in w.
 */
static stm_status search_visual(seg_work *w, uint32_t threads, visual_ctx *vc, char *detail)
{
    double D_kg = w->D, D = exp2(floor(log2(w->D))), ok_D = 0, bad_D = 0, p = 0.75, sse;
    double prev_D, prev_v, v, want = 0.985 * VISUAL_AIM;
    int it;
    stm_status st;
    if (D < w->D_min)
        D = w->D_min;
    if (D < D_kg) {
        w->D = D;
        if ((st = evaluate(w, threads, &sse, detail)) != STM_OK)
            return st;
    }
    if ((st = measure_visual(w, vc, &v, detail)) != STM_OK)
        return st;
    if (v <= VISUAL_AIM) {
        double v_kg;
        ok_D = D;
        if (D == D_kg || v >= 0.97 * VISUAL_AIM)
            return STM_OK;
        /* Finer than needed: is D_kg itself within the estimate? */
        w->D = D_kg;
        if ((st = evaluate(w, threads, &sse, detail)) != STM_OK)
            return st;
        if ((st = measure_visual(w, vc, &v_kg, detail)) != STM_OK)
            return st;
        if (v_kg <= VISUAL_AIM)
            return STM_OK;
        bad_D = D_kg;
        prev_D = D_kg;
        prev_v = v_kg;
        if (v > 0 && v_kg != v) {
            double q = log(v_kg / v) / log(D_kg / D);
            p = q < 0.3 ? 0.3 : q > 2.0 ? 2.0 : q;
        }
    } else {
        bad_D = D;
        prev_D = D;
        prev_v = v;
    }
    for (it = 0; it < 10; it++) {
        double next = prev_D * pow(want / prev_v, 1.0 / p);
        if (ok_D > 0 && next <= ok_D)
            next = sqrt(ok_D * bad_D);
        if (next >= bad_D)
            next = ok_D > 0 ? sqrt(ok_D * bad_D) : bad_D * 0.7;
        if (next < w->D_min)
            next = w->D_min;
        if (next == D && next == w->D_min)
            break;
        D = next;
        w->D = D;
        if ((st = evaluate(w, threads, &sse, detail)) != STM_OK)
            return st;
        if ((st = measure_visual(w, vc, &v, detail)) != STM_OK)
            return st;
        if (v <= VISUAL_AIM) {
            ok_D = D;
            if (v >= 0.97 * VISUAL_AIM)
                return STM_OK;
        } else {
            bad_D = D;
        }
        if (v > 0 && prev_v > 0 && D != prev_D && v != prev_v) {
            double q = log(v / prev_v) / log(D / prev_D);
            p = q < 0.3 ? 0.3 : q > 2.0 ? 2.0 : q;
        }
        prev_D = D;
        prev_v = v;
        if (ok_D > 0 && bad_D / ok_D < 1.02)
            break;
    }
    if (ok_D <= 0) {
        /* Not met yet: halve until it is (the encoder measures what is written). */
        for (it = 0; it < 20 && D > w->D_min; it++) {
            D = D * 0.5 > w->D_min ? D * 0.5 : w->D_min;
            w->D = D;
            if ((st = evaluate(w, threads, &sse, detail)) != STM_OK)
                return st;
            if ((st = measure_visual(w, vc, &v, detail)) != STM_OK)
                return st;
            if (v <= VISUAL_AIM)
                return STM_OK;
        }
        return STM_OK;
    }
    if (w->D != ok_D) {
        w->D = ok_D;
        return evaluate(w, threads, &sse, detail);
    }
    return STM_OK;
}

/*
 * Closed-loop search of the coarsest step whose measure is at most `target`, from a
 * first guess D0; the measure grows about as D^power.  Keeps a bracket [feasible,
 * infeasible] and stops within 3 % of the target or after 12 evaluations; leaves the
 * codes of the chosen step in w.
 */
static stm_status search_step(seg_work *w, uint32_t threads, double D0, double target,
                              double power, measure_fn measure, void *ctx, char *detail)
{
    double D = D0, ok_D = 0, bad_D = 0, value, sse, D_min = w->D_min;
    int it;
    stm_status st;
    if (D < D_min)
        D = D_min;
    if (D > w->D_max)
        D = w->D_max;
    for (it = 0; it < 12; it++) {
        double next;
        w->D = D;
        if ((st = evaluate(w, threads, &sse, detail)) != STM_OK)
            return st;
        if ((st = measure(w, ctx, &value, detail)) != STM_OK)
            return st;
        if (value <= target) {
            ok_D = D;
            if (value >= 0.97 * target)
                return STM_OK;
        } else {
            bad_D = D;
        }
        next = value > 0 ? D * pow(target / value, 1.0 / power) * 0.995 : 2 * D;
        if (ok_D > 0 && next <= ok_D)
            next = ok_D * 1.01;
        if (bad_D > 0 && next >= bad_D)
            next = ok_D > 0 ? sqrt(ok_D * bad_D) : bad_D * 0.7;
        if (ok_D > 0 && bad_D > 0 && bad_D / ok_D < 1.01)
            break;
        if (next < D_min)
            next = D_min;
        if (next > w->D_max)
            next = w->D_max;
        if (next == D && value <= target)
            break; /* at the format's coarsest step, and it meets the target */
        if (next == D && value > target)
            return STM_OK; /* at the float32 floor: as close as it gets */
        D = next;
    }
    if (ok_D <= 0) {
        /* Not met yet: halve until it is (a target at the float32 floor may not be). */
        D = bad_D > 0 ? bad_D : D;
        for (it = 0; it < 40 && D > D_min; it++) {
            D = D * 0.5 > D_min ? D * 0.5 : D_min;
            w->D = D;
            if ((st = evaluate(w, threads, &sse, detail)) != STM_OK)
                return st;
            if ((st = measure(w, ctx, &value, detail)) != STM_OK)
                return st;
            if (value <= target)
                return STM_OK;
        }
        return STM_OK;
    }
    if (w->D != ok_D) {
        w->D = ok_D;
        return evaluate(w, threads, &sse, detail);
    }
    return STM_OK;
}

/* The first guess for a squared-error target: the noise model, bisected in log D. */
static double model_step(const seg_work *w, double target)
{
    double lo, hi = 0;
    uint32_t g;
    int it;
    for (g = 0; g < w->G; g++)
        if (sqrt(w->fits[g].total) > hi)
            hi = sqrt(w->fits[g].total);
    if (hi <= 0)
        return 1.0; /* nothing moves: any step */
    hi *= 4;
    lo = hi * 1e-12;
    for (it = 0; it < 60; it++) {
        double mid = sqrt(lo * hi);
        if (stm__traj_model_sse(w->fits, w->G, mid) > target)
            hi = mid;
        else
            lo = mid;
    }
    return lo;
}

/* Largest magnitude of the segment's coordinates. */
static double max_abs(const stm__frames_view *view)
{
    double m = 0;
    uint32_t t;
    size_t i;
    for (t = 0; t < view->tau; t++)
        for (i = 0; i < 3 * (size_t)view->num_vertices; i++) {
            double x = fabs(view->frames[(size_t)t * view->stride + i]);
            if (x > m)
                m = x;
        }
    return m;
}

/* The corrections that bring every coordinate within E of the original, and their
 * step; fails only if the bound is below the float32 resolution of the data. */
static stm_status corrections(seg_work *w, double E, float *decoded, int32_t *corr,
                              float *step_out, char *detail)
{
    const stm__frames_view *view = w->view;
    size_t fv = 3 * (size_t)view->num_vertices, i;
    double big = w->max_abs + E;
    double ulp = big * FLT_EPSILON;
    double Ep = E - 4 * ulp;
    float s;
    uint32_t t;
    stm_status st;
    if (!(Ep > 0.5 * E))
        return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                         "max_error %g is below the float32 resolution of coordinates up to "
                         "%g", E, big);
    /* The correction step is at most the format's largest (a finer one still meets the
     * bound: every correction is checked below). */
    s = (float)(2 * Ep < STM__TRAJ_STEP_MAX ? 2 * Ep : STM__TRAJ_STEP_MAX);
    st = decode_codes(w, decoded, detail);
    if (st != STM_OK)
        return st;
    for (t = 0; t < view->tau; t++) {
        const float *x = view->frames + (size_t)t * view->stride;
        const float *y = decoded + (size_t)t * fv;
        int32_t *q = corr + (size_t)t * fv;
        for (i = 0; i < fv; i++) {
            double r = (double)x[i] - (double)y[i];
            int32_t qi = 0;
            if (fabs(r) > Ep) {
                double qd = floor(r / s + 0.5);
                int tries;
                if (fabs(qd) > STM__TRAJ_QMAX / 2)
                    return stm__fail(detail, STM_ERROR_NUMERIC,
                                     "codec 3: a correction of %g is too large", r);
                qi = (int32_t)qd;
                for (tries = 0; tries < 3; tries++) {
                    float yc = stm__traj_apply_corr(y[i], qi, s);
                    if (fabs((double)yc - (double)x[i]) <= E)
                        break;
                    qi += (tries == 0) ? 1 : -2;
                }
                if (tries == 3)
                    return stm__fail(detail, STM_ERROR_NUMERIC,
                                     "codec 3: no correction meets the bound at a coordinate");
            }
            q[i] = qi;
        }
    }
    *step_out = s;
    return STM_OK;
}

stm_status stm__traj_encode_segment(const stm__mem *mem, const stm__frames_view *view,
                                    const stm__graph *graph, const stm__tri_mesh *tri,
                                    uint32_t num_groups, const uint32_t *const *own,
                                    const uint32_t *num_own, const stm__traj_settings *set,
                                    uint32_t threads, stm__buf *out, uint32_t *components,
                                    char *detail)
{
    seg_work w;
    uint32_t g;
    int reuse = 0;
    stm_status st = STM_OK;
    float *decoded = NULL;
    int32_t *corr = NULL;
    size_t start = out->size;
    size_t frame_floats = 3 * (size_t)view->num_vertices;

    memset(&w, 0, sizeof(w));
    w.mem = mem;
    w.view = view;
    w.graph = graph;
    w.tri = tri;
    w.G = num_groups;
    w.fits = (stm__traj_group_fit *)stm__calloc_array(mem, num_groups, sizeof(stm__traj_group_fit));
    w.codes = (stm__traj_codes *)stm__calloc_array(mem, num_groups, sizeof(stm__traj_codes));
    w.sse = (double *)stm__calloc_array(mem, num_groups, sizeof(double));
    w.details = (char(*)[STM__DETAIL_SIZE])stm__calloc_array(mem, num_groups,
                                                            STM__DETAIL_SIZE);
    if (!w.fits || !w.codes || !w.sse || !w.details) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (codec 3)");
        goto done;
    }
    for (g = 0; g < num_groups; g++) {
        w.fits[g].verts = own[g];
        w.fits[g].nv = num_own[g];
        w.fits[g].tau = view->tau;
        w.fits[g].n3 = 3 * (size_t)view->tau;
        w.fits[g].keep = set->keep_factor > 0 ? set->keep_factor : KEEP_FACTOR;
        w.fits[g].bfac = set->basis_factor > 0 ? set->basis_factor : 1.0;
    }
    if (set->prior && set->prior_rank > 0) {
        w.prior = set->prior;
        w.prior_rank = set->prior_rank;
    }
    reuse = set->one_fit && num_groups == 1 && !w.prior;
    if (reuse && set->one_fit->mean && set->one_fit->keep == w.fits[0].keep) {
        stm__traj_group_fit *c = set->one_fit;
        w.fits[0].mean = c->mean;
        w.fits[0].r = c->r;
        w.fits[0].sv2 = c->sv2;
        w.fits[0].W = c->W;
        w.fits[0].total = c->total;
        w.fits[0].w_done = c->w_done;
    } else {
        reuse = reuse && !set->one_fit->mean;
        st = stm__parallel_for(threads, num_groups, fit_task, &w);
        if (st != STM_OK) {
            first_detail(&w, st, detail);
            goto done;
        }
        if (reuse)
            *set->one_fit = w.fits[0]; /* kept there, freed by the caller */
    }
    {
        /* Steps below the float32 resolution of the coordinates buy nothing; errors
         * below float32 rounding cannot be asked for (a KG target on a point, whose
         * KG denominator is 0, means "as exact as float32"). */
        double m = w.max_abs = max_abs(view);
        w.D_min = m > 0 ? m * FLT_EPSILON : 1e-30;
        w.D_max = STM__TRAJ_STEP_MAX;
        w.floor_sse = (double)frame_floats * view->tau * (m * FLT_EPSILON) * (m * FLT_EPSILON);
    }
    if (set->target_sted > 0 || set->max_error > 0 || set->probe) {
        decoded = (float *)stm__alloc_array(mem, frame_floats, (size_t)view->tau * sizeof(float));
        if (!decoded) {
            st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (codec 3)");
            goto done;
        }
    }
    if (set->max_error > 0) {
        /* Error-bounded: try PCA steps around the bound, keep the smallest total. */
        static const double factors[] = {0.5, 1, 2, 4, 8};
        stm__buf trial;
        size_t best_size = SIZE_MAX;
        double best_D = 0, sse;
        unsigned f;
        float s = 0;
        corr = (int32_t *)stm__alloc_array(mem, frame_floats, (size_t)view->tau * sizeof(int32_t));
        if (!corr) {
            st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (codec 3)");
            goto done;
        }
        stm__buf_init(&trial, mem);
        for (f = 0; f < sizeof(factors) / sizeof(factors[0]) && st == STM_OK; f++) {
            w.D = set->max_error * factors[f] < w.D_max ? set->max_error * factors[f] : w.D_max;
            trial.size = 0;
            st = evaluate(&w, threads, &sse, detail);
            if (st == STM_OK)
                st = corrections(&w, set->max_error, decoded, corr, &s, detail);
            if (st == STM_OK)
                st = write_payload(&w, corr, s, &trial, detail);
            if (st == STM_OK && trial.size < best_size) {
                best_size = trial.size;
                best_D = w.D;
            }
        }
        stm__buf_free(&trial);
        if (st != STM_OK)
            goto done;
        w.D = best_D;
        st = evaluate(&w, threads, &sse, detail);
        if (st == STM_OK)
            st = corrections(&w, set->max_error, decoded, corr, &s, detail);
        if (st == STM_OK)
            st = write_payload(&w, corr, s, out, detail);
    } else {
        if (set->step > 0) {
            double sse;
            w.D = set->step;
            st = evaluate(&w, threads, &sse, detail);
        } else if (set->target_sted > 0) {
            /* From the step of KG 0.5 %; STED grows about linearly with D. */
            sted_ctx sc;
            sc.cells = set->cells;
            sc.decoded = decoded;
            st = search_step(&w, threads, model_step(&w, 2.5e-5 * kg_denominator(view)),
                             set->target_sted, 1.0, measure_sted, &sc, detail);
        } else {
            double target = set->target_kg / 100.0;
            target = target * target * kg_denominator(view);
            if (target < w.floor_sse)
                target = w.floor_sse;
            st = search_step(&w, threads, model_step(&w, target), target, 2.0, measure_sse,
                             NULL, detail);
            if (st == STM_OK && set->probe) {
                /* The visual default: from the KG target's step, the coarsest step
                 * whose estimate is within VISUAL_AIM (the encoder measures every
                 * frame of what is written; a miss there is encoded again). */
                visual_ctx vc;
                vc.set = set;
                vc.decoded = decoded;
                vc.target_sse = target;
                st = search_visual(&w, threads, &vc, detail);
            }
        }
        if (st == STM_OK)
            st = write_payload(&w, NULL, 0, out, detail);
    }
    if (st == STM_OK)
        for (g = 0; g < num_groups; g++)
            components[g] = w.codes[g].k;
    if (st == STM_OK && set->export_basis && num_groups == 1) {
        stm__traj_group_fit *f = &w.fits[0];
        uint32_t k = w.codes[0].k, R = k + 32 > 2 * k ? k + 32 : 2 * k;
        if (R > f->r)
            R = f->r;
        if (set->export_finer > 1 && set->export_rank_coarse) {
            uint32_t kf = stm__traj_components_at(f, w.D / set->export_finer);
            *set->export_rank_coarse = R;
            if (kf < k)
                kf = k;
            R = kf + 32 > 2 * kf ? kf + 32 : 2 * kf;
            if (R > f->r)
                R = f->r;
        }
        *set->export_basis = NULL;
        *set->export_rank = 0;
        if (R > 0) {
            *set->export_basis = (double *)stm__alloc_array(mem, (size_t)R * f->n3,
                                                            sizeof(double));
            if (!*set->export_basis) {
                st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (codec 3)");
                goto done;
            }
            stm__traj_fit_basis(f, R);
            memcpy(*set->export_basis, f->W, (size_t)R * f->n3 * sizeof(double));
            *set->export_rank = R;
        }
    }
done:
    if (st != STM_OK)
        out->size = start;
    if (reuse && w.fits && set->one_fit->mean == w.fits[0].mean)
        memset(&w.fits[0], 0, sizeof(w.fits[0])); /* the caller's */
    if (w.fits)
        for (g = 0; g < num_groups; g++)
            stm__traj_fit_free(mem, &w.fits[g]);
    if (w.codes)
        for (g = 0; g < num_groups; g++)
            stm__traj_codes_free(mem, &w.codes[g]);
    stm__free(mem, w.fits);
    stm__free(mem, w.codes);
    stm__free(mem, w.sse);
    stm__free(mem, w.details);
    stm__free(mem, decoded);
    stm__free(mem, corr);
    return st;
}
