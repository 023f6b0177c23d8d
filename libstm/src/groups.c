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
