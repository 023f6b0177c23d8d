/*
 * cluster_grouping.c - Section 4.2.2, Algorithm 1 ("Rigid Cluster Grouping"): the
 * clusters of Section 4.2.1 are grouped by iterative clustered PCA (after Sattler et
 * al. [44]): every cluster goes to the group whose PCA reconstructs it with the least
 * error (Eq. 4), the groups' PCAs are recomputed, and so on until the labels stop
 * changing.
 *
 * Eq. 4 for cluster delta_i and group j: || delta_i - (C[j] + delta^_i) ||^2, where
 * C[j] is the group's per-frame, per-axis centroid and delta^_i the projection of the
 * centred rows of delta_i on the group's first k_j temporal components (k_j at omega).
 *
 * Fixes and choices (docs/segmentation.md):
 *  - Algorithm 1 seeds only N_g clusters and leaves the rest unlabelled.  Choice:
 *    seeds are picked farthest-first: the largest cluster, then repeatedly the cluster
 *    worst reconstructed (Eq. 4) by the seeds so far; every other cluster starts in
 *    the group of the seed that reconstructs it best.  Seeding stops early when every
 *    cluster is reconstructed exactly, so fewer groups may come out.
 *  - The paper does not say that the group bases are re-fitted: here each pass
 *    recomputes every group's centre and basis from its current members (lines 13 of
 *    Algorithm 1, "update the group centers", read as the whole group PCA).
 *  - The loop is capped at STM__GROUPING_MAX_ITERATIONS passes; a cluster changes group
 *    only for a strictly smaller error (ties keep it where it is), groups that empty
 *    are dropped, and the final ids are ordered by each group's lowest vertex.  The
 *    result is a function of the input only.
 */
#include "paper/adaptive.h"

#include <math.h>

#define NONE UINT32_MAX

typedef struct group_model {
    double *centre;  /* 3 * tau */
    double *basis;   /* tau * tau, columns in decreasing order */
    uint32_t k;
} group_model;

/* Eq. 4 by rows: squared reconstruction error of the vertices list[0..count-1] by
 * model g, for clusters too small to keep their statistics. */
static double error_by_rows(const stm__frames_view *view, const uint32_t *list,
                            uint32_t count, const group_model *g, double *row)
{
    uint32_t tau = view->tau, v, a, t, j;
    double err = 0.0;
    for (v = 0; v < count; v++)
        for (a = 0; a < 3; a++) {
            const float *p = view->frames + 3 * (size_t)list[v] + a;
            double norm = 0.0;
            for (t = 0; t < tau; t++) {
                row[t] = (double)p[t * view->stride] - g->centre[3 * t + a];
                norm += row[t] * row[t];
            }
            for (j = 0; j < g->k; j++) {
                const double *b = g->basis + (size_t)j * tau;
                double dot = 0.0;
                for (t = 0; t < tau; t++)
                    dot += row[t] * b[t];
                norm -= dot * dot;
            }
            err += norm > 0.0 ? norm : 0.0;
        }
    return err;
}

/*
 * Second-order statistics of a cluster, relative to the mesh's per-frame centroid c0
 * (which keeps the sums small for a mesh far from the origin): n vertices, sums
 * S[3 tau] and Gram G[tau tau] of the rows x - c0.  Eq. 4 then costs O(k tau^2)
 * instead of O(3 n tau k):
 *   sum ||y||^2      = tr G - 2 sum_a S_a . c_a + n sum_a ||c_a||^2
 *   sum (b . y)^2    = b^T G b - 2 sum_a (b . S_a)(b . c_a) + n sum_a (b . c_a)^2
 * with y = x - c0 - c and c the group centre minus c0.
 */
typedef struct cluster_stats {
    double *S;   /* 3 * tau, axis-major: S[a * tau + t] */
    double *G;   /* tau * tau */
    double n;
} cluster_stats;

