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

#endif /* STM_GROUPS_H */
