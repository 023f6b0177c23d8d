/*
 * pca.c - Section 4.4, Eq. 5 of the paper: for vertex group L(delta)_ij of temporal
 * segment tau_i, X^ = X - mean ~= A_ij B_ij with A (3|V_g| x k) the score matrix and
 * B (k x |tau_i|) the coefficient matrix; k from the information persistence rate
 * omega.
 *
 * Choices the paper leaves open (docs/paper-notes.md):
 *  - The mean removed is the per-frame, per-axis centroid of the group (3 values a
 *    frame).  Eq. 8 counts one mean value per frame mixing x, y and z, which makes the
 *    coder depend on where the mesh sits in space.
 *  - omega is a fraction of the energy, sum of squared singular values.
 *  - The PCA is computed from the tau x tau Gram matrix X^T X (LAPACK dsyevd) when the
 *    group has at least as many rows as frames, accumulated in double from float rows
 *    in chunks so that no double copy of the block is made; otherwise from the thin
 *    SVD of X itself (LAPACK dgesdd).  Both give A = U_k S_k and B = V_k^T.
 */
#include "linalg.h"
#include "paper/pca.h"

#include <cblas.h>
#include <lapacke.h>
#include <math.h>

/* Rows gathered per chunk when accumulating products in double. */
#define STM__CHUNK_VERTICES 512

stm_status stm__pca_group_alloc(const stm__mem *mem, stm__pca_group *g, uint32_t n,
                                uint32_t tau, uint32_t k)
{
    g->n = n;
    g->tau = tau;
    g->k = k;
    g->centre = (float *)stm__alloc_array(mem, (size_t)tau * 3, sizeof(float));
    g->score = (float *)stm__alloc_array(mem, (size_t)k * n + 1, sizeof(float));
    g->coeff = (float *)stm__alloc_array(mem, (size_t)tau * k + 1, sizeof(float));
    if (!g->centre || !g->score || !g->coeff) {
        stm__pca_group_free(mem, g);
        return STM_ERROR_OUT_OF_MEMORY;
    }
    return STM_OK;
}

void stm__pca_group_free(const stm__mem *mem, stm__pca_group *g)
{
    stm__free(mem, g->centre);
    stm__free(mem, g->score);
    stm__free(mem, g->coeff);
    g->centre = g->score = g->coeff = NULL;
}

uint32_t stm__components_for_omega(const double *ev_desc, uint32_t count, double omega)
{
    double total = 0.0, acc = 0.0;
    uint32_t k;
    for (k = 0; k < count; k++)
        total += ev_desc[k] > 0 ? ev_desc[k] : 0.0;
    if (!(total > 0.0))
        return 0;
    for (k = 0; k < count; k++) {
        acc += ev_desc[k] > 0 ? ev_desc[k] : 0.0;
        /* A relative slack keeps omega = 1 from asking for rounding noise. */
        if (acc >= omega * total * (1.0 - 1e-12))
            return k + 1;
    }
    return count;
}

/* Gathers the centred rows of vertices list[first .. first+count-1] into the
 * column-major (3*count) x tau double matrix d (leading dimension 3*count).  The
 * centre is given in float (fc) or in double (dc); the other is NULL. */
static void gather_rows_centred(const stm__frames_view *view, const float *fc,
                                const double *dc, const uint32_t *list, uint32_t first,
                                uint32_t count, double *d)
{
    uint32_t t, i;
    size_t ld = 3 * (size_t)count;
    for (t = 0; t < view->tau; t++) {
        const float *f = view->frames + t * view->stride;
        const double cx = fc ? fc[3 * t] : dc[3 * t];
        const double cy = fc ? fc[3 * t + 1] : dc[3 * t + 1];
        const double cz = fc ? fc[3 * t + 2] : dc[3 * t + 2];
        double *col = d + t * ld;
        for (i = 0; i < count; i++) {
            const float *p = f + 3 * (size_t)list[first + i];
            col[3 * i] = (double)p[0] - cx;
            col[3 * i + 1] = (double)p[1] - cy;
            col[3 * i + 2] = (double)p[2] - cz;
        }
    }
}