static double error_by_stats(const cluster_stats *cs, const group_model *g, const double *c0,
                             uint32_t tau, double *cdiff, double *gb)
{
    uint32_t a, t, j, r;
    double err = 0.0;
    for (a = 0; a < 3; a++)
        for (t = 0; t < tau; t++)
            cdiff[a * tau + t] = g->centre[3 * t + a] - c0[3 * t + a];
    for (t = 0; t < tau; t++)
        err += cs->G[(size_t)t * tau + t];
    for (a = 0; a < 3 * tau; a++)
        err += -2.0 * cs->S[a] * cdiff[a] + cs->n * cdiff[a] * cdiff[a];
    for (j = 0; j < g->k; j++) {
        const double *b = g->basis + (size_t)j * tau;
        double q = 0.0;
        for (r = 0; r < tau; r++) {
            double acc = 0.0;
            const double *col = cs->G + (size_t)r * tau;
            for (t = 0; t < tau; t++)
                acc += col[t] * b[t];
            gb[r] = acc;
        }
        for (r = 0; r < tau; r++)
            q += b[r] * gb[r];
        for (a = 0; a < 3; a++) {
            double bs = 0.0, bc = 0.0;
            for (t = 0; t < tau; t++) {
                bs += b[t] * cs->S[a * tau + t];
                bc += b[t] * cdiff[a * tau + t];
            }
            q += -2.0 * bs * bc + cs->n * bc * bc;
        }
        err -= q;
    }
    return err > 0.0 ? err : 0.0;
}

typedef struct error_ctx {
    const stm__frames_view *view;
    const uint32_t *list, *start;
    const cluster_stats *stats;  /* per cluster; G NULL when kept by rows */
    const double *c0;
    double *row, *cdiff, *gb;
} error_ctx;

/* Eq. 4 for cluster c and group model g. */
static double reconstruction_error(const error_ctx *e, uint32_t c, const group_model *g)
{
    if (e->stats[c].G)
        return error_by_stats(&e->stats[c], g, e->c0, e->view->tau, e->cdiff, e->gb);
    return error_by_rows(e->view, e->list + e->start[c], e->start[c + 1] - e->start[c], g,
                         e->row);
}

static void free_stats(const stm__mem *mem, error_ctx *e, double *storage)
{
    stm__free(mem, (void *)e->stats);
    stm__free(mem, (void *)e->c0);
    stm__free(mem, e->cdiff);
    stm__free(mem, e->gb);
    stm__free(mem, storage);
}

/* The per-frame centroid c0 and the statistics of every cluster of at least 2 tau
 * vertices, for which they are at least 6 times cheaper than the rows; smaller
 * clusters are evaluated by rows.  The statistics take at most V tau / 2 doubles
 * (a quarter of the block's frames in float). */
static stm_status build_stats(const stm__mem *mem, const stm__frames_view *view,
                              const uint32_t *list, const uint32_t *start,
                              uint32_t num_clusters, error_ctx *e, double **storage,
                              char *detail)
{
    uint32_t tau = view->tau, V = view->num_vertices, c, v, t, u, a;
    size_t total = 0, pos = 0;
    cluster_stats *cs = (cluster_stats *)stm__calloc_array(mem, num_clusters, sizeof(*cs));
    double *c0 = (double *)stm__calloc_array(mem, 3 * (size_t)tau, sizeof(double));
    double *y = (double *)stm__alloc_array(mem, (size_t)tau, sizeof(double));
    e->view = view;
    e->list = list;
    e->start = start;
    e->stats = cs;
    e->c0 = c0;
    e->row = NULL;
    e->cdiff = (double *)stm__alloc_array(mem, 3 * (size_t)tau, sizeof(double));
    e->gb = (double *)stm__alloc_array(mem, (size_t)tau, sizeof(double));
    *storage = NULL;
    if (!cs || !c0 || !y || !e->cdiff || !e->gb)
        goto oom;
    for (t = 0; t < tau; t++) {
        const float *f = view->frames + (size_t)t * view->stride;
        for (v = 0; v < V; v++)
            for (a = 0; a < 3; a++)
                c0[3 * t + a] += f[3 * (size_t)v + a];
        for (a = 0; a < 3; a++)
            c0[3 * t + a] /= V;
    }
    for (c = 0; c < num_clusters; c++)
        if ((uint64_t)(start[c + 1] - start[c]) >= 2 * (uint64_t)tau)
            total += (size_t)tau * tau + 3 * (size_t)tau;
    if (total) {
        *storage = (double *)stm__calloc_array(mem, total, sizeof(double));
        if (!*storage)
            goto oom;
    }
    for (c = 0; c < num_clusters; c++) {
        cs[c].n = start[c + 1] - start[c];
        if (!(cs[c].n >= 2.0 * tau))
            continue;
        cs[c].G = *storage + pos;
        cs[c].S = cs[c].G + (size_t)tau * tau;
        pos += (size_t)tau * tau + 3 * (size_t)tau;
        for (v = start[c]; v < start[c + 1]; v++)
            for (a = 0; a < 3; a++) {
                const float *p = view->frames + 3 * (size_t)list[v] + a;
                for (t = 0; t < tau; t++) {
                    y[t] = (double)p[(size_t)t * view->stride] - c0[3 * t + a];
                    cs[c].S[a * tau + t] += y[t];
                }
                for (t = 0; t < tau; t++)
                    for (u = 0; u <= t; u++)
                        cs[c].G[(size_t)t * tau + u] += y[t] * y[u];
            }
        for (t = 0; t < tau; t++)
            for (u = 0; u < t; u++)
                cs[c].G[(size_t)u * tau + t] = cs[c].G[(size_t)t * tau + u];
    }
    stm__free(mem, y);
    return STM_OK;
oom:
    stm__free(mem, y);
    return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (cluster statistics)");
}

