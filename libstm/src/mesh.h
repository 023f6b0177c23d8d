/*
 * mesh.h - cells, their validation, and the edge graph derived from them.
 *
 * The codec works on vertex trajectories; the mesh matters through its edges: STED
 * (Section 5.1) measures edge-length changes, and the adaptive segmentation
 * (Section 4.2) labels edges rigid and grows eta-rings (Section 4.4) along them.
 */
#ifndef STM_MESH_H
#define STM_MESH_H

#include "internal.h"

/* A validated copy of the cells, in the layout of stm_encoder_set_mesh. */
typedef struct stm__cells {
    uint32_t num_vertices;
    size_t num_cells;
    uint8_t *types;     /* num_cells */
    uint32_t *offsets;  /* num_cells + 1 */
    uint32_t *points;   /* offsets[num_cells] */
} stm__cells;

/* Undirected edges as a CSR adjacency: the neighbours of v are
 * adj[start[v] .. start[v+1]-1], sorted, without duplicates or self loops. */
typedef struct stm__graph {
    uint32_t num_vertices;
    size_t num_edges;   /* undirected edges; adj holds 2*num_edges entries */
    size_t *start;      /* num_vertices + 1 */
    uint32_t *adj;
} stm__graph;

/* Points a cell of `type` must have: >0 exact count, <0 minimum count (-min),
 * 0 unknown type. */
int stm__cell_point_count(uint8_t type);

/* The format minor version a file needs to hold a cell of `type`: 5 for the
 * quadratic cells (STM_CELL_QUADRATIC_EDGE and after), 0 for the others. */
int stm__cell_format_minor(uint8_t type);

/* The edges of a quadratic cell type in VTK point order (*count pairs of local point
 * indices; mesh.c says which); NULL with *count = 0 for the other types.  Used by the
 * edge graph and by the connectivity coder (docs/connectivity.md). */
const uint8_t (*stm__cell_quadratic_edges(uint8_t type, size_t *count))[2];

/* Checks the cells (types, counts, ids < num_vertices, offsets monotone from 0) and
 * copies them into `out`.  `types` may be NULL: every cell is a polygon, stored as a
 * triangle when it has 3 points and as a quad when it has 4. */
stm_status stm__cells_copy(const stm__mem *mem, stm__cells *out, uint32_t num_vertices,
                           size_t num_cells, const uint8_t *types,
                           const uint32_t *offsets, const uint32_t *points,
                           char *detail);

/* Same checks on arrays already in memory, without copying (detail may be NULL). */
stm_status stm__cells_validate(uint32_t num_vertices, size_t num_cells,
                               const uint8_t *types, const uint32_t *offsets,
                               const uint32_t *points, char *detail);

void stm__cells_free(const stm__mem *mem, stm__cells *cells);

/* Builds the unique undirected edges of the cells (arrays as in stm__cells_validate,
 * already validated; `types` may be NULL meaning polygons). */
stm_status stm__graph_build(const stm__mem *mem, stm__graph *g, uint32_t num_vertices,
                            size_t num_cells, const uint8_t *types,
                            const uint32_t *offsets, const uint32_t *points);

void stm__graph_free(const stm__mem *mem, stm__graph *g);

/* The faces of a 3D cell type in VTK point order, counterclockwise seen from outside
 * (*count faces of up to 4 points, 255 ending a triangle; a quadratic cell's faces
 * split into linear pieces); NULL with *count = 0 for the other types.  Used by the vertex-normal error and the arrays' mesh order. */
const uint8_t (*stm__cell_faces(uint8_t type, size_t *count))[4];

/* The linear pieces of the surface of a 2D quadratic cell (quadratic and biquadratic
 * triangles and quads), in the cell's orientation (*count pieces of up to 4 points,
 * 255 ending a triangle); NULL with *count = 0 for the other types.  The 3D quadratic
 * cells' faces (stm__cell_faces) are split into pieces the same way. */
const uint8_t (*stm__cell_tiles(uint8_t type, size_t *count))[4];

#endif /* STM_MESH_H */
