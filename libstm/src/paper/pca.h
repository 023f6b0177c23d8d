/*
 * pca.h - Section 4.4, Eq. 5: the PCA of one vertex group within one temporal
 * segment, X^ ~= A B, with the number of components chosen by the information
 * persistence rate omega.
 */
#ifndef STM_PCA_H
#define STM_PCA_H

#include "internal.h"

/* The decoded form of one group of one segment (also the encoder's output).
 * Position of group vertex v, axis a, segment frame t:
 *   centre[3t + a] + sum_j score[j*n + 3v + a] * coeff[t*k + j]        (Eq. 5) */
typedef struct stm__pca_group {
    uint32_t n;        /* rows: 3 * vertices of the group */
    uint32_t tau;      /* frames */
    uint32_t k;        /* components */
    float *centre;     /* tau * 3: per-frame, per-axis centroid of the group */
    float *score;      /* k * n, column-major (the score matrix A) */
    float *coeff;      /* tau * k, frame-major (the coefficient matrix B, transposed) */
} stm__pca_group;

/*
 * Fits the PCA of one group.  `own` lists the group's vertices (sorted), whose rows
 * are stored; `fit` lists the vertices the basis is computed from (the group grown by
 * its eta-ring, Section 4.4 "Boundary consistency"), a superset of `own`; fit may be
 * the same array as own.  The per-frame, per-axis centroid of the owned vertices is
 * removed first (the centring of Eq. 5, done per axis: issue #3 on Eq. 8).
 * k is the smallest count whose squared singular values reach omega of the total.
 */
stm_status stm__pca_fit(const stm__mem *mem, const stm__frames_view *view,
                        const uint32_t *own, uint32_t num_own, const uint32_t *fit,
                        uint32_t num_fit, double omega, stm__pca_group *out, char *detail);

/*
 * Recomputes the coefficients as the least-squares fit of the centred owned rows to
 * the (quantized) score matrix: coeff = argmin ||X - centre - score * coeff^T||.
 */
stm_status stm__pca_refit_coeff(const stm__mem *mem, const stm__frames_view *view,
                                const uint32_t *own, stm__pca_group *g, char *detail);

/* Allocates the three arrays of a group of the given shape (contents undefined). */
stm_status stm__pca_group_alloc(const stm__mem *mem, stm__pca_group *g, uint32_t n,
                                uint32_t tau, uint32_t k);
void stm__pca_group_free(const stm__mem *mem, stm__pca_group *g);

/* Number of components for eigenvalues sorted in decreasing order (negatives are
 * treated as 0): the least k with sum_{j<k} ev_j >= omega * sum ev; 0 when the sum
 * is 0. */
uint32_t stm__components_for_omega(const double *ev_desc, uint32_t count, double omega);

/*
 * The temporal PCA of a vertex list, for the segmentation steps (Algorithm 1):
 * centre (3 * tau doubles) receives the per-frame, per-axis centroid, basis (tau * tau,
 * column-major) the eigenvectors of the centred Gram matrix in decreasing order of
 * eigenvalue, and *k the number of components at omega.
 */
stm_status stm__pca_temporal_basis(const stm__mem *mem, const stm__frames_view *view,
                                   const uint32_t *list, uint32_t count, double omega,
                                   double *centre, double *basis, uint32_t *k, char *detail);

/* The number of components at omega of the symmetric tau x tau matrix `gram` (upper
 * triangle used, destroyed), for the window counts of Algorithm 2. */
stm_status stm__gram_components(const stm__mem *mem, double *gram, uint32_t tau, double omega,
                                uint32_t *k, char *detail);

#endif
