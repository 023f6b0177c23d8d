/*
 * traj_encode.c - the encoder side of codec 3 (traj.h, docs/codec.md): the PCA of a
 * group in trajectory space, the tied quantization, the rate control and, in the
 * error-bounded mode, the residual correction.
 *
 * For a group of V_g vertices and tau frames, X is the V_g x 3 tau matrix whose row
 * v is the trajectory of vertex v (x, y, z of frame 0, then of frame 1, ...).  With
 * m the mean row and X0 = X - 1 m^T = U S W^T, the basis is W (3 tau x k) and the
 * coefficients U S (V_g x k).  X is never formed: rows are gathered from the frame
 * buffer in chunks, so memory is the buffer plus O(V_g k + (3 tau)^2).
 *
 * Quantization with one step D (the "tied" step):
 *   coefficients        step D
 *   basis column j      step D / S_j     (so S_j w_j is quantized with step D)
 *   mean trajectory     step D / sqrt(V_g)
 * so each part adds about 3 tau D^2 / 12 (basis, mean) or V_g k D^2 / 12
 * (coefficients) of squared error.  Component j is kept while S_j^2 / V_g, the
 * variance of its coefficients, exceeds KEEP_FACTOR times the quantization noise
 * D^2 / 12: below that its coefficients quantize to almost nothing.  The coefficients
 * are then fitted to the decoded basis and mean (least squares) and quantized.
 *
 * The rate control (by target KG or STED) searches D: a noise model gives a first
 * D, then closed-loop evaluations of the true error of the decoded segment move it
 * to the coarsest step that meets the target.
 */
#include "parallel.h"
#include "coding/range_coder.h"
#include "traj/traj.h"

#include <cblas.h>
#include <float.h>
#include <lapacke.h>
#include <math.h>

/* Choice: the study in issue #8 found 3-10 to work; 4 measured best on the shared
 * data for KG (docs/codec.md).  The STED search passes larger factors too
 * (stm__traj_settings.keep_factor): fewer components at a finer step trade white
 * coefficient noise, which STED punishes, for smooth truncation error. */
#define KEEP_FACTOR 4.0
#define GATHER_ROWS 2048
/* Rows of the gather buffer of a group of nv vertices. */
#define CHUNK_ROWS(nv) ((nv) < GATHER_ROWS ? (nv) : GATHER_ROWS)
/* Frames per correction chunk of the error-bounded mode. */
#define CORR_CHUNK 16

typedef struct group_fit {
    const uint32_t *verts;
    uint32_t nv, tau;
    size_t n3;
    double *mean;        /* n3 */
    uint32_t r;          /* available components */
    double *sv2;         /* r squared singular values, decreasing */
    double *W;           /* r columns of n3: W[j * n3 + i] */
    double total;        /* ||X0||^2 */
    double keep;         /* the keep factor of components_at */
} group_fit;

/* Rows [v0, v0 + cnt) of the group's trajectory matrix, row-major cnt x n3. */
static void gather(const stm__frames_view *view, const group_fit *f, uint32_t v0, uint32_t cnt,
                   double *out)
{
    uint32_t v, t, b, bn;
    /* In blocks of 16 rows, so that the rows being written stay in cache. */
    for (b = 0; b < cnt; b += bn) {
        bn = cnt - b < 16 ? cnt - b : 16;
        for (t = 0; t < f->tau; t++) {
            const float *fr = view->frames + (size_t)t * view->stride;
            for (v = b; v < b + bn; v++) {
                const float *p = fr + 3 * (size_t)f->verts[v0 + v];
                double *o = out + (size_t)v * f->n3 + 3 * (size_t)t;
                o[0] = p[0];
                o[1] = p[1];
                o[2] = p[2];
            }
        }
    }
}

static void group_fit_free(const stm__mem *mem, group_fit *f)
{
    stm__free(mem, f->mean);
    stm__free(mem, f->sv2);
    stm__free(mem, f->W);
    f->mean = f->sv2 = f->W = NULL;
}

/* The eigendecomposition of a group's Gram matrix (side x side, destroyed: its
 * columns become the eigenvectors, increasing): f->r, the count of components with
 * energy, and f->sv2 (decreasing) are set and f->W is allocated (r columns of n3),
 * for the caller to fill from the eigenvectors gram + (side - 1 - j) * side. */