/* Fills `members` with the vertices whose label is in `labels_of_cluster` == g. */
static uint32_t gather_group(const uint32_t *cluster, const uint32_t *label, uint32_t V,
                             uint32_t g, uint32_t *members)
{
    uint32_t v, n = 0;
    for (v = 0; v < V; v++)
        if (label[cluster[v]] == g)
            members[n++] = v;
    return n;
}

stm_status stm__cluster_grouping(const stm__mem *mem, const stm__frames_view *view,
                                 const uint32_t *cluster, uint32_t num_clusters,
                                 uint32_t max_groups, double omega, uint32_t *group,
                                 uint32_t *num_groups, stm__grouping_stats *stats,
                                 char *detail)
{
    uint32_t V = view->num_vertices, tau = view->tau, c, g, v, G = 0, iter;
    uint32_t *start = (uint32_t *)stm__calloc_array(mem, (size_t)num_clusters + 1,
                                                    sizeof(uint32_t));
    uint32_t *list = (uint32_t *)stm__alloc_array(mem, (size_t)V + 1, sizeof(uint32_t));
    uint32_t *members = (uint32_t *)stm__alloc_array(mem, (size_t)V + 1, sizeof(uint32_t));
    uint32_t *label = (uint32_t *)stm__alloc_array(mem, (size_t)num_clusters + 1,
                                                   sizeof(uint32_t));
    uint32_t *renumber = NULL;
    double *best_err = (double *)stm__alloc_array(mem, (size_t)num_clusters + 1,
                                                  sizeof(double));
    double *row = (double *)stm__alloc_array(mem, (size_t)tau + 1, sizeof(double));
    group_model *models = NULL;
    error_ctx ectx;
    double *stats_storage = NULL;
    stm_status st = STM_OK;

    memset(&ectx, 0, sizeof(ectx));

    memset(stats, 0, sizeof(*stats));
    if (max_groups < 1)
        max_groups = 1;
    if (max_groups > num_clusters)
        max_groups = num_clusters ? num_clusters : 1;
    models = (group_model *)stm__calloc_array(mem, max_groups, sizeof(*models));
    if (!start || !list || !members || !label || !best_err || !row || !models) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (cluster grouping)");
        goto done;
    }
    for (g = 0; g < max_groups; g++) {
        models[g].centre = (double *)stm__alloc_array(mem, 3 * (size_t)tau, sizeof(double));
        models[g].basis = (double *)stm__alloc_array(mem, (size_t)tau * tau, sizeof(double));
        if (!models[g].centre || !models[g].basis) {
            st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (group PCA)");
            goto done;
        }
    }
    /* Members of each cluster, in vertex order (counting sort). */
    for (v = 0; v < V; v++)
        start[cluster[v] + 1]++;
    for (c = 0; c < num_clusters; c++)
        start[c + 1] += start[c];
    for (v = 0; v < V; v++)
        list[start[cluster[v]]++] = v;
    for (c = num_clusters; c > 0; c--)
        start[c] = start[c - 1];
    start[0] = 0;

    if (num_clusters <= 1 || max_groups == 1) {
        for (v = 0; v < V; v++)
            group[v] = 0;
        *num_groups = 1;
        stats->converged = 1;
        goto done;
    }
    st = build_stats(mem, view, list, start, num_clusters, &ectx, &stats_storage, detail);
    if (st != STM_OK)
        goto done;
    ectx.row = row;

    /* Seeding, farthest first.  label[c] is the seed group that reconstructs c best. */
    {
        uint32_t seed = 0;
        for (c = 1; c < num_clusters; c++)
            if (start[c + 1] - start[c] > start[seed + 1] - start[seed])
                seed = c;
        for (c = 0; c < num_clusters; c++) {
            label[c] = NONE;
            best_err[c] = HUGE_VAL;
        }
        while (G < max_groups) {
            uint32_t worst = NONE;
            double worst_err = 0.0;
            st = stm__pca_temporal_basis(mem, view, list + start[seed],
                                         start[seed + 1] - start[seed], omega,
                                         models[G].centre, models[G].basis, &models[G].k,
                                         detail);
            if (st != STM_OK)
                goto done;
            label[seed] = G;
            best_err[seed] = 0.0;
            for (c = 0; c < num_clusters; c++) {
                double e;
                if (best_err[c] == 0.0)
                    continue;
                e = reconstruction_error(&ectx, c, &models[G]);
                if (e < best_err[c]) {
                    best_err[c] = e;
                    label[c] = G;
                }
            }
            G++;
            for (c = 0; c < num_clusters; c++)
                if (best_err[c] > worst_err) {
                    worst_err = best_err[c];
                    worst = c;
                }
            if (worst == NONE)
                break; /* everything is reconstructed exactly */
            seed = worst;
        }
    }

    /* Algorithm 1, lines 6-14. */
    for (iter = 0; iter < STM__GROUPING_MAX_ITERATIONS; iter++) {
        uint32_t changed = 0;
        stats->iterations = iter + 1;
        /* Line 13: re-fit every group on its members (empty groups are dropped). */
        for (g = 0; g < G; g++) {
            uint32_t n = gather_group(cluster, label, V, g, members);
            if (n == 0) {
                models[g].k = NONE;
                continue;
            }
            st = stm__pca_temporal_basis(mem, view, members, n, omega, models[g].centre,
                                         models[g].basis, &models[g].k, detail);
            if (st != STM_OK)
                goto done;
        }
        /* Lines 8-12: assign every cluster to the group with the least error. */
        for (c = 0; c < num_clusters; c++) {
            uint32_t best = label[c];
            double cur = reconstruction_error(&ectx, c, &models[label[c]]);
            for (g = 0; g < G; g++) {
                double e;
                if (g == label[c] || models[g].k == NONE)
                    continue;
                e = reconstruction_error(&ectx, c, &models[g]);
                if (e < cur * (1.0 - 1e-12)) {
                    cur = e;
                    best = g;
                }
            }
            if (best != label[c]) {
                label[c] = best;
                changed++;
            }
        }
        if (changed == 0) {
            stats->converged = 1;
            break;
        }
    }

    /* Dense ids in order of each group's lowest vertex. */
    renumber = (uint32_t *)stm__alloc_array(mem, G, sizeof(uint32_t));
    if (!renumber) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (cluster grouping)");
        goto done;
    }
    for (g = 0; g < G; g++)
        renumber[g] = NONE;
    *num_groups = 0;
    for (v = 0; v < V; v++) {
        uint32_t l = label[cluster[v]];
        if (renumber[l] == NONE)
            renumber[l] = (*num_groups)++;
        group[v] = renumber[l];
    }
done:
    if (models)
        for (g = 0; g < max_groups; g++) {
            stm__free(mem, models[g].centre);
            stm__free(mem, models[g].basis);
        }
    stm__free(mem, models);
    stm__free(mem, start);
    stm__free(mem, list);
    stm__free(mem, members);
    stm__free(mem, label);
    stm__free(mem, renumber);
    stm__free(mem, best_err);
    stm__free(mem, row);
    free_stats(mem, &ectx, stats_storage);
    return st;
}
