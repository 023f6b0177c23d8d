/*
 * groups.c - vertex group lists from labels (groups.h).
 */
#include "groups.h"

void stm__group_lists(uint32_t num_vertices, uint32_t num_groups, const uint32_t *labels32,
                      const uint16_t *labels16, uint32_t *start, uint32_t *lists)
{
    uint32_t v, g;
    for (g = 0; g <= num_groups; g++)
        start[g] = 0;
    for (v = 0; v < num_vertices; v++)
        start[(labels32 ? labels32[v] : labels16[v]) + 1]++;
    for (g = 0; g < num_groups; g++)
        start[g + 1] += start[g];
    /* start[g] now is group g's first slot; fill by advancing start[g], then shift
     * back so that start[g] is the first slot again. */
    for (v = 0; v < num_vertices; v++)
        lists[start[labels32 ? labels32[v] : labels16[v]]++] = v;
    for (g = num_groups; g > 0; g--)
        start[g] = start[g - 1];
    start[0] = 0;
}

stm_status stm__group_scatter_init(const stm__mem *mem, stm__group_scatter *s,
                                   uint32_t num_vertices, uint32_t num_groups,
                                   const uint16_t *labels)
{
    uint32_t g, largest = 0;
    memset(s, 0, sizeof(*s));
    s->start = (uint32_t *)stm__alloc_array(mem, (size_t)num_groups + 1, sizeof(uint32_t));
    s->vertices = (uint32_t *)stm__alloc_array(mem, (size_t)num_vertices + 1, sizeof(uint32_t));
    if (!s->start || !s->vertices) {
        stm__group_scatter_free(mem, s);
        return STM_ERROR_OUT_OF_MEMORY;
    }
    stm__group_lists(num_vertices, num_groups, NULL, labels, s->start, s->vertices);
    for (g = 0; g < num_groups; g++)
        if (s->start[g + 1] - s->start[g] > largest)
            largest = s->start[g + 1] - s->start[g];
    s->row = (float *)stm__alloc_array(mem, 3 * (size_t)largest + 1, sizeof(float));
    if (!s->row) {
        stm__group_scatter_free(mem, s);
        return STM_ERROR_OUT_OF_MEMORY;
    }
    s->num_groups = num_groups;
    return STM_OK;
}

void stm__group_scatter_rows(const stm__group_scatter *s, uint32_t g, float *frame)
{
    const uint32_t *verts = s->vertices + s->start[g];
    uint32_t v, n = s->start[g + 1] - s->start[g];
    for (v = 0; v < n; v++)
        memcpy(frame + 3 * (size_t)verts[v], s->row + 3 * (size_t)v, 3 * sizeof(float));
}

void stm__group_scatter_free(const stm__mem *mem, stm__group_scatter *s)
{
    stm__free(mem, s->start);
    stm__free(mem, s->vertices);
    stm__free(mem, s->row);
    memset(s, 0, sizeof(*s));
}
