/*
 * eta_ring.c - Section 4.4, "Boundary consistency" (Fig. 6): each vertex group is
 * extended by its eta-ring neighbours (the vertices within eta edges of it) for the
 * PCA, and the extension is dropped afterwards: a vertex is decoded from its own
 * group only, but every group's basis has also seen the motion just across its
 * border.  pca.c fits on the extended list and stores the group's own rows.
 */
#include "paper/adaptive.h"

void stm__eta_rings_free(const stm__mem *mem, uint32_t **fit, uint32_t num_groups)
{
    uint32_t g;
    if (!fit)
        return;
    for (g = 0; g < num_groups; g++) {
        stm__free(mem, fit[g]);
        fit[g] = NULL;
    }
}

stm_status stm__eta_rings(const stm__mem *mem, const stm__graph *graph,
                          const uint32_t *group, uint32_t num_groups, uint32_t eta,
                          uint32_t **fit, uint32_t *num_fit)
{
    uint32_t V = graph->num_vertices, g, v, r;
    uint32_t *stamp = (uint32_t *)stm__calloc_array(mem, (size_t)V + 1, sizeof(uint32_t));
    uint32_t *cur = (uint32_t *)stm__alloc_array(mem, (size_t)V + 1, sizeof(uint32_t));
    uint32_t *next = (uint32_t *)stm__alloc_array(mem, (size_t)V + 1, sizeof(uint32_t));
    for (g = 0; g < num_groups; g++)
        fit[g] = NULL;
    if (!stamp || !cur || !next)
        goto oom;
    for (g = 0; g < num_groups; g++) {
        uint32_t n_cur = 0, n = 0;
        for (v = 0; v < V; v++)
            if (group[v] == g) {
                stamp[v] = g + 1;
                cur[n_cur++] = v;
            }
        /* Breadth-first, eta rings deep. */
        for (r = 0; r < eta && n_cur > 0; r++) {
            uint32_t n_next = 0, i;
            for (i = 0; i < n_cur; i++) {
                size_t a;
                for (a = graph->start[cur[i]]; a < graph->start[cur[i] + 1]; a++) {
                    uint32_t u = graph->adj[a];
                    if (stamp[u] != g + 1) {
                        stamp[u] = g + 1;
                        next[n_next++] = u;
                    }
                }
            }
            memcpy(cur, next, (size_t)n_next * sizeof(uint32_t));
            n_cur = n_next;
        }
        for (v = 0; v < V; v++)
            n += stamp[v] == g + 1;
        fit[g] = (uint32_t *)stm__alloc_array(mem, (size_t)n + 1, sizeof(uint32_t));
        if (!fit[g])
            goto oom;
        n = 0;
        for (v = 0; v < V; v++)
            if (stamp[v] == g + 1)
                fit[g][n++] = v;
        num_fit[g] = n;
    }
    stm__free(mem, stamp);
    stm__free(mem, cur);
    stm__free(mem, next);
    return STM_OK;
oom:
    stm__eta_rings_free(mem, fit, num_groups);
    stm__free(mem, stamp);
    stm__free(mem, cur);
    stm__free(mem, next);
    return STM_ERROR_OUT_OF_MEMORY;
}
