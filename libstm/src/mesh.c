/*
 * mesh.c - validation of VTK-style cells and the edge graph derived from them.
 */
#include "mesh.h"

#include <stdio.h>
#include <stdlib.h>

int stm__cell_point_count(uint8_t type)
{
    switch (type) {
    case STM_CELL_VERTEX: return 1;
    case STM_CELL_LINE: return 2;
    case STM_CELL_POLY_LINE: return -2;
    case STM_CELL_TRIANGLE: return 3;
    case STM_CELL_POLYGON: return -3;
    case STM_CELL_QUAD: return 4;
    case STM_CELL_TETRA: return 4;
    case STM_CELL_HEXAHEDRON: return 8;
    case STM_CELL_WEDGE: return 6;
    case STM_CELL_PYRAMID: return 5;
    case STM_CELL_QUADRATIC_EDGE: return 3;
    case STM_CELL_QUADRATIC_TRIANGLE: return 6;
    case STM_CELL_QUADRATIC_QUAD: return 8;
    case STM_CELL_QUADRATIC_TETRA: return 10;
    case STM_CELL_QUADRATIC_HEXAHEDRON: return 20;
    case STM_CELL_QUADRATIC_WEDGE: return 15;
    case STM_CELL_QUADRATIC_PYRAMID: return 13;
    case STM_CELL_BIQUADRATIC_QUAD: return 9;
    case STM_CELL_TRIQUADRATIC_HEXAHEDRON: return 27;
    case STM_CELL_BIQUADRATIC_TRIANGLE: return 7;
    default: return 0;
    }
}

int stm__cell_format_minor(uint8_t type)
{
    return type >= STM_CELL_QUADRATIC_EDGE && stm__cell_point_count(type) > 0 ? 5 : 0;
}

stm_status stm__cells_validate(uint32_t num_vertices, size_t num_cells,
                               const uint8_t *types, const uint32_t *offsets,
                               const uint32_t *points, char *detail)
{
    char scratch[STM__DETAIL_SIZE];
    size_t c, i;
    if (!detail)
        detail = scratch;
    if (num_vertices == 0)
        return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT, "the mesh has no vertices");
    if (num_cells == 0)
        return STM_OK;
    if (!offsets || !points)
        return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                         "cell offsets and connectivity must not be NULL");
    if (num_cells >= UINT32_MAX)
        return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT, "too many cells (%zu)",
                         num_cells);
    if (offsets[0] != 0)
        return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                         "cell offsets must start at 0 (got %u)", (unsigned)offsets[0]);
    for (c = 0; c < num_cells; c++) {
        uint32_t n;
        int want;
        if (offsets[c + 1] < offsets[c])
            return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                             "cell offsets decrease at cell %zu", c);
        n = offsets[c + 1] - offsets[c];
        if (types) {
            want = stm__cell_point_count(types[c]);
            if (want == 0)
                return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                                 "cell %zu has unknown VTK cell type %u", c,
                                 (unsigned)types[c]);
        } else {
            want = -3;
        }
        if ((want > 0 && n != (uint32_t)want) || (want < 0 && n < (uint32_t)-want))
            return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                             "cell %zu of type %u has %u points", c,
                             types ? (unsigned)types[c] : (unsigned)STM_CELL_POLYGON,
                             (unsigned)n);
        for (i = offsets[c]; i < offsets[c + 1]; i++)
            if (points[i] >= num_vertices)
                return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                                 "cell %zu uses vertex %u but the mesh has %u vertices", c,
                                 (unsigned)points[i], (unsigned)num_vertices);
    }
    return STM_OK;
}