static stm_status eigen_components(const stm__mem *mem, double *gram, double *ev,
                                   uint32_t side, group_fit *f, char *detail)
{
    uint32_t r, j;
    lapack_int info = LAPACKE_dsyevd(LAPACK_COL_MAJOR, 'V', 'U', (lapack_int)side, gram,
                                     (lapack_int)side, ev);
    if (info != 0)
        return stm__fail(detail, STM_ERROR_NUMERIC, "codec 3: the eigensolver failed (%d)",
                         (int)info);
    for (r = 0; r < side && ev[side - 1 - r] > 1e-13 * (ev[side - 1] > 0 ? ev[side - 1] : 0);)
        r++;
    f->r = r;
    f->sv2 = (double *)stm__alloc_array(mem, (size_t)r + 1, sizeof(double));
    f->W = (double *)stm__alloc_array(mem, (size_t)r * f->n3 + 1, sizeof(double));
    if (!f->sv2 || !f->W)
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY,
                         "out of memory (codec 3: the PCA of %u vertices x %u frames)", f->nv,
                         f->tau);
    for (j = 0; j < r; j++)
        f->sv2[j] = ev[side - 1 - j];
    return STM_OK;
}

/* The PCA of one group inside a given temporal subspace P (n3 x R, orthonormal
 * columns): Z = X0 P (V_g x R), the eigenvectors U of Z^T Z give the basis P U. */
static stm_status fit_group_in(const stm__mem *mem, const stm__frames_view *view, group_fit *f,
                               const double *P, uint32_t R, char *detail)
{
    size_t n3 = f->n3, i;
    uint32_t v0, cnt, j, nv = f->nv;
    double *rows = NULL, *Z = NULL, *gram = NULL, *ev = NULL;
    stm_status st = STM_OK;
    f->mean = (double *)stm__calloc_array(mem, n3, sizeof(double));
    rows = (double *)stm__alloc_array(mem, (size_t)CHUNK_ROWS(f->nv) * n3, sizeof(double));
    Z = (double *)stm__alloc_array(mem, (size_t)CHUNK_ROWS(nv) * R + n3 + R, sizeof(double));
    gram = (double *)stm__calloc_array(mem, (size_t)R * R + 1, sizeof(double));
    ev = (double *)stm__alloc_array(mem, (size_t)R + 1, sizeof(double));
    if (!f->mean || !rows || !Z || !gram || !ev)
        goto oom;
    /* One pass over the rows: with m the mean, Z = X P - 1 (P^T m)^T, so
     * Z^T Z = (X P)^T (X P) - n (P^T m)(P^T m)^T and ||X0||^2 = ||X||^2 - n ||m||^2. */
    {
        double sumsq = 0, *mP = Z + (size_t)CHUNK_ROWS(nv) * R;
        for (v0 = 0; v0 < nv; v0 += cnt) {
            cnt = nv - v0 < GATHER_ROWS ? nv - v0 : GATHER_ROWS;
            gather(view, f, v0, cnt, rows);
            for (j = 0; j < cnt; j++)
                for (i = 0; i < n3; i++) {
                    double x = rows[(size_t)j * n3 + i];
                    f->mean[i] += x;
                    sumsq += x * x;
                }
            cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasTrans, (int)cnt, (int)R, (int)n3, 1.0,
                        rows, (int)n3, P, (int)n3, 0.0, Z, (int)R);
            cblas_dsyrk(CblasColMajor, CblasUpper, CblasNoTrans, (int)R, (int)cnt, 1.0, Z,
                        (int)R, 1.0, gram, (int)R);
        }
        for (i = 0; i < n3; i++) {
            f->mean[i] /= nv;
            sumsq -= nv * f->mean[i] * f->mean[i];
        }
        f->total = sumsq > 0 ? sumsq : 0;
        cblas_dgemv(CblasColMajor, CblasTrans, (int)n3, (int)R, 1.0, P, (int)n3, f->mean, 1,
                    0.0, mP, 1);
        cblas_dsyr(CblasColMajor, CblasUpper, (int)R, -(double)nv, mP, 1, gram, (int)R);
    }
    if ((st = eigen_components(mem, gram, ev, R, f, detail)) != STM_OK)
        goto done;
    for (j = 0; j < f->r; j++) {
        cblas_dgemv(CblasColMajor, CblasNoTrans, (int)n3, (int)R, 1.0, P, (int)n3,
                    gram + (size_t)(R - 1 - j) * R, 1, 0.0, f->W + (size_t)j * n3, 1);
    }
    goto done;
oom:
    st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY,
                   "out of memory (codec 3: the PCA of %u vertices x %u frames)", nv, f->tau);
