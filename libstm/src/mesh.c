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
    default: return 0;
    }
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
    default: /* triangle, quad, polygon: the closed boundary */
        for (i = 0; i < n; i++)
            sink_edge(s, p[i], p[(i + 1) % n]);
        return;
    }
    for (i = 0; i < m; i++)
        sink_edge(s, p[table[i][0]], p[table[i][1]]);
}

static int cmp_u32(const void *a, const void *b)
{
    uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
    return (x > y) - (x < y);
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
        /* Sort the pairs (lo << 32 | hi) and drop duplicates: a counting sort by lo,
         * then an insertion sort of each lo's short list of hi (the same order as
         * sorting the 64-bit keys, several times faster than qsort). */
        size_t *bucket = (size_t *)stm__calloc_array(mem, (size_t)num_vertices + 1,
                                                     sizeof(size_t));
        uint32_t *his = (uint32_t *)stm__alloc_array(mem, s.count + 1, sizeof(uint32_t));
        size_t v, a, b;
        if (!bucket || !his) {
            stm__free(mem, bucket);
            stm__free(mem, his);
            goto oom;
        }
        for (i = 0; i < s.count; i++)
            bucket[(uint32_t)(s.pairs[i] >> 32) + 1]++;
        for (v = 0; v < num_vertices; v++)
            bucket[v + 1] += bucket[v];
        for (i = 0; i < s.count; i++)
            his[bucket[(uint32_t)(s.pairs[i] >> 32)]++] = (uint32_t)s.pairs[i];
        /* bucket[v] is now the end of v's list; its start is bucket[v - 1]. */
        for (v = 0; v < num_vertices; v++) {
            size_t lo = v ? bucket[v - 1] : 0, hi = bucket[v];
            if (hi - lo > 32) {
                qsort(his + lo, hi - lo, sizeof(uint32_t), cmp_u32); /* a hub */
            } else {
                for (a = lo + 1; a < hi; a++) {
                    uint32_t x = his[a];
                    for (b = a; b > lo && his[b - 1] > x; b--)
                        his[b] = his[b - 1];
                    his[b] = x;
                }
            }
            for (a = lo; a < hi; a++)
                if (a == lo || his[a] != his[a - 1])
                    s.pairs[unique++] = (uint64_t)v << 32 | his[a];
        }
        stm__free(mem, bucket);
        stm__free(mem, his);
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
        /* Scatter both directions of every edge; the lists are sorted below. */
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
    /* Insertion sort per vertex: neighbour lists are short. */
    for (i = 0; i < num_vertices; i++) {
        size_t a, b;
        for (a = g->start[i] + 1; a < g->start[i + 1]; a++) {
            uint32_t v = g->adj[a];
            for (b = a; b > g->start[i] && g->adj[b - 1] > v; b--)
                g->adj[b] = g->adj[b - 1];
            g->adj[b] = v;
        }
    }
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
    default: *count = 0; return NULL;
    }
}
