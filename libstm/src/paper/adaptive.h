/*
 * adaptive.h - the steps of the paper's spatio-temporal segmentation (Sections
 * 4.1-4.5), one file each, and what they hand to each other.
 *
 *   temporal_cut.c           4.1    initial temporal cut (kernel MMD, Eq. 2-3) and the
 *                                   "no distinct behaviour" test of case I
 *   vertex_clustering.c      4.2.1  rigid edges (MEC + exponential fit), rigid regions,
 *                                   region growing: the initial clusters
 *   cluster_grouping.c       4.2.2  Algorithm 1: iterative clustered PCA (Eq. 4) of the
 *                                   clusters into at most N_g vertex groups
 *   temporal_segmentation.c  4.3    Algorithm 2: PC counts in a sliding window, with an
 *                                   incremental Gram update, per group on worker threads
 *   eta_ring.c               4.4    boundary consistency: each group grown by its
 *                                   eta-ring neighbours for the PCA fit (Fig. 6)
 *   segment_adaptive.c       4.5    the block cases I-IV; the segmenter the encoder calls
 *
 * Every step reads frames through a stm__frames_view whose frame 0 is the first frame
 * of the current block; none keeps a pointer to them after it returns.  Every choice
 * the paper leaves open is marked "Choice:" in the file that makes it and listed in
 * docs/segmentation.md.
 */
#ifndef STM_ADAPTIVE_H
#define STM_ADAPTIVE_H

#include "mesh.h"
#include "paper/pca.h"

/* ---- 4.1 Initial temporal cut ------------------------------------------------- */

typedef struct stm__cut_result {
    uint32_t tau_init;   /* |tau_init| = b + w frames (Eq. 2); the whole range when !distinct */
    uint32_t b;          /* the minimiser of Eq. 2 (windows in the first subsequence) */
    int distinct;        /* 1: distinct behaviours detected (not case I) */
    double mmd;          /* unbiased MMD^2 H1 - 2 H2 + H3 at b */
    double p_value;      /* permutation p-value of the maximal MMD over b */
    double lambda;       /* kernel parameter used (Eq. 3) */
} stm__cut_result;

/*
 * Searches the first view->tau frames (gamma_init of them, or fewer at the end of a
 * sequence) for the boundary of Eq. 2 with smoothing window w.  lambda <= 0 chooses
 * the kernel parameter from the data (1 / median pairwise squared distance).
 * Needs view->tau >= w + 5 (four windows per side at least); with fewer frames the
 * result is "not distinct" with tau_init = view->tau.
 */
stm_status stm__temporal_cut(const stm__mem *mem, const stm__frames_view *view, uint32_t w,
                             double lambda, stm__cut_result *out, char *detail);

/* ---- 4.2.1 Initial vertex clustering ------------------------------------------ */

/*
 * Clusters the vertices by rigidity over the frames of `view` (|tau_init| of them).
 * On success cluster[v] holds a dense cluster id in [0, *num_clusters) for every
 * vertex; every cluster is connected in the edge graph, except the one cluster that
 * gathers the vertices without any edge.  rho is the fraction of edges called rigid.
 */
stm_status stm__vertex_clustering(const stm__mem *mem, const stm__frames_view *view,
                                  const stm__graph *graph, double rho, uint32_t *cluster,
                                  uint32_t *num_clusters, char *detail);

/* ---- 4.2.2 Rigid cluster grouping (Algorithm 1) -------------------------------- */

typedef struct stm__grouping_stats {
    uint32_t iterations;   /* passes of the while loop of Algorithm 1 */
    int converged;         /* 1: the labels stopped changing before the cap */
} stm__grouping_stats;

/* Cap on the passes of Algorithm 1 (the paper loops until nothing changes). */
#define STM__GROUPING_MAX_ITERATIONS 30

/*
 * Groups the clusters into at most max_groups vertex groups by iterative clustered
 * PCA (Eq. 4) at information persistence rate omega.  On success group[v] holds a
 * dense group id in [0, *num_groups) for every vertex; groups that empty are dropped,
 * and ids are ordered by each group's lowest vertex, so the result depends only on
 * the input.
 */
stm_status stm__cluster_grouping(const stm__mem *mem, const stm__frames_view *view,
                                 const uint32_t *cluster, uint32_t num_clusters,
                                 uint32_t max_groups, double omega, uint32_t *group,
                                 uint32_t *num_groups, stm__grouping_stats *stats,
                                 char *detail);

/* ---- 4.3 Temporal segmentation (Algorithm 2) ---------------------------------- */

/*
 * Given vertex groups (lists of their vertices), the window length |tau_init| and the
 * frames of `view` (at most gamma_max of them), returns in *tau the length of the
 * temporal segment: the end of the last window, sliding one frame at a time from
 * [0, |tau_init|), in which every group needs as many components at omega as in the
 * first window; view->tau when no count changes (*changed = 0).
 * threads > 1 runs the groups on that many worker threads; the result is the same.
 */
stm_status stm__temporal_segmentation(const stm__mem *mem, const stm__frames_view *view,
                                      uint32_t num_groups, const uint32_t *const *members,
                                      const uint32_t *num_members, uint32_t window,
                                      double omega, uint32_t threads, uint32_t *tau,
                                      int *changed, char *detail);

/* ---- 4.4 Boundary consistency --------------------------------------------------- */

/*
 * For every group g, fit[g] (allocated here, sorted) receives the vertices of group
 * g and those within eta edges of it; num_fit[g] their count.  Free with
 * stm__eta_rings_free.
 */
stm_status stm__eta_rings(const stm__mem *mem, const stm__graph *graph,
                          const uint32_t *group, uint32_t num_groups, uint32_t eta,
                          uint32_t **fit, uint32_t *num_fit);
void stm__eta_rings_free(const stm__mem *mem, uint32_t **fit, uint32_t num_groups);

#endif /* STM_ADAPTIVE_H */