static void gather_rows(const stm__frames_view *view, const float *centre,
                        const uint32_t *list, uint32_t first, uint32_t count, double *d)
{
    gather_rows_centred(view, centre, NULL, list, first, count, d);
}

/* Accumulates the upper triangle of X^T X for the centred rows of `list` into the
 * tau x tau matrix gram, in chunks of rows (d holds one chunk). */
static void accumulate_gram(const stm__frames_view *view, const float *fc, const double *dc,
                            const uint32_t *list, uint32_t count, uint32_t chunk, double *d,
                            double *gram)
{
    uint32_t first;
    for (first = 0; first < count; first += chunk) {
        uint32_t n = count - first < chunk ? count - first : chunk;
        gather_rows_centred(view, fc, dc, list, first, n, d);
        cblas_dsyrk(CblasColMajor, CblasUpper, CblasTrans, (int)view->tau, (int)(3 * n), 1.0,
                    d, (int)(3 * n), 1.0, gram, (int)view->tau);
    }
}

/*
 * Section 4.4, "Boundary consistency": the basis is fitted on the group and its
 * eta-ring, but only the group's rows are stored, and the error that matters is the
 * group's.  Choice: k is raised, if needed, until the owned rows keep omega of their
 * own energy in the fitted basis (w: tau x m, orthonormal columns in decreasing
 * order; gram_own: upper triangle of the owned rows' Gram).  This keeps the bound
 * KG <= 100 sqrt(1 - omega) of a single group for any grouping.
 */
static uint32_t components_for_own(const double *gram_own, const double *w, uint32_t tau,
                                   uint32_t m, double omega, uint32_t k_fit)
{
    double total = 0.0, acc = 0.0;
    uint32_t j, r, c;
    for (r = 0; r < tau; r++)
        total += gram_own[(size_t)r * tau + r];
    if (!(total > 0.0))
        return k_fit;
    for (j = 0; j < m; j++) {
        const double *v = w + (size_t)j * tau;
        double q = 0.0;
        /* v^T G v from the upper triangle (column-major: G[r + c*tau], r <= c). */
        for (c = 0; c < tau; c++) {
            double s = 0.0;
            for (r = 0; r < c; r++)
                s += gram_own[(size_t)c * tau + r] * v[r];
            q += 2.0 * s * v[c] + gram_own[(size_t)c * tau + c] * v[c] * v[c];
        }
        acc += q;
        if (j + 1 >= k_fit && acc >= omega * total * (1.0 - 1e-12))
            return j + 1;
    }
    return m;
}

/* The per-frame, per-axis centroid of the vertices `list`, in double (dc) or float
 * (fc); the other is NULL.  0 for an empty list. */
static void centroids(const stm__frames_view *view, const uint32_t *list, uint32_t count,
                      double *dc, float *fc)
{
    uint32_t t, i, a;
    for (t = 0; t < view->tau; t++) {
        const float *f = view->frames + t * view->stride;
        double s[3] = {0, 0, 0};
        for (i = 0; i < count; i++) {
            const float *p = f + 3 * (size_t)list[i];
            s[0] += p[0];
            s[1] += p[1];
            s[2] += p[2];
        }
        for (a = 0; a < 3; a++) {
            double c = count ? s[a] / count : 0.0;
            if (dc)
                dc[3 * t + a] = c;
            else
                fc[3 * t + a] = (float)c;
        }
    }
}

static void compute_centre(const stm__frames_view *view, const uint32_t *own,
                           uint32_t num_own, float *centre)
{
    centroids(view, own, num_own, NULL, centre);
}