done:
    stm__free(mem, rows);
    stm__free(mem, Z);
    stm__free(mem, gram);
    stm__free(mem, ev);
    return st;
}

/* The trajectory-space PCA of one group: mean, squared singular values and basis. */
static stm_status fit_group(const stm__mem *mem, const stm__frames_view *view, group_fit *f,
                            char *detail)
{
    size_t n3 = f->n3, i;
    uint32_t v0, cnt, j, nv = f->nv, side;
    double *rows = NULL, *gram = NULL, *ev = NULL, *full = NULL;
    stm_status st = STM_OK;

    f->mean = (double *)stm__calloc_array(mem, n3, sizeof(double));
    rows = (double *)stm__alloc_array(mem, (size_t)CHUNK_ROWS(f->nv) * n3, sizeof(double));
    side = (uint32_t)(n3 <= nv ? n3 : nv);
    gram = (double *)stm__calloc_array(mem, (size_t)side * side, sizeof(double));
    ev = (double *)stm__alloc_array(mem, (size_t)side + 1, sizeof(double));
    if (!f->mean || !rows || !gram || !ev)
        goto oom;
    for (v0 = 0; v0 < nv; v0 += cnt) {
        cnt = nv - v0 < GATHER_ROWS ? nv - v0 : GATHER_ROWS;
        gather(view, f, v0, cnt, rows);
        for (j = 0; j < cnt; j++)
            for (i = 0; i < n3; i++)
                f->mean[i] += rows[(size_t)j * n3 + i];
    }
    for (i = 0; i < n3; i++)
        f->mean[i] /= nv;
    if (n3 <= nv) {
        /* Gram of the columns: G = X0^T X0 (n3 x n3), accumulated chunk by chunk. */
        for (v0 = 0; v0 < nv; v0 += cnt) {
            cnt = nv - v0 < GATHER_ROWS ? nv - v0 : GATHER_ROWS;
            gather(view, f, v0, cnt, rows);
            for (j = 0; j < cnt; j++)
                for (i = 0; i < n3; i++)
                    rows[(size_t)j * n3 + i] -= f->mean[i];
            cblas_dsyrk(CblasColMajor, CblasUpper, CblasNoTrans, (int)n3, (int)cnt, 1.0, rows,
                        (int)n3, 1.0, gram, (int)n3);
        }
    } else {
        /* Fewer vertices than coordinates: the Gram of the rows, X0 X0^T (nv x nv). */
        full = (double *)stm__alloc_array(mem, (size_t)nv * n3, sizeof(double));
        if (!full)
            goto oom;
        gather(view, f, 0, nv, full);
        for (j = 0; j < nv; j++)
            for (i = 0; i < n3; i++)
                full[(size_t)j * n3 + i] -= f->mean[i];
        cblas_dsyrk(CblasColMajor, CblasUpper, CblasTrans, (int)nv, (int)n3, 1.0, full,
                    (int)n3, 0.0, gram, (int)nv);
    }
    f->total = 0;
    for (i = 0; i < side; i++)
        f->total += gram[i * side + i];
    if ((st = eigen_components(mem, gram, ev, side, f, detail)) != STM_OK)
        goto done;
    for (j = 0; j < f->r; j++) {
        const double *vec = gram + (size_t)(side - 1 - j) * side;
        if (n3 <= nv) {
            memcpy(f->W + (size_t)j * n3, vec, n3 * sizeof(double));
        } else {
            /* w_j = X0^T u_j / S_j */
            double s = 1.0 / sqrt(f->sv2[j]);
            cblas_dgemv(CblasColMajor, CblasNoTrans, (int)n3, (int)nv, s, full, (int)n3, vec, 1,
                        0.0, f->W + (size_t)j * n3, 1);
        }
    }
    goto done;
oom:
    st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY,
                   "out of memory (codec 3: the PCA of %u vertices x %u frames)", nv, f->tau);
done:
    stm__free(mem, rows);
    stm__free(mem, gram);
    stm__free(mem, ev);
    stm__free(mem, full);
    return st;
}

static int32_t quantize(double x, double step)
{
    double q = floor(x / step + 0.5);
    if (q > STM__TRAJ_QMAX / 2)
        q = STM__TRAJ_QMAX / 2;
    if (q < -STM__TRAJ_QMAX / 2)
        q = -STM__TRAJ_QMAX / 2;
    return (int32_t)q;
}

/* Components kept at step D (the rule in the file comment). */
static uint32_t components_at(const group_fit *f, double D)
{
    uint32_t k = 0;
    while (k < f->r && f->sv2[k] / f->nv > f->keep * D * D / 12.0)
        k++;
    return k;
}

