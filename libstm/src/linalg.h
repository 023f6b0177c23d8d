/*
 * linalg.h - the LAPACK calls of the library, with their workspaces from the object's
 * allocator.  LAPACKE's high-level functions allocate their workspace with malloc
 * and, when that fails, print to stdout and return -1010; through these wrappers an
 * allocation failure is the library's STM_ERROR_OUT_OF_MEMORY, nothing is printed,
 * and the caller's allocator sees every byte.  The results are those of LAPACKE's
 * high-level functions (the same workspace query, the same sizes).
 */
#ifndef STM_LINALG_H
#define STM_LINALG_H

#include "internal.h"

/* Eigenvalues (ascending, into w) and, with jobz 'V', eigenvectors (into a) of the
 * symmetric n x n column-major matrix a (upper triangle used): LAPACK dsyevd.
 * Returns STM_OK, STM_ERROR_OUT_OF_MEMORY, or STM_ERROR_NUMERIC with *info set to
 * LAPACK's info (*info is 0 otherwise). */
stm_status stm__syevd(const stm__mem *mem, char jobz, uint32_t n, double *a, double *w,
                      int *info);

/* Thin SVD (jobz 'S') of the column-major rows x cols matrix a (destroyed): singular
 * values into s, U (rows x min) into u, V^T (min x cols) into vt: LAPACK dgesdd.
 * Statuses as stm__syevd. */
stm_status stm__gesdd(const stm__mem *mem, uint32_t rows, uint32_t cols, double *a, double *s,
                      double *u, uint32_t ldu, double *vt, uint32_t ldvt, int *info);

#endif /* STM_LINALG_H */