stm_status stm__cells_copy(const stm__mem *mem, stm__cells *out, uint32_t num_vertices,
                           size_t num_cells, const uint8_t *types,
                           const uint32_t *offsets, const uint32_t *points,
                           char *detail)
{
    size_t c, total;
    stm_status st = stm__cells_validate(num_vertices, num_cells, types, offsets, points,
                                        detail);
    memset(out, 0, sizeof(*out));
    if (st != STM_OK)
        return st;
    total = num_cells ? offsets[num_cells] : 0;
    out->num_vertices = num_vertices;
    out->num_cells = num_cells;
    out->types = (uint8_t *)stm__alloc_array(mem, num_cells + 1, 1);
    out->offsets = (uint32_t *)stm__alloc_array(mem, num_cells + 1, sizeof(uint32_t));
    out->points = (uint32_t *)stm__alloc_array(mem, total + 1, sizeof(uint32_t));
    if (!out->types || !out->offsets || !out->points) {
        stm__cells_free(mem, out);
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory copying %zu cells",
                         num_cells);
    }
    out->offsets[0] = 0;
    for (c = 0; c < num_cells; c++) {
        uint32_t n = offsets[c + 1] - offsets[c];
        if (types)
            out->types[c] = types[c];
        else
            out->types[c] = (uint8_t)(n == 3 ? STM_CELL_TRIANGLE
                                             : n == 4 ? STM_CELL_QUAD : STM_CELL_POLYGON);
        out->offsets[c + 1] = offsets[c + 1];
    }
    if (total)
        memcpy(out->points, points, total * sizeof(uint32_t));
    return STM_OK;
}

void stm__cells_free(const stm__mem *mem, stm__cells *cells)
{
    stm__free(mem, cells->types);
    stm__free(mem, cells->offsets);
    stm__free(mem, cells->points);
    memset(cells, 0, sizeof(*cells));
}

/* Local edges of the 3D cells, in VTK point order. */
static const uint8_t tetra_edges[6][2] = {{0, 1}, {1, 2}, {2, 0}, {0, 3}, {1, 3}, {2, 3}};
static const uint8_t hex_edges[12][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6},
                                         {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
static const uint8_t wedge_edges[9][2] = {{0, 1}, {1, 2}, {2, 0}, {3, 4}, {4, 5},
                                          {5, 3}, {0, 3}, {1, 4}, {2, 5}};
static const uint8_t pyramid_edges[8][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0},
                                            {0, 4}, {1, 4}, {2, 4}, {3, 4}};

/* The quadratic cells (format 1.5), generated from the linear tables above and VTK's
 * point order (scripts/gen_quadratic_tables.py prints them): corners first, then one
 * mid-edge node per edge of the linear cell in the order of its edge table
 * (tetra_edges, hex_edges, wedge_edges, pyramid_edges; a triangle's (0,1), (1,2),
 * (2,0), a quad's (0,1) .. (3,0)), then the centre nodes.
 *
 * Edges: every edge (a, b) of the linear cell with its mid node m gives the two edges
 * (a, m) and (m, b), in table order.  A centre node is joined to the mid nodes of its
 * face (a biquadratic quad's node 8 to 4-7, a biquadratic triangle's node 6 to 3-5,
 * a triquadratic hexahedron's face node 20 + f to the mid nodes of face f of
 * hex_faces), and the volume node 26 to the six face nodes.  These are the lines of
 * the cell's own node grid, the isoparametric lines through its nodes, so each node
 * is joined to the nodes it is interpolated between, and a cell of n points has at
 * most 2n edges, as the linear cells (conn_codec.c's list pool relies on that).  The
 * centre nodes are not joined to corners: a corner is two grid steps from the centre.
 *
 * Faces and tiles: each face of a 3D quadratic cell is split into linear pieces,
 * with the orientation of its linear face: a 6-point triangle into its 4 corner-mid
 * triangles (a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca); an 8-point quad into
 * 4 corner triangles and the quad of its mid nodes; a 9-point quad (with its centre e)
 * into 4 quads (a, ab, e, da) ...; a 7-point triangle into 3 quads (a, ab, e, ca) ....
 * The 2D quadratic cells are split the same way (their "tiles").  A face shared by
 * two 3D cells gives the same pieces in both, so the vertex-normal metric still finds
 * the inside faces by their points; and a vertex normal sums the pieces around each
 * node, mid nodes included, as shading a quadratic surface through its nodes does. */