/*
 * Quantizes the group at step D into codes (allocated here) and returns the exact
 * squared error of the decoded group in *sse (up to float32 rounding of the
 * reconstruction).
 */
static stm_status quantize_group(const stm__mem *mem, const stm__frames_view *view,
                                 const group_fit *f, double D, stm__traj_codes *codes,
                                 double *sse, char *detail)
{
    size_t n3 = f->n3, i;
    uint32_t k = components_at(f, D), j, l, v0, cnt, v;
    double *mhat = NULL, *What = NULL, *rows = NULL, *Y = NULL, *H = NULL, *Hc = NULL;
    double maxabs = 0, xx = 0, e;
    float mean_step, step = (float)D;
    stm_status st;
    lapack_int info;

    /* The basis columns first: a column that quantizes to all zeros ends the basis
     * (the later ones have less energy still). */
    for (j = 0; j < k; j++) {
        double bs = D / sqrt(f->sv2[j]);
        int any = 0;
        for (i = 0; i < n3 && !any; i++)
            any = quantize(f->W[(size_t)j * n3 + i], (float)bs) != 0;
        if (!any)
            break;
    }
    k = j;
    st = stm__traj_codes_alloc(mem, codes, f->nv, f->tau, k);
    if (st != STM_OK)
        return stm__fail(detail, st, "out of memory (codec 3 codes)");
    codes->step = step;
    for (i = 0; i < n3; i++)
        if (fabs(f->mean[i]) > maxabs)
            maxabs = fabs(f->mean[i]);
    mean_step = (float)(D / sqrt((double)f->nv));
    if (maxabs / mean_step > STM__TRAJ_QMAX / 4)
        mean_step = (float)(maxabs / (STM__TRAJ_QMAX / 4));
    codes->mean_step = mean_step;
    mhat = (double *)stm__alloc_array(mem, n3, sizeof(double));
    What = (double *)stm__alloc_array(mem, n3 * k + 1, sizeof(double));
    rows = (double *)stm__alloc_array(mem, (size_t)CHUNK_ROWS(f->nv) * n3, sizeof(double));
    Y = (double *)stm__calloc_array(mem, (size_t)f->nv * k + 1, sizeof(double));
    H = (double *)stm__calloc_array(mem, (size_t)k * k + 1, sizeof(double));
    Hc = (double *)stm__calloc_array(mem, (size_t)k * k + 1, sizeof(double));
    if (!mhat || !What || !rows || !Y || !H || !Hc) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (codec 3)");
        goto done;
    }
    for (i = 0; i < n3; i++) {
        codes->mean_q[i] = quantize(f->mean[i], mean_step);
        mhat[i] = (double)((float)codes->mean_q[i] * mean_step);
    }
    for (j = 0; j < k; j++) {
        float bs = (float)(D / sqrt(f->sv2[j]));
        codes->basis_step[j] = bs;
        for (i = 0; i < n3; i++) {
            int32_t q = quantize(f->W[(size_t)j * n3 + i], bs);
            codes->basis_q[(size_t)j * n3 + i] = q;
            What[i * k + j] = (double)((float)q * bs); /* row-major n3 x k */
        }
    }
    /* Y = (X - 1 mhat^T) What and ||X - 1 mhat^T||^2, chunk by chunk. */
    for (v0 = 0; v0 < f->nv; v0 += cnt) {
        cnt = f->nv - v0 < GATHER_ROWS ? f->nv - v0 : GATHER_ROWS;
        gather(view, f, v0, cnt, rows);
        for (v = 0; v < cnt; v++)
            for (i = 0; i < n3; i++) {
                double d = rows[(size_t)v * n3 + i] - mhat[i];
                rows[(size_t)v * n3 + i] = d;
                xx += d * d;
            }
        if (k)
            cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)cnt, (int)k, (int)n3,
                        1.0, rows, (int)n3, What, (int)k, 0.0, Y + (size_t)v0 * k, (int)k);
    }
    e = xx;
    if (k) {
        /* H = What^T What; the least-squares coefficients solve H c_v = y_v. */
        cblas_dsyrk(CblasColMajor, CblasUpper, CblasNoTrans, (int)k, (int)n3, 1.0, What,
                    (int)k, 0.0, H, (int)k);
        for (j = 0; j < k; j++)
            for (l = j; l < k; l++)
                H[(size_t)j * k + l] = H[(size_t)l * k + j]; /* full symmetric copy */
        memcpy(Hc, H, (size_t)k * k * sizeof(double));
        for (j = 0; j < k; j++)
            Hc[(size_t)j * k + j] *= 1.0 + 1e-12;
        info = LAPACKE_dpotrf(LAPACK_COL_MAJOR, 'U', (lapack_int)k, Hc, (lapack_int)k);
        if (info == 0) {
            /* Y is row-major nv x k, i.e. column-major k x nv: one right-hand side
             * per vertex.  Solve into a copy, keep Y for the error. */
            double *C = rows; /* reuse as scratch when large enough */
            double *Cown = NULL;
            size_t need = (size_t)f->nv * k;
            if (need > (size_t)CHUNK_ROWS(f->nv) * n3) {
                Cown = (double *)stm__alloc_array(mem, need, sizeof(double));
                if (!Cown) {
                    st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (codec 3)");
                    goto done;
                }
                C = Cown;
            }
            memcpy(C, Y, need * sizeof(double));
            info = LAPACKE_dpotrs(LAPACK_COL_MAJOR, 'U', (lapack_int)k, (lapack_int)f->nv, Hc,
                                  (lapack_int)k, C, (lapack_int)k);
            if (info == 0) {
                /* Quantize; error = xx - 2 c.y + c^T H c, per vertex. */
                for (v = 0; v < f->nv; v++) {
                    double cy = 0, chc = 0;
                    const double *yv = Y + (size_t)v * k;
                    double *cv = C + (size_t)v * k;
                    for (j = 0; j < k; j++) {
                        int32_t q = quantize(cv[j], step);
                        codes->coeff_q[(size_t)j * f->nv + v] = q;
                        cv[j] = (double)((float)q * step);
                        cy += cv[j] * yv[j];
                    }
                    for (j = 0; j < k; j++) {
                        double hj = 0;
                        for (l = 0; l < k; l++)
                            hj += H[(size_t)j * k + l] * cv[l];
                        chc += cv[j] * hj;
                    }
                    e += chc - 2 * cy;
                }
            }
            stm__free(mem, Cown);
        }
        if (info != 0) {
            st = stm__fail(detail, STM_ERROR_NUMERIC,
                           "codec 3: the decoded basis is singular (%d)", (int)info);
            goto done;
        }
    }
    *sse = e > 0 ? e : 0;