/* Scores of the owned rows: A_own = Xc_own * W, W tau x k column-major (ld tau). */
static stm_status project_rows(const stm__mem *mem, const stm__frames_view *view,
                               const uint32_t *own, uint32_t num_own, const double *w,
                               uint32_t k, stm__pca_group *out)
{
    uint32_t tau = view->tau, first;
    size_t n = 3 * (size_t)num_own;
    uint32_t chunk = num_own < STM__CHUNK_VERTICES ? num_own : STM__CHUNK_VERTICES;
    double *d = (double *)stm__alloc_array(mem, 3 * (size_t)chunk * tau, sizeof(double));
    double *a = (double *)stm__alloc_array(mem, 3 * (size_t)chunk * k + 1, sizeof(double));
    if (!d || !a) {
        stm__free(mem, d);
        stm__free(mem, a);
        return STM_ERROR_OUT_OF_MEMORY;
    }
    for (first = 0; first < num_own; first += chunk) {
        uint32_t count = num_own - first < chunk ? num_own - first : chunk;
        int rows = (int)(3 * count);
        uint32_t j, r;
        gather_rows(view, out->centre, own, first, count, d);
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, rows, (int)k, (int)tau, 1.0,
                    d, rows, w, (int)tau, 0.0, a, rows);
        for (j = 0; j < k; j++)
            for (r = 0; r < (uint32_t)rows; r++)
                out->score[j * n + 3 * (size_t)first + r] = (float)a[(size_t)j * rows + r];
    }
    stm__free(mem, d);
    stm__free(mem, a);
    return STM_OK;
}

/* Gram route: G = Xc_fit^T Xc_fit (tau x tau), eigenvectors V, A = Xc_own V_k.
 * The fit rows are the owned ones plus `ring` (the eta-ring, possibly empty). */
static stm_status fit_by_gram(const stm__mem *mem, const stm__frames_view *view,
                              const uint32_t *own, uint32_t num_own, const uint32_t *ring,
                              uint32_t num_ring, double omega, stm__pca_group *out,
                              char *detail)
{
    uint32_t tau = view->tau, k, j, t, big = num_own > num_ring ? num_own : num_ring;
    uint32_t chunk = big < STM__CHUNK_VERTICES ? big : STM__CHUNK_VERTICES;
    double *gram = (double *)stm__calloc_array(mem, (size_t)tau * tau, sizeof(double));
    double *gram_own = NULL;
    double *ev = (double *)stm__alloc_array(mem, tau, sizeof(double));
    double *ev_desc = (double *)stm__alloc_array(mem, tau, sizeof(double));
    double *d = (double *)stm__alloc_array(mem, 3 * (size_t)chunk * tau, sizeof(double));
    double *w = NULL;
    stm_status st = STM_OK;
    int info;
    if (!gram || !ev || !ev_desc || !d) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (PCA of %u frames)",
                       tau);
        goto done;
    }
    accumulate_gram(view, out->centre, NULL, own, num_own, chunk, d, gram);
    if (num_ring > 0) {
        gram_own = (double *)stm__alloc_array(mem, (size_t)tau * tau, sizeof(double));
        if (!gram_own) {
            st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (PCA)");
            goto done;
        }
        memcpy(gram_own, gram, (size_t)tau * tau * sizeof(double));
        accumulate_gram(view, out->centre, NULL, ring, num_ring, chunk, d, gram);
    }
    stm__free(mem, d);
    d = NULL;
    st = stm__syevd(mem, 'V', tau, gram, ev, &info);
    if (st != STM_OK) {
        stm__fail(detail, st, st == STM_ERROR_OUT_OF_MEMORY
                                  ? "out of memory (eigensolver of a %u x %u Gram matrix)"
                                  : "LAPACK dsyevd failed on a %u x %u Gram matrix",
                  tau, tau);
        goto done;
    }
    /* dsyevd sorts ascending; components are taken from the top. */
    for (j = 0; j < tau; j++)
        ev_desc[j] = ev[tau - 1 - j];
    k = stm__components_for_omega(ev_desc, tau, omega);
    w = (double *)stm__alloc_array(mem, (size_t)tau * tau, sizeof(double));
    if (!w) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (PCA scores)");
        goto done;
    }
    for (j = 0; j < tau; j++)
        memcpy(w + (size_t)j * tau, gram + (size_t)(tau - 1 - j) * tau, tau * sizeof(double));
    if (gram_own)
        k = components_for_own(gram_own, w, tau, tau, omega, k);
    else if ((uint64_t)k > 3 * (uint64_t)num_own)
        k = 3 * num_own; /* the rest is rounding noise: the rank is at most 3|V_g| */
    out->score = (float *)stm__alloc_array(mem, (size_t)k * 3 * num_own + 1, sizeof(float));
    out->coeff = (float *)stm__alloc_array(mem, (size_t)tau * k + 1, sizeof(float));
    if (!out->score || !out->coeff) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (PCA scores)");
        goto done;
    }
    for (j = 0; j < k; j++)
        for (t = 0; t < tau; t++)
            out->coeff[(size_t)t * k + j] = (float)w[(size_t)j * tau + t];
    out->k = k;
    if (k > 0 && project_rows(mem, view, own, num_own, w, k, out) != STM_OK)
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (PCA scores)");
done:
    stm__free(mem, gram);
    stm__free(mem, gram_own);
    stm__free(mem, ev);
    stm__free(mem, ev_desc);
    stm__free(mem, d);
    stm__free(mem, w);
    return st;
}

