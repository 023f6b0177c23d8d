/*
 * linalg.c - LAPACK with the object's allocator (linalg.h).
 */
#include "linalg.h"

#include <lapacke.h>

stm_status stm__syevd(const stm__mem *mem, char jobz, uint32_t n, double *a, double *w,
                      int *info)
{
    double query = 0, *work;
    lapack_int iquery = 0, *iwork, lwork, liwork, r;
    *info = 0;
    r = LAPACKE_dsyevd_work(LAPACK_COL_MAJOR, jobz, 'U', (lapack_int)n, a, (lapack_int)n, w,
                            &query, -1, &iquery, -1);
    if (r != 0) {
        *info = (int)r;
        return STM_ERROR_NUMERIC;
    }
    lwork = (lapack_int)query;
    liwork = iquery;
    work = (double *)stm__alloc_array(mem, (size_t)lwork + 1, sizeof(double));
    iwork = (lapack_int *)stm__alloc_array(mem, (size_t)liwork + 1, sizeof(lapack_int));
    if (!work || !iwork) {
        stm__free(mem, work);
        stm__free(mem, iwork);
        return STM_ERROR_OUT_OF_MEMORY;
    }
    r = LAPACKE_dsyevd_work(LAPACK_COL_MAJOR, jobz, 'U', (lapack_int)n, a, (lapack_int)n, w,
                            work, lwork, iwork, liwork);
    stm__free(mem, work);
    stm__free(mem, iwork);
    *info = (int)r;
    return r == 0 ? STM_OK : STM_ERROR_NUMERIC;
}

stm_status stm__gesdd(const stm__mem *mem, uint32_t rows, uint32_t cols, double *a, double *s,
                      double *u, uint32_t ldu, double *vt, uint32_t ldvt, int *info)
{
    double query = 0, *work;
    lapack_int *iwork, lwork, r;
    uint32_t m = rows < cols ? rows : cols;
    *info = 0;
    iwork = (lapack_int *)stm__alloc_array(mem, 8 * (size_t)m + 1, sizeof(lapack_int));
    if (!iwork)
        return STM_ERROR_OUT_OF_MEMORY;
    r = LAPACKE_dgesdd_work(LAPACK_COL_MAJOR, 'S', (lapack_int)rows, (lapack_int)cols, a,
                            (lapack_int)rows, s, u, (lapack_int)ldu, vt, (lapack_int)ldvt, &query,
                            -1, iwork);
    if (r != 0) {
        stm__free(mem, iwork);
        *info = (int)r;
        return STM_ERROR_NUMERIC;
    }
    lwork = (lapack_int)query;
    work = (double *)stm__alloc_array(mem, (size_t)lwork + 1, sizeof(double));
    if (!work) {
        stm__free(mem, iwork);
        return STM_ERROR_OUT_OF_MEMORY;
    }
    r = LAPACKE_dgesdd_work(LAPACK_COL_MAJOR, 'S', (lapack_int)rows, (lapack_int)cols, a,
                            (lapack_int)rows, s, u, (lapack_int)ldu, vt, (lapack_int)ldvt, work,
                            lwork, iwork);
    stm__free(mem, work);
    stm__free(mem, iwork);
    *info = (int)r;
    return r == 0 ? STM_OK : STM_ERROR_NUMERIC;
}