static const uint8_t qtetra_edges[12][2] = {
    {0, 4}, {4, 1}, {1, 5}, {5, 2}, {2, 6}, {6, 0}, {0, 7}, {7, 3}, {1, 8}, {8, 3}, {2, 9},
    {9, 3}};
static const uint8_t qtetra_faces[16][4] = {
    {0, 4, 7, 255}, {4, 1, 8, 255}, {7, 8, 3, 255}, {4, 8, 7, 255}, {1, 5, 8, 255},
    {5, 2, 9, 255}, {8, 9, 3, 255}, {5, 9, 8, 255}, {2, 6, 9, 255}, {6, 0, 7, 255},
    {9, 7, 3, 255}, {6, 7, 9, 255}, {0, 6, 4, 255}, {6, 2, 5, 255}, {4, 5, 1, 255},
    {6, 5, 4, 255}};
static const uint8_t qhex_edges[24][2] = {
    {0, 8}, {8, 1}, {1, 9}, {9, 2}, {2, 10}, {10, 3}, {3, 11}, {11, 0}, {4, 12}, {12, 5},
    {5, 13}, {13, 6}, {6, 14}, {14, 7}, {7, 15}, {15, 4}, {0, 16}, {16, 4}, {1, 17},
    {17, 5}, {2, 18}, {18, 6}, {3, 19}, {19, 7}};
static const uint8_t qhex_faces[30][4] = {
    {0, 16, 11, 255}, {16, 4, 15, 255}, {15, 7, 19, 255}, {19, 3, 11, 255},
    {16, 15, 19, 11}, {1, 9, 17, 255}, {9, 2, 18, 255}, {18, 6, 13, 255}, {13, 5, 17, 255},
    {9, 18, 13, 17}, {0, 8, 16, 255}, {8, 1, 17, 255}, {17, 5, 12, 255}, {12, 4, 16, 255},
    {8, 17, 12, 16}, {3, 19, 10, 255}, {19, 7, 14, 255}, {14, 6, 18, 255},
    {18, 2, 10, 255}, {19, 14, 18, 10}, {0, 11, 8, 255}, {11, 3, 10, 255}, {10, 2, 9, 255},
    {9, 1, 8, 255}, {11, 10, 9, 8}, {4, 12, 15, 255}, {12, 5, 13, 255}, {13, 6, 14, 255},
    {14, 7, 15, 255}, {12, 13, 14, 15}};
static const uint8_t qwedge_edges[18][2] = {
    {0, 6}, {6, 1}, {1, 7}, {7, 2}, {2, 8}, {8, 0}, {3, 9}, {9, 4}, {4, 10}, {10, 5},
    {5, 11}, {11, 3}, {0, 12}, {12, 3}, {1, 13}, {13, 4}, {2, 14}, {14, 5}};
static const uint8_t qwedge_faces[23][4] = {
    {0, 6, 8, 255}, {6, 1, 7, 255}, {8, 7, 2, 255}, {6, 7, 8, 255}, {3, 11, 9, 255},
    {11, 5, 10, 255}, {9, 10, 4, 255}, {11, 10, 9, 255}, {0, 12, 6, 255}, {12, 3, 9, 255},
    {9, 4, 13, 255}, {13, 1, 6, 255}, {12, 9, 13, 6}, {1, 13, 7, 255}, {13, 4, 10, 255},
    {10, 5, 14, 255}, {14, 2, 7, 255}, {13, 10, 14, 7}, {0, 8, 12, 255}, {8, 2, 14, 255},
    {14, 5, 11, 255}, {11, 3, 12, 255}, {8, 14, 11, 12}};