/* SVD route for groups with fewer rows than frames: the thin SVD of Xc_fit itself
 * gives V; the owned scores are then Xc_own V_k as in the Gram route. */
static stm_status fit_by_svd(const stm__mem *mem, const stm__frames_view *view,
                             const uint32_t *own, uint32_t num_own, const uint32_t *fit,
                             uint32_t num_fit, double omega, stm__pca_group *out,
                             char *detail)
{
    uint32_t tau = view->tau, rows = 3 * num_fit, r, k, j, t;
    uint32_t m = rows < tau ? rows : tau;
    double *x = (double *)stm__alloc_array(mem, (size_t)rows * tau, sizeof(double));
    double *s = (double *)stm__alloc_array(mem, m, sizeof(double));
    double *vt = (double *)stm__alloc_array(mem, (size_t)m * tau, sizeof(double));
    double *ev = (double *)stm__alloc_array(mem, m, sizeof(double));
    double *w = NULL, *u = NULL;
    stm_status st = STM_OK;
    int info;
    if (!x || !s || !vt || !ev) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (SVD)");
        goto done;
    }
    gather_rows(view, out->centre, fit, 0, num_fit, x);
    /* Thin SVD, jobz 'S': U (rows x m) is computed but only V^T (m x tau) is used. */
    u = (double *)stm__alloc_array(mem, (size_t)rows * m, sizeof(double));
    if (!u) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (SVD)");
        goto done;
    }
    st = stm__gesdd(mem, rows, tau, x, s, u, rows, vt, m, &info);
    if (st != STM_OK) {
        stm__fail(detail, st, st == STM_ERROR_OUT_OF_MEMORY
                                  ? "out of memory (SVD of a %u x %u matrix)"
                                  : "LAPACK dgesdd failed on a %u x %u matrix",
                  rows, tau);
        goto done;
    }
    for (r = 0; r < m; r++)
        ev[r] = s[r] * s[r];
    k = stm__components_for_omega(ev, m, omega);
    w = (double *)stm__alloc_array(mem, (size_t)tau * m + 1, sizeof(double));
    if (!w) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (SVD)");
        goto done;
    }
    for (j = 0; j < m; j++)
        for (t = 0; t < tau; t++)
            w[(size_t)j * tau + t] = vt[(size_t)t * m + j]; /* row j of V^T */
    if (num_fit > num_own) {
        /* The owned rows are a subset of x's rows; their Gram decides k (see
         * components_for_own).  x was overwritten by dgesdd: gather again. */
        double *gram_own = (double *)stm__calloc_array(mem, (size_t)tau * tau, sizeof(double));
        if (!gram_own) {
            st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (SVD)");
            goto done;
        }
        accumulate_gram(view, out->centre, NULL, own, num_own, num_own, x, gram_own);
        k = components_for_own(gram_own, w, tau, m, omega, k);
        stm__free(mem, gram_own);
    }
    out->score = (float *)stm__alloc_array(mem, (size_t)k * 3 * num_own + 1, sizeof(float));
    out->coeff = (float *)stm__alloc_array(mem, (size_t)tau * k + 1, sizeof(float));
    if (!out->score || !out->coeff) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (SVD)");
        goto done;
    }
    for (j = 0; j < k; j++)
        for (t = 0; t < tau; t++)
            out->coeff[(size_t)t * k + j] = (float)w[(size_t)j * tau + t];
    out->k = k;
    if (k > 0 && project_rows(mem, view, own, num_own, w, k, out) != STM_OK)
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (SVD)");
done:
    stm__free(mem, x);
    stm__free(mem, u);
    stm__free(mem, s);
    stm__free(mem, vt);
    stm__free(mem, ev);
    stm__free(mem, w);
    return st;
}

