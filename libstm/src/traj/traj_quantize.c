/*
 * traj_quantize.c - the trajectory codec's tied quantization (traj_encode.h).
 *
 * Quantization with one step D (the "tied" step) and a factor c (f->bfac):
 *   coefficients        step D
 *   basis column j      step c D / S_j   (so S_j w_j is quantized with step c D)
 *   mean trajectory     step c D / sqrt(V_g)
 * so each part adds about 3 tau c^2 D^2 / 12 (basis, mean) or V_g k D^2 / 12
 * (coefficients) of squared error.
 *
 * c = 1 spends as much error on a basis value as on a coefficient; but a group's basis
 * and mean are 3 tau (k + 1) values against V_g k coefficients, coded once per segment,
 * and the coefficients' refit to the decoded basis (below) absorbs part of the basis
 * error.  The study in bench/prototypes/basis_cost (RESULTS.md) found the bits at equal
 * STED lowest at c = 3 to 4 (0.90-0.95x of c = 1 on six of the seven shared sets,
 * 0.99x vellum-cloth; c = 6 loses).  With this encoder (docs/codec.md) the same held
 * for STED targets and the visual default, while KG targets and the error bound spent
 * more bits at c = 3: KG is the squared error itself, which the coarser basis raises,
 * while STED and the normals see little of a basis error (one temporal noise per
 * column, spread over the vertices by their coefficients, so that neighbouring
 * vertices move alike: smooth along the surface, where coefficient noise is white).
 * So c = STM__TRAJ_BASIS_FACTOR_STED there and 1 otherwise (traj_codec.c).
 *
 * Component j is kept while S_j^2 / V_g, the variance of its coefficients, exceeds
 * KEEP_FACTOR times the quantization noise D^2 / 12: below that its coefficients
 * quantize to almost nothing.  The coefficients
 * are then fitted to the decoded basis and mean (least squares) and quantized.
 */
#include "traj/traj_encode.h"

#include <cblas.h>
#include <lapacke.h>
#include <math.h>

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
uint32_t stm__traj_components_at(const stm__traj_group_fit *f, double D)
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
stm_status stm__traj_quantize_group(const stm__mem *mem, const stm__frames_view *view,
                                 const stm__traj_group_fit *f, double D, stm__traj_codes *codes,
                                 double *sse, char *detail)
{
    size_t n3 = f->n3, i;
    uint32_t k = stm__traj_components_at(f, D), j, l, v0, cnt, v;
    double *mhat = NULL, *What = NULL, *rows = NULL, *Y = NULL, *H = NULL, *Hc = NULL;
    double maxabs = 0, xx = 0, e;
    float mean_step, step = (float)D;
    stm_status st;
    lapack_int info;

    /* The basis columns first: a column that quantizes to all zeros ends the basis
     * (the later ones have less energy still). */
    for (j = 0; j < k; j++) {
        double bs = f->bfac * D / sqrt(f->sv2[j]);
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
    mean_step = (float)(f->bfac * D / sqrt((double)f->nv));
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
        float bs = (float)(f->bfac * D / sqrt(f->sv2[j]));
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
        stm__traj_gather(view, f, v0, cnt, rows);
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
double stm__traj_model_sse(const stm__traj_group_fit *fits, uint32_t G, double D)
{
    double e = 0;
    uint32_t g, j;
    for (g = 0; g < G; g++) {
        const stm__traj_group_fit *f = &fits[g];
        uint32_t k = stm__traj_components_at(f, D);
        double kept = 0;
        for (j = 0; j < k; j++)
            kept += f->sv2[j];
        e += (f->total - kept > 0 ? f->total - kept : 0) +
             ((double)f->nv * k + (double)f->n3 * (k + 1) * f->bfac * f->bfac) * D * D / 12.0;
    }
    return e;
}