static const uint8_t qpyramid_edges[16][2] = {
    {0, 5}, {5, 1}, {1, 6}, {6, 2}, {2, 7}, {7, 3}, {3, 8}, {8, 0}, {0, 9}, {9, 4},
    {1, 10}, {10, 4}, {2, 11}, {11, 4}, {3, 12}, {12, 4}};
static const uint8_t qpyramid_faces[21][4] = {
    {0, 8, 5, 255}, {8, 3, 7, 255}, {7, 2, 6, 255}, {6, 1, 5, 255}, {8, 7, 6, 5},
    {0, 5, 9, 255}, {5, 1, 10, 255}, {9, 10, 4, 255}, {5, 10, 9, 255}, {1, 6, 10, 255},
    {6, 2, 11, 255}, {10, 11, 4, 255}, {6, 11, 10, 255}, {2, 7, 11, 255}, {7, 3, 12, 255},
    {11, 12, 4, 255}, {7, 12, 11, 255}, {3, 8, 12, 255}, {8, 0, 9, 255}, {12, 9, 4, 255},
    {8, 9, 12, 255}};
static const uint8_t triqhex_edges[54][2] = {
    {0, 8}, {8, 1}, {1, 9}, {9, 2}, {2, 10}, {10, 3}, {3, 11}, {11, 0}, {4, 12}, {12, 5},
    {5, 13}, {13, 6}, {6, 14}, {14, 7}, {7, 15}, {15, 4}, {0, 16}, {16, 4}, {1, 17},
    {17, 5}, {2, 18}, {18, 6}, {3, 19}, {19, 7}, {20, 16}, {20, 15}, {20, 19}, {20, 11},
    {21, 9}, {21, 18}, {21, 13}, {21, 17}, {22, 8}, {22, 17}, {22, 12}, {22, 16}, {23, 19},
    {23, 14}, {23, 18}, {23, 10}, {24, 11}, {24, 10}, {24, 9}, {24, 8}, {25, 12}, {25, 13},
    {25, 14}, {25, 15}, {26, 20}, {26, 21}, {26, 22}, {26, 23}, {26, 24}, {26, 25}};
static const uint8_t triqhex_faces[24][4] = {
    {0, 16, 20, 11}, {16, 4, 15, 20}, {20, 15, 7, 19}, {11, 20, 19, 3}, {1, 9, 21, 17},
    {9, 2, 18, 21}, {21, 18, 6, 13}, {17, 21, 13, 5}, {0, 8, 22, 16}, {8, 1, 17, 22},
    {22, 17, 5, 12}, {16, 22, 12, 4}, {3, 19, 23, 10}, {19, 7, 14, 23}, {23, 14, 6, 18},
    {10, 23, 18, 2}, {0, 11, 24, 8}, {11, 3, 10, 24}, {24, 10, 2, 9}, {8, 24, 9, 1},
    {4, 12, 25, 15}, {12, 5, 13, 25}, {25, 13, 6, 14}, {15, 25, 14, 7}};
static const uint8_t qtri_edges[6][2] = {
    {0, 3}, {3, 1}, {1, 4}, {4, 2}, {2, 5}, {5, 0}};
static const uint8_t qtri_tiles[4][4] = {
    {0, 3, 5, 255}, {3, 1, 4, 255}, {5, 4, 2, 255}, {3, 4, 5, 255}};
static const uint8_t biqtri_edges[9][2] = {
    {0, 3}, {3, 1}, {1, 4}, {4, 2}, {2, 5}, {5, 0}, {6, 3}, {6, 4}, {6, 5}};
static const uint8_t biqtri_tiles[3][4] = {
    {0, 3, 6, 5}, {3, 1, 4, 6}, {6, 4, 2, 5}};
static const uint8_t qquad_edges[8][2] = {
    {0, 4}, {4, 1}, {1, 5}, {5, 2}, {2, 6}, {6, 3}, {3, 7}, {7, 0}};