done:
    stm__free(mem, mhat);
    stm__free(mem, What);
    stm__free(mem, rows);
    stm__free(mem, Y);
    stm__free(mem, H);
    stm__free(mem, Hc);
    if (st != STM_OK)
        stm__traj_codes_free(mem, codes);
    return st;
}

/* The noise model of the file comment: the squared error expected at step D. */
static double model_sse(const group_fit *fits, uint32_t G, double D)
{
    double e = 0;
    uint32_t g, j;
    for (g = 0; g < G; g++) {
        const group_fit *f = &fits[g];
        uint32_t k = components_at(f, D);
        double kept = 0;
        for (j = 0; j < k; j++)
            kept += f->sv2[j];
        e += (f->total - kept > 0 ? f->total - kept : 0) +
             ((double)f->nv * k + (double)f->n3 * (k + 1)) * D * D / 12.0;
    }
    return e;
}

/* ---- the segment ---- */

typedef struct seg_work {
    const stm__mem *mem;
    const stm__frames_view *view;
    const stm__graph *graph;
    const stm__tri_mesh *tri;
    uint32_t G;
    group_fit *fits;
    stm__traj_codes *codes;   /* per group, for the current D */
    double *sse;              /* per group */
    char (*details)[STM__DETAIL_SIZE];
    double D;
    double D_min;             /* the finest step worth trying: float32 resolution */
    double max_abs;           /* the largest |coordinate| of the segment */
    const double *prior;      /* stm__traj_settings.prior */
    uint32_t prior_rank;
    double floor_sse;         /* the squared error of float32 rounding, about */
} seg_work;

static stm_status fit_task(void *ctx, uint32_t g)
{
    seg_work *w = (seg_work *)ctx;
    if (w->prior)
        return fit_group_in(w->mem, w->view, &w->fits[g], w->prior, w->prior_rank,
                            w->details[g]);
    return fit_group(w->mem, w->view, &w->fits[g], w->details[g]);
}

