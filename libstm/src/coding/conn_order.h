/*
 * conn_order.h - CONN encoding 4 of format 1.7 (docs/connectivity.md, "Encoding 4
 * (order-keeping traversal)", describes the stream bit by bit): a mesh of triangles in
 * its own cell order, rotations and vertex numbering, coded as the encoding-3 stream of
 * its traversal order followed by the permutations back.
 *
 * Encoding 3 (conn_traversal.h) codes a triangle mesh in about 2 bits per triangle, but
 * only in the order of its traversal.  Encoding 4 keeps the input: after the encoding-3
 * stream of the traversal-ordered mesh (stm__conn_trav_order), it codes, for every input
 * cell in input order, which traversal cell it is (usually one of a few unplaced cells
 * next to the last ones, one binary decision each; else a ranked traversal position or,
 * in mode 1, a corner seen already), its rotation (one or two bits, relative to the edge
 * it was reached across or to its new corners), and the input ids of its corners met for
 * the first time (mostly "the smallest unused id", else a ranked difference from a
 * neighbour's id).  Every choice is made from a set that cannot be empty, so any stream
 * decodes to a valid pair of permutations.  About 7-19 bits per triangle on the shared
 * meshes where encoding 2 needs 9-25.  Memory and work are linear in the number of
 * point ids (every scan of an incidence list is capped), whatever V.
 *
 * The writer (format/container_write.c, stm__conn_plan_make) uses it with codec 3 when
 * its stream is shorter than encoding 2's; the reader decodes it in stm__decode_conn.
 */
#ifndef STM_CONN_ORDER_H
#define STM_CONN_ORDER_H

#include "internal.h"
#include "mesh.h"

/* 1 if encoding 4 can code the cells: exactly stm__conn_trav_applicable's rule
 * (triangles only, every id below min(num_vertices, 3 num_cells)). */
int stm__conn_order_applicable(const stm__cells *cells);

/* Appends the encoding 4 stream of the cells to out: a mode byte, the length of the
 * encoding-3 part, the encoding-3 stream of the cells in traversal order, then the
 * range-coded input cell order, rotations and input vertex ids (the encoder codes both
 * modes and keeps the shorter).  STM_ERROR_NUMERIC (nothing appended that counts: the
 * caller drops out) when the cells are not applicable. */
stm_status stm__conn_order_encode(const stm__mem *mem, const stm__cells *cells, stm__buf *out,
                                  char *detail);

/* Decodes num_cells triangles (total_points = 3 num_cells point ids) into out
 * (allocated here) in the input order with the input ids, bit for bit the cells given to
 * the encoder.  As stm__conn_trav_decode: any byte string gives STM_OK or
 * STM_ERROR_CORRUPT (or STM_ERROR_OUT_OF_MEMORY), never a read outside
 * [data, data+size), never an id >= num_vertices; work and memory linear in
 * total_points.  On failure out is left empty. */
stm_status stm__conn_order_decode(const stm__mem *mem, const uint8_t *data, size_t size,
                                  uint32_t num_vertices, size_t num_cells, size_t total_points,
                                  stm__cells *out, char *detail);

#endif /* STM_CONN_ORDER_H */
