/*
 * conn_codec.h - lossless range coding of the mesh connectivity (the cells), for the
 * CONN chunk (docs/connectivity.md describes the stream bit by bit).
 *
 * The cells are coded in their order and each cell's points in their order, so the
 * decoder gives back exactly the arrays that were coded.  Every point id is predicted
 * from what is already coded: the mesh neighbours of the previous point of the cell,
 * a move-to-front cache of recent ids, or the successor of a recently introduced id;
 * only ids that none of these predicts cost an explicit difference.  The models are
 * adaptive binary contexts of range_coder.h; about 7-12 bits per triangle on real
 * meshes, against about 35 for zlib over the raw arrays.
 *
 * Memory is O(number of points), independent of num_vertices (ids go through a hash
 * table), so a huge or corrupt vertex count costs nothing.  Deterministic; no global
 * state.
 */
#ifndef STM_CONN_CODEC_H
#define STM_CONN_CODEC_H

#include "internal.h"
#include "mesh.h"

/* Appends the range-coded form of the cells to out. */
stm_status stm__conn_encode(const stm__mem *mem, const stm__cells *cells, stm__buf *out,
                            char *detail);

/* Decodes num_cells cells with total_points point ids in all into out (allocated here:
 * types, offsets[num_cells+1], points), num_vertices bounding ids.  Any byte string
 * gives STM_OK or STM_ERROR_CORRUPT (or STM_ERROR_OUT_OF_MEMORY), never a read outside
 * [data, data+size), never an id >= num_vertices nor a size inconsistent with
 * total_points.  On failure out is left empty (all pointers NULL). */
stm_status stm__conn_decode(const stm__mem *mem, const uint8_t *data, size_t size,
                            uint32_t num_vertices, size_t num_cells, size_t total_points,
                            stm__cells *out, char *detail);

#endif /* STM_CONN_CODEC_H */