static stm_status quantize_task(void *ctx, uint32_t g)
{
    seg_work *w = (seg_work *)ctx;
    stm__traj_codes_free(w->mem, &w->codes[g]);
    return quantize_group(w->mem, w->view, &w->fits[g], w->D, &w->codes[g], &w->sse[g],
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
 * frame-major) with the decoder's own reconstruction. */
static stm_status decode_codes(seg_work *w, float *out, char *detail)
{
    uint32_t g, t, v;
    size_t fv = 3 * (size_t)w->view->num_vertices;
    float *scratch = (float *)stm__alloc_array(w->mem, 3 * STM__TRAJ_CHUNK, sizeof(float));
    float *rows = NULL;
    stm_status st = STM_OK;
    uint32_t largest = 0;
    for (g = 0; g < w->G; g++)
        if (w->fits[g].nv > largest)
            largest = w->fits[g].nv;
    rows = (float *)stm__alloc_array(w->mem, 3 * (size_t)largest, sizeof(float));
    if (!scratch || !rows) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (codec 3)");
        goto done;
    }
    for (g = 0; g < w->G && st == STM_OK; g++) {
        stm__traj_group dg;
        const group_fit *f = &w->fits[g];
        st = stm__traj_codes_dequantize(w->mem, &w->codes[g], &dg);
        if (st != STM_OK) {
            stm__fail(detail, st, "out of memory (codec 3)");
            break;
        }
        for (t = 0; t < f->tau; t++) {
            float *fr = out + (size_t)t * fv;
            stm__traj_reconstruct(&dg, t, rows, scratch);
            if (w->G == 1) {
                memcpy(fr, rows, 3 * (size_t)f->nv * sizeof(float));
                continue;
            }
            for (v = 0; v < f->nv; v++)
                memcpy(fr + 3 * (size_t)f->verts[v], rows + 3 * (size_t)v, 3 * sizeof(float));
        }
        stm__traj_group_free(w->mem, &dg);
    }
done:
    stm__free(w->mem, scratch);
    stm__free(w->mem, rows);
    return st;
}

/* The payload: flags, the groups, and the correction block when corr != NULL. */
static stm_status write_payload(seg_work *w, const int32_t *corr, float corr_step,
                                stm__buf *out, char *detail)
{
    uint32_t g;
    stm_status st = STM_OK;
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
        st = stm__traj_write_group(w->mem, &w->codes[g], &trav, min_stream, out, detail);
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
        if (model_sse(w->fits, w->G, mid) > target)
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
    s = (float)(2 * Ep);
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
    w.fits = (group_fit *)stm__calloc_array(mem, num_groups, sizeof(group_fit));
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
    }
    if (set->prior && set->prior_rank > 0) {
        w.prior = set->prior;
        w.prior_rank = set->prior_rank;
    }
    st = stm__parallel_for(threads, num_groups, fit_task, &w);
    if (st != STM_OK) {
        first_detail(&w, st, detail);
        goto done;
    }
    {
        /* Steps below the float32 resolution of the coordinates buy nothing; errors
         * below float32 rounding cannot be asked for (a KG target on a point, whose
         * KG denominator is 0, means "as exact as float32"). */
        double m = w.max_abs = max_abs(view);
        w.D_min = m > 0 ? m * FLT_EPSILON : 1e-30;
        w.floor_sse = (double)frame_floats * view->tau * (m * FLT_EPSILON) * (m * FLT_EPSILON);
    }
    if (set->target_sted > 0 || set->max_error > 0) {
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
            w.D = set->max_error * factors[f];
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
        }
        if (st == STM_OK)
            st = write_payload(&w, NULL, 0, out, detail);
    }
    if (st == STM_OK)
        for (g = 0; g < num_groups; g++)
            components[g] = w.codes[g].k;
    if (st == STM_OK && set->export_basis && num_groups == 1) {
        const group_fit *f = &w.fits[0];
        uint32_t k = w.codes[0].k, R = k + 32 > 2 * k ? k + 32 : 2 * k;
        if (R > f->r)
            R = f->r;
        *set->export_basis = NULL;
        *set->export_rank = 0;
        if (R > 0) {
            *set->export_basis = (double *)stm__alloc_array(mem, (size_t)R * f->n3,
                                                            sizeof(double));
            if (!*set->export_basis) {
                st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (codec 3)");
                goto done;
            }
            memcpy(*set->export_basis, f->W, (size_t)R * f->n3 * sizeof(double));
            *set->export_rank = R;
        }
    }
done:
    if (st != STM_OK)
        out->size = start;
    if (w.fits)
        for (g = 0; g < num_groups; g++)
            group_fit_free(mem, &w.fits[g]);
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
