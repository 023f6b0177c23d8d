/*
 * traj_encode.h - the parts of the trajectory codec's encoder (traj.h, docs/codec.md),
 * shared by its three files:
 *
 *   traj_fit.c       the PCA of one group in trajectory space
 *   traj_quantize.c  the tied quantization of a fitted group at a step D, the refit of
 *                    the coefficients to the decoded basis, and the noise model
 *   traj_rate.c      the segment: rate control (target KG, STED, fixed step), the
 *                    error-bounded mode's corrections, and the payload
 *
 * For a group of V_g vertices and tau frames, X is the V_g x 3 tau matrix whose row
 * v is the trajectory of vertex v (x, y, z of frame 0, then of frame 1, ...).  With
 * m the mean row and X0 = X - 1 m^T = U S W^T, the basis is W (3 tau x k) and the
 * coefficients U S (V_g x k).  X is never formed: rows are gathered from the frame
 * buffer in chunks, so memory is the buffer plus O(V_g k + (3 tau)^2).
 */
#ifndef STM_TRAJ_ENCODE_H
#define STM_TRAJ_ENCODE_H

#include "traj/traj.h"

/* Choice: the study in issue #8 found 3-10 to work; 4 measured best on the shared
 * data for KG (docs/codec.md).  The STED search passes larger factors too
 * (stm__traj_settings.keep_factor): fewer components at a finer step trade white
 * coefficient noise, which STED punishes, for smooth truncation error. */
#define KEEP_FACTOR 4.0
/* The factor c of the basis and mean steps (traj_quantize.c) under a STED target and
 * the visual default; KG targets, a fixed step and the error bound keep c = 1, which
 * measured fewer bits for them (docs/codec.md).  The experimental parameter
 * STM_PARAM_EXPERIMENTAL_BASIS_STEP_FACTOR overrides both. */
#define STM__TRAJ_BASIS_FACTOR_STED 3.0
#define GATHER_ROWS 2048
/* Rows of the gather buffer of a group of nv vertices. */
#define CHUNK_ROWS(nv) ((nv) < GATHER_ROWS ? (nv) : GATHER_ROWS)
/* Frames per correction chunk of the error-bounded mode. */
#define CORR_CHUNK 16

/* The PCA of one group. */
typedef struct stm__traj_group_fit {
    const uint32_t *verts;
    uint32_t nv, tau;
    size_t n3;
    double *mean;        /* n3 */
    uint32_t r;          /* available components */
    double *sv2;         /* r squared singular values, decreasing */
    double *W;           /* r columns of n3: W[j * n3 + i] */
    double total;        /* ||X0||^2 */
    double keep;         /* the keep factor of stm__traj_components_at */
    double bfac;         /* the basis and mean steps' factor c (traj_quantize.c) */
    /* W's first w_done columns are computed; stm__traj_fit_in computes the others when
     * they are asked for (stm__traj_fit_basis) from P (n3 x R, the caller's) and U (its
     * eigenvectors, R x R, increasing). */
    uint32_t w_done;
    const double *P;
    double *U;
    uint32_t R;
} stm__traj_group_fit;

/* ---- traj_fit.c ---- */

/* Rows [v0, v0 + cnt) of the group's trajectory matrix, row-major cnt x n3. */
void stm__traj_gather(const stm__frames_view *view, const stm__traj_group_fit *f, uint32_t v0,
                      uint32_t cnt, double *out);
/* The trajectory-space PCA of one group (verts, nv, tau, n3, keep set): mean, squared
 * singular values and basis. */
stm_status stm__traj_fit(const stm__mem *mem, const stm__frames_view *view,
                         stm__traj_group_fit *f, char *detail);
/* The same inside a given temporal subspace P (n3 x R, orthonormal columns). */
stm_status stm__traj_fit_in(const stm__mem *mem, const stm__frames_view *view,
                            stm__traj_group_fit *f, const double *P, uint32_t R, char *detail);
void stm__traj_fit_free(const stm__mem *mem, stm__traj_group_fit *f);
/* Makes W's first k columns available (k at most r). */
void stm__traj_fit_basis(stm__traj_group_fit *f, uint32_t k);

/* ---- traj_quantize.c ---- */

/* Components kept at step D: while S_j^2 / V_g > keep D^2 / 12. */
uint32_t stm__traj_components_at(const stm__traj_group_fit *f, double D);
/* Quantizes the group at step D into codes (allocated here) and returns the exact
 * squared error of the decoded group in *sse (up to float32 rounding of the
 * reconstruction). */
stm_status stm__traj_quantize_group(const stm__mem *mem, const stm__frames_view *view,
                                    const stm__traj_group_fit *f, double D,
                                    stm__traj_codes *codes, double *sse, char *detail);
/* The noise model: the squared error expected at step D over G groups. */
double stm__traj_model_sse(const stm__traj_group_fit *fits, uint32_t G, double D);

#endif /* STM_TRAJ_ENCODE_H */