static const uint8_t qquad_tiles[5][4] = {
    {0, 4, 7, 255}, {4, 1, 5, 255}, {5, 2, 6, 255}, {6, 3, 7, 255}, {4, 5, 6, 7}};
static const uint8_t biqquad_edges[12][2] = {
    {0, 4}, {4, 1}, {1, 5}, {5, 2}, {2, 6}, {6, 3}, {3, 7}, {7, 0}, {8, 4}, {8, 5}, {8, 6},
    {8, 7}};
static const uint8_t biqquad_tiles[4][4] = {
    {0, 4, 8, 7}, {4, 1, 5, 8}, {8, 5, 2, 6}, {7, 8, 6, 3}};
static const uint8_t qedge_edges[2][2] = {
    {0, 2}, {2, 1}};

/* Calls emit(a, b) for every edge of a cell; the same edge may come several times. */
typedef struct edge_sink {
    uint64_t *pairs;   /* NULL: count only */
    size_t count;
} edge_sink;

static void sink_edge(edge_sink *s, uint32_t a, uint32_t b)
{
    if (a == b)
        return;
    if (s->pairs) {
        uint32_t lo = a < b ? a : b, hi = a < b ? b : a;
        s->pairs[s->count] = ((uint64_t)lo << 32) | hi;
    }
    s->count++;
}

static void cell_edges(edge_sink *s, uint8_t type, const uint32_t *p, uint32_t n)
{
    const uint8_t(*table)[2] = NULL;
    size_t m = 0, i;
    switch (type) {
    case STM_CELL_VERTEX: return;
    case STM_CELL_LINE:
    case STM_CELL_POLY_LINE:
        for (i = 0; i + 1 < n; i++)
            sink_edge(s, p[i], p[i + 1]);
        return;
    case STM_CELL_TETRA: table = tetra_edges; m = 6; break;
    case STM_CELL_HEXAHEDRON: table = hex_edges; m = 12; break;
    case STM_CELL_WEDGE: table = wedge_edges; m = 9; break;
    case STM_CELL_PYRAMID: table = pyramid_edges; m = 8; break;
    default:
        if (type >= STM_CELL_QUADRATIC_EDGE) {
            table = stm__cell_quadratic_edges(type, &m);
            break;
        }
        /* triangle, quad, polygon: the closed boundary */
        for (i = 0; i < n; i++)
            sink_edge(s, p[i], p[(i + 1) % n]);
        return;
    }
    for (i = 0; i < m; i++)
        sink_edge(s, p[table[i][0]], p[table[i][1]]);
}

const uint8_t (*stm__cell_quadratic_edges(uint8_t type, size_t *count))[2]
{
    switch (type) {
    case STM_CELL_QUADRATIC_EDGE: *count = 2; return qedge_edges;
    case STM_CELL_QUADRATIC_TRIANGLE: *count = 6; return qtri_edges;
    case STM_CELL_QUADRATIC_QUAD: *count = 8; return qquad_edges;
    case STM_CELL_QUADRATIC_TETRA: *count = 12; return qtetra_edges;
    case STM_CELL_QUADRATIC_HEXAHEDRON: *count = 24; return qhex_edges;
    case STM_CELL_QUADRATIC_WEDGE: *count = 18; return qwedge_edges;
    case STM_CELL_QUADRATIC_PYRAMID: *count = 16; return qpyramid_edges;
    case STM_CELL_BIQUADRATIC_QUAD: *count = 12; return biqquad_edges;
    case STM_CELL_TRIQUADRATIC_HEXAHEDRON: *count = 54; return triqhex_edges;
    case STM_CELL_BIQUADRATIC_TRIANGLE: *count = 9; return biqtri_edges;
    default: *count = 0; return NULL;
    }
}

