/*
 * groups.h - vertex groups: from the group label of every vertex to the sorted vertex
 * list of every group (a counting sort), as segment plans, codec payloads and the
 * decoder need them.
 */
#ifndef STM_GROUPS_H
#define STM_GROUPS_H

#include "internal.h"

/* Group g's vertices, in increasing id order, are lists[start[g] .. start[g + 1]).
 * Exactly one of labels32 and labels16 is used (the other NULL); every label must be
 * below num_groups.  start has num_groups + 1 entries, lists num_vertices. */
void stm__group_lists(uint32_t num_vertices, uint32_t num_groups, const uint32_t *labels32,
                      const uint16_t *labels16, uint32_t *start, uint32_t *lists);

/* What a decoder needs to put each group's rows back in vertex order: the group lists
 * and a buffer for one group's rows of one frame (the largest group's 3 V_g floats). */
typedef struct stm__group_scatter {
    uint32_t num_groups;
    uint32_t *start;     /* num_groups + 1 */
    uint32_t *vertices;  /* num_vertices, group by group, each in increasing id order */
    float *row;          /* 3 x the largest group's vertices */
} stm__group_scatter;

/* Builds it from a segment's labels; STM_ERROR_OUT_OF_MEMORY leaves nothing to free. */
stm_status stm__group_scatter_init(const stm__mem *mem, stm__group_scatter *s,
                                   uint32_t num_vertices, uint32_t num_groups,
                                   const uint16_t *labels);
/* Copies s->row, the rows of group g, to their vertices in frame (3V floats). */
void stm__group_scatter_rows(const stm__group_scatter *s, uint32_t g, float *frame);
void stm__group_scatter_free(const stm__mem *mem, stm__group_scatter *s);

#endif /* STM_GROUPS_H */