stm_status stm__pca_fit(const stm__mem *mem, const stm__frames_view *view,
                        const uint32_t *own, uint32_t num_own, const uint32_t *fit,
                        uint32_t num_fit, double omega, stm__pca_group *out, char *detail)
{
    stm_status st;
    memset(out, 0, sizeof(*out));
    out->n = 3 * num_own;
    out->tau = view->tau;
    out->centre = (float *)stm__alloc_array(mem, (size_t)view->tau * 3, sizeof(float));
    if (!out->centre)
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (PCA)");
    compute_centre(view, own, num_own, out->centre);
    if ((uint64_t)3 * num_fit >= view->tau) {
        /* The ring: fit minus own (both sorted, own a subset of fit). */
        uint32_t *ring = NULL, num_ring = 0, i = 0, j;
        if (fit != own && num_fit > num_own) {
            ring = (uint32_t *)stm__alloc_array(mem, num_fit - num_own, sizeof(uint32_t));
            if (!ring) {
                stm__pca_group_free(mem, out);
                return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (PCA)");
            }
            for (j = 0; j < num_fit; j++) {
                if (i < num_own && own[i] == fit[j])
                    i++;
                else if (num_ring < num_fit - num_own)
                    ring[num_ring++] = fit[j];
            }
        }
        st = fit_by_gram(mem, view, own, num_own, ring, num_ring, omega, out, detail);
        stm__free(mem, ring);
    } else {
        st = fit_by_svd(mem, view, own, num_own, fit, num_fit, omega, out, detail);
    }
    if (st == STM_OK && (uint64_t)out->k > 3 * (uint64_t)num_own && fit != own) {
        /* A group this small (3|V_g| rows) has rank at most 3|V_g|, but a basis
         * fitted on its eta-ring too may need more components to keep omega of the
         * group's energy; more than 3|V_g| would be wasted bits (and the format does
         * not allow them).  Such a group is fitted on its own rows instead. */
        stm__pca_group_free(mem, out);
        return stm__pca_fit(mem, view, own, num_own, own, num_own, omega, out, detail);
    }
    if (st != STM_OK)
        stm__pca_group_free(mem, out);
    return st;
}

stm_status stm__pca_refit_coeff(const stm__mem *mem, const stm__frames_view *view,
                                const uint32_t *own, stm__pca_group *g, char *detail)
{
    uint32_t k = g->k, tau = view->tau, num_own = g->n / 3, first, j, t;
    uint32_t chunk = num_own < STM__CHUNK_VERTICES ? num_own : STM__CHUNK_VERTICES;
    double *ata, *atx, *d, *a;
    stm_status st = STM_OK;
    lapack_int info;
    if (k == 0)
        return STM_OK;
    ata = (double *)stm__calloc_array(mem, (size_t)k * k, sizeof(double));
    atx = (double *)stm__calloc_array(mem, (size_t)k * tau, sizeof(double));
    d = (double *)stm__alloc_array(mem, 3 * (size_t)chunk * tau, sizeof(double));
    a = (double *)stm__alloc_array(mem, 3 * (size_t)chunk * k, sizeof(double));
    if (!ata || !atx || !d || !a) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (coefficient fit)");
        goto done;
    }
    for (first = 0; first < num_own; first += chunk) {
        uint32_t count = num_own - first < chunk ? num_own - first : chunk;
        int rows = (int)(3 * count);
        uint32_t r;
        gather_rows(view, g->centre, own, first, count, d);
        for (j = 0; j < k; j++)
            for (r = 0; r < (uint32_t)rows; r++)
                a[(size_t)j * rows + r] = g->score[(size_t)j * g->n + 3 * (size_t)first + r];
        cblas_dsyrk(CblasColMajor, CblasUpper, CblasTrans, (int)k, rows, 1.0, a, rows, 1.0,
                    ata, (int)k);
        cblas_dgemm(CblasColMajor, CblasTrans, CblasNoTrans, (int)k, (int)tau, rows, 1.0, a,
                    rows, d, rows, 1.0, atx, (int)k);
    }
    /* Normal equations (A^T A) B = A^T X; A^T A is positive definite unless the
     * quantized basis lost rank, in which case the coefficients are kept. */
    info = LAPACKE_dposv(LAPACK_COL_MAJOR, 'U', (lapack_int)k, (lapack_int)tau, ata,
                         (lapack_int)k, atx, (lapack_int)k);
    if (info == 0) {
        for (t = 0; t < tau; t++)
            for (j = 0; j < k; j++)
                g->coeff[(size_t)t * k + j] = (float)atx[(size_t)t * k + j];
    }
