/*
 * conn_traversal.h - reordering a mesh into a traversal order, and the traversal coder
 * of CONN encoding 3 (docs/connectivity.md, "Encoding 3", describes the stream bit by
 * bit).
 *
 * The encoder option STM_PARAM_REORDER lets the file renumber the vertices and reorder
 * the cells.  stm__conn_trav_order computes that order: for a mesh of triangles only, a
 * breadth-first walk over "gates" (edges of coded triangles), each triangle reached
 * through an edge it shares with one already placed and rotated so that it starts at
 * the gate (its orientation is kept); for any other mesh, a breadth-first walk over the
 * vertices.  Vertices are numbered by first appearance in the new cell order, the
 * vertices of no cell after them.
 *
 * The coder (triangles only, every id below min(V, number of point ids)) replays the
 * same walk: for each gate it codes whether the next triangle is across it, and then
 * only the triangle's third vertex: "the next new vertex" (no id at all), one of a few
 * candidates among the vertices already coded next to the gate, or, rarely, an explicit
 * id.  Any triangle mesh within those limits is coded losslessly in any order (other
 * orders only cost more); about 1.6-2.2 bits per triangle on a mesh in its own order.
 * Memory and work are linear in the number of point ids, whatever V.
 */
#ifndef STM_CONN_TRAVERSAL_H
#define STM_CONN_TRAVERSAL_H

#include "internal.h"
#include "mesh.h"

/* The traversal order of `in` (validated cells): fills `out` (allocated here) with the
 * cells in the new order and the new numbering, vorder[new vertex] = old vertex
 * (num_vertices entries) and corder[new cell] = old cell (num_cells entries), both
 * allocated here.  Each cell keeps its points, its orientation and, except for a
 * triangle reached through a gate (cyclically rotated to start there), their order. */
stm_status stm__conn_trav_order(const stm__mem *mem, const stm__cells *in, stm__cells *out,
                                uint32_t **vorder, uint32_t **corder, char *detail);

/* 1 if encoding 3 can code the cells: triangles only, every id below
 * min(num_vertices, 3 num_cells). */
int stm__conn_trav_applicable(const stm__cells *cells);

/* Appends the encoding 3 stream of the cells to out.  STM_ERROR_NUMERIC (nothing
 * appended that counts: the caller drops out) when the cells are not applicable. */
stm_status stm__conn_trav_encode(const stm__mem *mem, const stm__cells *cells, stm__buf *out,
                                 char *detail);

/* Decodes num_cells triangles (total_points = 3 num_cells point ids) into out
 * (allocated here), as stm__conn_decode does: any byte string gives STM_OK or
 * STM_ERROR_CORRUPT (or STM_ERROR_OUT_OF_MEMORY), never a read outside
 * [data, data+size), never an id >= num_vertices; work and memory linear in
 * total_points.  On failure out is left empty. */
stm_status stm__conn_trav_decode(const stm__mem *mem, const uint8_t *data, size_t size,
                                 uint32_t num_vertices, size_t num_cells, size_t total_points,
                                 stm__cells *out, char *detail);

#endif /* STM_CONN_TRAVERSAL_H */
