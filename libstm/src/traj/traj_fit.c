/*
 * traj_fit.c - the trajectory codec's PCA of one vertex group (traj_encode.h): the Gram
 * matrix of the smaller side (3 tau or V_g), accumulated over chunks of gathered rows,
 * and its eigendecomposition; or, given a temporal subspace from a one-group fit of
 * the same frames, the PCA inside it (which makes trying groupings cheap).
 */
#include "linalg.h"
#include "traj/traj_encode.h"

#include <cblas.h>
#include <math.h>

/* Rows [v0, v0 + cnt) of the group's trajectory matrix, row-major cnt x n3. */
void stm__traj_gather(const stm__frames_view *view, const stm__traj_group_fit *f, uint32_t v0, uint32_t cnt,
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

void stm__traj_fit_free(const stm__mem *mem, stm__traj_group_fit *f)
{
    stm__free(mem, f->mean);
    stm__free(mem, f->sv2);
    stm__free(mem, f->W);
    stm__free(mem, f->U);
    f->mean = f->sv2 = f->W = f->U = NULL;
    f->w_done = 0;
}

void stm__traj_fit_basis(stm__traj_group_fit *f, uint32_t k)
{
    uint32_t j, R = f->R;
    if (k > f->r)
        k = f->r;
    for (j = f->w_done; j < k; j++)
        cblas_dgemv(CblasColMajor, CblasNoTrans, (int)f->n3, (int)R, 1.0, f->P, (int)f->n3,
                    f->U + (size_t)(R - 1 - j) * R, 1, 0.0, f->W + (size_t)j * f->n3, 1);
    if (k > f->w_done)
        f->w_done = k;
}

/* The eigendecomposition of a group's Gram matrix (side x side, destroyed: its
 * columns become the eigenvectors, increasing): f->r, the count of components with
 * energy, and f->sv2 (decreasing) are set and f->W is allocated (r columns of n3),
 * for the caller to fill from the eigenvectors gram + (side - 1 - j) * side. */
static stm_status eigen_components(const stm__mem *mem, double *gram, double *ev,
                                   uint32_t side, stm__traj_group_fit *f, char *detail)
{
    uint32_t r, j;
    int info;
    stm_status st = stm__syevd(mem, 'V', side, gram, ev, &info);
    if (st == STM_ERROR_OUT_OF_MEMORY)
        return stm__fail(detail, st, "out of memory (codec 3: the eigensolver of a %u x %u "
                                     "Gram matrix)", side, side);
    if (st != STM_OK)
        return stm__fail(detail, st, "codec 3: the eigensolver failed (%d)", info);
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
stm_status stm__traj_fit_in(const stm__mem *mem, const stm__frames_view *view, stm__traj_group_fit *f,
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
            stm__traj_gather(view, f, v0, cnt, rows);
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
    /* The basis P U, column by column when asked for: a group keeps far fewer
     * components than the subspace has (samba, 16 groups: 5-15 of 98-188). */
    f->P = P;
    f->U = gram;
    f->R = R;
    f->w_done = 0;
    gram = NULL;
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
stm_status stm__traj_fit(const stm__mem *mem, const stm__frames_view *view, stm__traj_group_fit *f,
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
        stm__traj_gather(view, f, v0, cnt, rows);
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
            stm__traj_gather(view, f, v0, cnt, rows);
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
        stm__traj_gather(view, f, 0, nv, full);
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
    f->w_done = f->r;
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