stm_status stm__graph_build(const stm__mem *mem, stm__graph *g, uint32_t num_vertices,
                            size_t num_cells, const uint8_t *types,
                            const uint32_t *offsets, const uint32_t *points)
{
    edge_sink s = {NULL, 0};
    size_t c, i, unique = 0;
    memset(g, 0, sizeof(*g));
    g->num_vertices = num_vertices;
    for (c = 0; c < num_cells; c++) {
        uint32_t n = offsets[c + 1] - offsets[c];
        cell_edges(&s, types ? types[c] : (uint8_t)STM_CELL_POLYGON, points + offsets[c], n);
    }
    s.pairs = (uint64_t *)stm__alloc_array(mem, s.count + 1, sizeof(uint64_t));
    g->start = (size_t *)stm__calloc_array(mem, (size_t)num_vertices + 1, sizeof(size_t));
    if (!s.pairs || !g->start)
        goto oom;
    s.count = 0;
    for (c = 0; c < num_cells; c++) {
        uint32_t n = offsets[c + 1] - offsets[c];
        cell_edges(&s, types ? types[c] : (uint8_t)STM_CELL_POLYGON, points + offsets[c], n);
    }
    {
        /* Sort the pairs (lo << 32 | hi) and drop duplicates: two counting sorts, by hi
         * then (stable) by lo, which leave them in the order of the 64-bit keys with no
         * comparison (the insertion sort of each lo's list of hi it replaced mispredicted
         * a branch at about every step; a hub took qsort). */
        size_t *bucket = (size_t *)stm__alloc_array(mem, (size_t)num_vertices + 1,
                                                    sizeof(size_t));
        uint64_t *tmp = (uint64_t *)stm__alloc_array(mem, s.count + 1, sizeof(uint64_t));
        size_t v;
        if (!bucket || !tmp) {
            stm__free(mem, bucket);
            stm__free(mem, tmp);
            goto oom;
        }
        memset(bucket, 0, ((size_t)num_vertices + 1) * sizeof(size_t));
        for (i = 0; i < s.count; i++)
            bucket[(uint32_t)s.pairs[i] + 1]++;
        for (v = 0; v < num_vertices; v++)
            bucket[v + 1] += bucket[v];
        for (i = 0; i < s.count; i++)
            tmp[bucket[(uint32_t)s.pairs[i]]++] = s.pairs[i];
        memset(bucket, 0, ((size_t)num_vertices + 1) * sizeof(size_t));
        for (i = 0; i < s.count; i++)
            bucket[(uint32_t)(tmp[i] >> 32) + 1]++;
        for (v = 0; v < num_vertices; v++)
            bucket[v + 1] += bucket[v];
        for (i = 0; i < s.count; i++)
            s.pairs[bucket[(uint32_t)(tmp[i] >> 32)]++] = tmp[i];
        for (i = 0; i < s.count; i++)
            if (i == 0 || s.pairs[i] != s.pairs[i - 1])
                s.pairs[unique++] = s.pairs[i];
        stm__free(mem, bucket);
        stm__free(mem, tmp);
    }
    g->num_edges = unique;
    g->adj = (uint32_t *)stm__alloc_array(mem, 2 * unique + 1, sizeof(uint32_t));
    if (!g->adj)
        goto oom;
    for (i = 0; i < unique; i++) {
        g->start[(uint32_t)(s.pairs[i] >> 32) + 1]++;
        g->start[(uint32_t)s.pairs[i] + 1]++;
    }
    for (i = 0; i < num_vertices; i++)
        g->start[i + 1] += g->start[i];
    {
        /* Scatter both directions of every edge (the lists come out sorted: below). */
        size_t *fill = (size_t *)stm__alloc_array(mem, (size_t)num_vertices + 1,
                                                  sizeof(size_t));
        if (!fill)
            goto oom;
        memcpy(fill, g->start, ((size_t)num_vertices + 1) * sizeof(size_t));
        for (i = 0; i < unique; i++) {
            uint32_t lo = (uint32_t)(s.pairs[i] >> 32), hi = (uint32_t)s.pairs[i];
            g->adj[fill[lo]++] = hi;
            g->adj[fill[hi]++] = lo;
        }
        stm__free(mem, fill);
    }
    /* Each list is sorted as scattered (no sort needed): the pairs are in key order, so a vertex x
     * first receives its lower neighbours (the pairs (lo, x), in increasing lo), then
     * its higher ones (the pairs (x, hi), after every pair of a smaller lo, in
     * increasing hi). */
    stm__free(mem, s.pairs);
    return STM_OK;
oom:
    stm__free(mem, s.pairs);
    stm__graph_free(mem, g);
    return STM_ERROR_OUT_OF_MEMORY;
}