done:
    stm__free(mem, ata);
    stm__free(mem, atx);
    stm__free(mem, d);
    stm__free(mem, a);
    return st;
}

stm_status stm__gram_components(const stm__mem *mem, double *gram, uint32_t tau, double omega,
                                uint32_t *k, char *detail)
{
    double *ev = (double *)stm__alloc_array(mem, (size_t)tau * 2, sizeof(double));
    int info;
    uint32_t j;
    stm_status st;
    if (!ev)
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (PC count)");
    st = stm__syevd(mem, 'N', tau, gram, ev, &info);
    if (st != STM_OK) {
        stm__free(mem, ev);
        return stm__fail(detail, st, st == STM_ERROR_OUT_OF_MEMORY
                                         ? "out of memory (eigensolver of a %u x %u Gram "
                                           "matrix)"
                                         : "LAPACK dsyevd failed on a %u x %u Gram matrix",
                         tau, tau);
    }
    for (j = 0; j < tau; j++)
        ev[tau + j] = ev[tau - 1 - j];
    *k = stm__components_for_omega(ev + tau, tau, omega);
    stm__free(mem, ev);
    return STM_OK;
}

stm_status stm__pca_temporal_basis(const stm__mem *mem, const stm__frames_view *view,
                                   const uint32_t *list, uint32_t count, double omega,
                                   double *centre, double *basis, uint32_t *k, char *detail)
{
    uint32_t tau = view->tau, j;
    uint32_t chunk = count < STM__CHUNK_VERTICES ? count : STM__CHUNK_VERTICES;
    double *gram = (double *)stm__calloc_array(mem, (size_t)tau * tau, sizeof(double));
    double *ev = (double *)stm__alloc_array(mem, (size_t)tau * 2, sizeof(double));
    double *d = (double *)stm__alloc_array(mem, 3 * (size_t)(chunk ? chunk : 1) * tau,
                                           sizeof(double));
    stm_status st = STM_OK;
    int info;
    if (!gram || !ev || !d) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (group PCA)");
        goto done;
    }
    centroids(view, list, count, centre, NULL);
    accumulate_gram(view, NULL, centre, list, count, chunk ? chunk : 1, d, gram);
    st = stm__syevd(mem, 'V', tau, gram, ev, &info);
    if (st != STM_OK) {
        stm__fail(detail, st, st == STM_ERROR_OUT_OF_MEMORY
                                  ? "out of memory (eigensolver of a %u x %u Gram matrix)"
                                  : "LAPACK dsyevd failed on a %u x %u Gram matrix",
                  tau, tau);
        goto done;
    }
    for (j = 0; j < tau; j++) {
        ev[tau + j] = ev[tau - 1 - j];
        memcpy(basis + (size_t)j * tau, gram + (size_t)(tau - 1 - j) * tau,
               tau * sizeof(double));
    }
    *k = stm__components_for_omega(ev + tau, tau, omega);
done:
    stm__free(mem, gram);
    stm__free(mem, ev);
    stm__free(mem, d);
    return st;
}