void stm__graph_free(const stm__mem *mem, stm__graph *g)
{
    stm__free(mem, g->start);
    stm__free(mem, g->adj);
    memset(g, 0, sizeof(*g));
}

/* The faces of the 3D cells in VTK point order, each listed counterclockwise seen
 * from outside a positively oriented cell (docs/metrics.md); 255 ends a
 * triangle.  Checked by hand: each face's normal points away from the cell on VTK's
 * reference cell. */
static const uint8_t tetra_faces[4][4] = {{0, 1, 3, 255}, {1, 2, 3, 255},
                                          {2, 0, 3, 255}, {0, 2, 1, 255}};
static const uint8_t hex_faces[6][4] = {{0, 4, 7, 3}, {1, 2, 6, 5}, {0, 1, 5, 4},
                                        {3, 7, 6, 2}, {0, 3, 2, 1}, {4, 5, 6, 7}};
static const uint8_t wedge_faces[5][4] = {{0, 1, 2, 255}, {3, 5, 4, 255}, {0, 3, 4, 1},
                                          {1, 4, 5, 2}, {0, 2, 5, 3}};
static const uint8_t pyramid_faces[5][4] = {{0, 3, 2, 1}, {0, 1, 4, 255}, {1, 2, 4, 255},
                                            {2, 3, 4, 255}, {3, 0, 4, 255}};

/* The face table of a 3D cell type (*count faces of up to 4 points, 255 ending a
 * triangle); NULL with *count = 0 for the other types. */
const uint8_t (*stm__cell_faces(uint8_t type, size_t *count))[4]
{
    switch (type) {
    case STM_CELL_TETRA: *count = 4; return tetra_faces;
    case STM_CELL_HEXAHEDRON: *count = 6; return hex_faces;
    case STM_CELL_WEDGE: *count = 5; return wedge_faces;
    case STM_CELL_PYRAMID: *count = 5; return pyramid_faces;
    case STM_CELL_QUADRATIC_TETRA: *count = 16; return qtetra_faces;
    case STM_CELL_QUADRATIC_HEXAHEDRON: *count = 30; return qhex_faces;
    case STM_CELL_QUADRATIC_WEDGE: *count = 23; return qwedge_faces;
    case STM_CELL_QUADRATIC_PYRAMID: *count = 21; return qpyramid_faces;
    case STM_CELL_TRIQUADRATIC_HEXAHEDRON: *count = 24; return triqhex_faces;
    default: *count = 0; return NULL;
    }
}

const uint8_t (*stm__cell_tiles(uint8_t type, size_t *count))[4]
{
    switch (type) {
    case STM_CELL_QUADRATIC_TRIANGLE: *count = 4; return qtri_tiles;
    case STM_CELL_QUADRATIC_QUAD: *count = 5; return qquad_tiles;
    case STM_CELL_BIQUADRATIC_QUAD: *count = 4; return biqquad_tiles;
    case STM_CELL_BIQUADRATIC_TRIANGLE: *count = 3; return biqtri_tiles;
    default: *count = 0; return NULL;
    }
}
