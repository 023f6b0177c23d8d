/*
 * traj_predict.c - codec 3's spatial prediction of the per-vertex coefficients
 * (traj.h, docs/codec.md).
 *
 * A group's vertices are visited breadth first over the edge graph, from the
 * smallest unvisited vertex of every connected piece, neighbours in increasing id
 * order.  When vertex v is reached, its decoded neighbours are those visited before
 * it; every triangle (v, a, b) with a and b decoded whose edge ab borders another
 * triangle (a, b, d) with d decoded gives the parallelogram prediction a + b - d.
 * The prediction of a coefficient is the average of every parallelogram prediction,
 * else the average of the decoded neighbours, else 0.  Everything here is integer
 * arithmetic on the quantized coefficients, so the encoder and every decoder compute
 * the same predictions bit for bit; the traversal depends on the connectivity only.
 *
 * The parallelograms are summed per edge as values are decoded (traj.h), never listed:
 * their number grows with the square of the triangles around a fan's centre or on a
 * repeated triangle (issue 19: a 200k-triangle disc took 114 s to decode), while the
 * sums take O(triangles) per column.
 */
#include "traj/traj.h"

/* ---- triangles of the cells ---- */

/* Appends a triangle (the array holds the fan count of every cell: no growing). */
static void add_tri(stm__tri_mesh *m, uint32_t a, uint32_t b, uint32_t c)
{
    if (a == b || b == c || a == c)
        return; /* degenerate: predicts nothing */
    m->tris[3 * m->num_tris] = a;
    m->tris[3 * m->num_tris + 1] = b;
    m->tris[3 * m->num_tris + 2] = c;
    m->num_tris++;
}

static int is_surface(uint8_t type)
{
    return type == STM_CELL_TRIANGLE || type == STM_CELL_QUAD || type == STM_CELL_POLYGON;
}

stm_status stm__tri_mesh_build(const stm__mem *mem, const stm__cells *cells,
                               uint32_t num_vertices, stm__tri_mesh *out)
{
    size_t cap = 0, c, t, *fill;
    uint32_t i;
    memset(out, 0, sizeof(*out));
    out->num_vertices = num_vertices;
    /* Counted first, so that the array is allocated once at its size (a doubling
     * array held up to twice the triangles of a crafted polygon: issue 19). */
    for (c = 0; c < cells->num_cells; c++) {
        uint32_t n = cells->offsets[c + 1] - cells->offsets[c];
        size_t tiles = 0;
        if (is_surface(cells->types ? cells->types[c] : STM_CELL_POLYGON) && n > 2)
            cap += n - 2;
        else if (cells->types && stm__cell_tiles(cells->types[c], &tiles))
            cap += 2 * tiles; /* a quadratic surface: its linear pieces, quads as 2 */
    }
    out->tris = (uint32_t *)stm__alloc_array(mem, cap + 1, 3 * sizeof(uint32_t));
    if (!out->tris)
        goto oom;
    for (c = 0; c < cells->num_cells; c++) {
        const uint32_t *p = cells->points + cells->offsets[c];
        uint32_t n = cells->offsets[c + 1] - cells->offsets[c];
        size_t tiles = 0, k;
        const uint8_t(*tile)[4] =
            cells->types ? stm__cell_tiles(cells->types[c], &tiles) : NULL;
        for (k = 0; k < tiles; k++) { /* a quadratic surface (mesh.h), each piece fanned */
            add_tri(out, p[tile[k][0]], p[tile[k][1]], p[tile[k][2]]);
            if (tile[k][3] != 255)
                add_tri(out, p[tile[k][0]], p[tile[k][2]], p[tile[k][3]]);
        }
        if (!is_surface(cells->types ? cells->types[c] : STM_CELL_POLYGON))
            continue;
        for (i = 2; i < n; i++) /* a fan from the first point */
            add_tri(out, p[0], p[i - 1], p[i]);
    }
    out->start = (size_t *)stm__calloc_array(mem, (size_t)num_vertices + 1, sizeof(size_t));
    out->inc = (uint32_t *)stm__alloc_array(mem, 3 * out->num_tris + 1, sizeof(uint32_t));
    fill = (size_t *)stm__alloc_array(mem, (size_t)num_vertices + 1, sizeof(size_t));
    if (!out->start || !out->inc || !fill) {
        stm__free(mem, fill);
        goto oom;
    }
    for (t = 0; t < 3 * out->num_tris; t++)
        out->start[out->tris[t] + 1]++;
    for (i = 0; i < num_vertices; i++)
        out->start[i + 1] += out->start[i];
    memcpy(fill, out->start, ((size_t)num_vertices + 1) * sizeof(size_t));
    for (t = 0; t < out->num_tris; t++)
        for (i = 0; i < 3; i++)
            out->inc[fill[out->tris[3 * t + i]]++] = (uint32_t)t;
    stm__free(mem, fill);
    return STM_OK;
oom:
    stm__tri_mesh_free(mem, out);
    return STM_ERROR_OUT_OF_MEMORY;
}

void stm__tri_mesh_free(const stm__mem *mem, stm__tri_mesh *m)
{
    stm__free(mem, m->tris);
    stm__free(mem, m->start);
    stm__free(mem, m->inc);
    memset(m, 0, sizeof(*m));
}

/* ---- the traversal ---- */

#define NONE UINT32_MAX
#define UNVISITED (UINT32_MAX - 1) /* (stm__traversal_build_ws) a group vertex not reached */

/* The sizes of a traversal's three lists, counted while its order and its edges are
 * made, so that each list is allocated once at its size (doubling arrays reallocated
 * and copied every list several times per group, and held up to twice its size). */
typedef struct trav_counts {
    size_t nb; /* earlier neighbours, over all positions */
    size_t pg; /* triangles (i, a, b) with a and b earlier */
    size_t up; /* incidences of the group's triangles */
} trav_counts;

/* Numbers the edges of the group's triangles (those with all three vertices in the
 * group): edge[3 t + c] receives the local id of the edge opposite corner c of
 * triangle t.  An edge {u, w}, u < w, is numbered while visiting u, with the mark of
 * w (mark[w] == u) telling whether {u, w} already has an id; so the work is the
 * incidences of the group's vertices, whatever the mesh.  corner[x] receives u's
 * corner in the triangle of incidence x (3 when the triangle is not the group's), for
 * list_predictors, which lists each such incidence once (cnt->up) and a triangle
 * (u, a, b) with a and b before u in the order (cnt->pg): counted here, where the
 * three positions are at hand. */
static uint32_t number_edges(const stm__tri_mesh *tri, const uint32_t *verts, uint32_t n,
                             const uint32_t *pos_of, uint32_t *mark, uint32_t *idof,
                             uint32_t *edge, uint8_t *corner, trav_counts *cnt)
{
    uint32_t s, count = 0, c;
    size_t x, nup = 0, npg = 0;
    for (s = 0; s < n; s++) {
        const uint32_t u = verts[s];
        for (x = tri->start[u]; x < tri->start[u + 1]; x++) {
            const uint32_t t = tri->inc[x], *tv = tri->tris + 3 * (size_t)t;
            const uint32_t p0 = pos_of[tv[0]], p1 = pos_of[tv[1]], p2 = pos_of[tv[2]];
            uint32_t cu, pu;
            if (p0 == NONE || p1 == NONE || p2 == NONE) {
                corner[x] = 3;
                continue;
            }
            /* The corners are distinct (add_tri drops degenerate triangles). */
            cu = tv[0] == u ? 0u : tv[1] == u ? 1u : 2u;
            corner[x] = (uint8_t)cu;
            pu = cu == 0 ? p0 : cu == 1 ? p1 : p2;
            nup++;
            npg += (p0 <= pu) & (p1 <= pu) & (p2 <= pu); /* u's own is equal */
            for (c = 0; c < 3; c++) {
                /* The edge opposite corner c, when u is its lower end: c != cu, and
                 * its other end is the third corner. */
                uint32_t w;
                if (c == cu)
                    continue;
                w = tv[3 - c - cu];
                if (w < u)
                    continue;
                if (mark[w] != u) {
                    mark[w] = u;
                    idof[w] = count++;
                }
                edge[3 * (size_t)t + c] = idof[w];
            }
        }
    }
    cnt->up = nup;
    cnt->pg = npg;
    return count;
}

/* Lists, in one pass, the earlier neighbours, the triangles (i, a, b) with a and b
 * earlier, and the edges opposite each position, into lists of the sizes cnt counted
 * (0 on allocation failure; never NULL, so that the traversal of a group without edges
 * is valid too). */
static int list_predictors(const stm__mem *mem, const stm__graph *graph,
                           const stm__tri_mesh *tri, const uint32_t *verts,
                           const uint32_t *pos_of, const uint32_t *edge,
                           const uint8_t *corner, const trav_counts *cnt, stm__traversal *t)
{
    size_t nnb = 0, npg = 0, nup = 0, e, x;
    uint32_t i, c, *nb, *pg, *up;
    t->nb = (uint32_t *)stm__alloc_array(mem, cnt->nb + 1, sizeof(uint32_t));
    t->pg = (uint32_t *)stm__alloc_array(mem, 3 * cnt->pg + 1, sizeof(uint32_t));
    t->up = (uint32_t *)stm__alloc_array(mem, cnt->up + 1, sizeof(uint32_t));
    if (!t->nb || !t->pg || !t->up)
        return 0;
    nb = t->nb;
    pg = t->pg;
    up = t->up;
    for (i = 0; i < t->n; i++) {
        uint32_t gv = verts[t->order[i]];
        t->nb_start[i] = nnb;
        t->pg_start[i] = npg;
        t->up_start[i] = nup;
        for (e = graph->start[gv]; e < graph->start[gv + 1]; e++) {
            uint32_t p = pos_of[graph->adj[e]];
            if (p != NONE && p < i)
                nb[nnb++] = p;
        }
        for (x = tri->start[gv]; x < tri->start[gv + 1]; x++) {
            const uint32_t tt = tri->inc[x], *tv = tri->tris + 3 * (size_t)tt;
            uint32_t pa, pb, id;
            c = corner[x]; /* gv's corner (number_edges), 3: not the group's */
            if (c == 3)
                continue;
            id = edge[3 * (size_t)tt + c];
            /* gv is the opposite vertex d of the parallelograms across this edge. */
            up[nup++] = id;
            pa = pos_of[tv[(c + 1) % 3]];
            pb = pos_of[tv[(c + 2) % 3]];
            if (pa < i && pb < i) {
                pg[3 * npg] = id;
                pg[3 * npg + 1] = pa;
                pg[3 * npg + 2] = pb;
                npg++;
            }
        }
    }
    t->nb_start[t->n] = nnb;
    t->pg_start[t->n] = npg;
    t->up_start[t->n] = nup;
    return 1;
}

stm_status stm__traversal_ws_init(const stm__mem *mem, stm__traversal_ws *ws,
                                  uint32_t num_vertices, size_t num_tris)
{
    uint32_t i;
    memset(ws, 0, sizeof(*ws));
    if (num_tris > (UINT32_MAX - 1) / 3)
        return STM_ERROR_OUT_OF_MEMORY; /* edge ids are 32-bit */
    ws->num_vertices = num_vertices;
    ws->local = (uint32_t *)stm__alloc_array(mem, (size_t)num_vertices + 1, sizeof(uint32_t));
    ws->pos_of = (uint32_t *)stm__alloc_array(mem, (size_t)num_vertices + 1, sizeof(uint32_t));
    ws->mark = (uint32_t *)stm__alloc_array(mem, (size_t)num_vertices + 1, sizeof(uint32_t));
    ws->idof = (uint32_t *)stm__alloc_array(mem, (size_t)num_vertices + 1, sizeof(uint32_t));
    ws->edge = (uint32_t *)stm__alloc_array(mem, 3 * num_tris + 1, sizeof(uint32_t));
    ws->corner = (uint8_t *)stm__alloc_array(mem, 3 * num_tris + 1, 1);
    if (!ws->local || !ws->pos_of || !ws->mark || !ws->idof || !ws->edge || !ws->corner) {
        stm__traversal_ws_free(mem, ws);
        return STM_ERROR_OUT_OF_MEMORY;
    }
    for (i = 0; i < num_vertices; i++)
        ws->local[i] = ws->pos_of[i] = ws->mark[i] = NONE;
    return STM_OK;
}

void stm__traversal_ws_free(const stm__mem *mem, stm__traversal_ws *ws)
{
    stm__free(mem, ws->local);
    stm__free(mem, ws->pos_of);
    stm__free(mem, ws->mark);
    stm__free(mem, ws->idof);
    stm__free(mem, ws->edge);
    stm__free(mem, ws->corner);
    memset(ws, 0, sizeof(*ws));
}

stm_status stm__traversal_build_ws(const stm__mem *mem, stm__traversal_ws *ws,
                                   const stm__graph *graph, const stm__tri_mesh *tri,
                                   const uint32_t *verts, uint32_t n, stm__traversal *out)
{
    uint32_t *local = ws->local, *pos_of = ws->pos_of;
    uint32_t head, tail, s, i;
    size_t e;
    trav_counts cnt = {0, 0, 0};
    int ok;
    memset(out, 0, sizeof(*out));
    out->n = n;
    out->order = (uint32_t *)stm__alloc_array(mem, (size_t)n + 1, sizeof(uint32_t));
    out->nb_start = (size_t *)stm__alloc_array(mem, (size_t)n + 1, sizeof(size_t));
    out->pg_start = (size_t *)stm__alloc_array(mem, (size_t)n + 1, sizeof(size_t));
    out->up_start = (size_t *)stm__alloc_array(mem, (size_t)n + 1, sizeof(size_t));
    if (!out->order || !out->nb_start || !out->pg_start || !out->up_start) {
        stm__traversal_free(mem, out);
        return STM_ERROR_OUT_OF_MEMORY;
    }
    /* pos_of of the group's vertices is UNVISITED until they are reached, so that the
     * search reads one array per edge (pos_of: NONE outside the group, UNVISITED, or the
     * position) and local only once per vertex. */
    for (i = 0; i < n; i++) {
        local[verts[i]] = i;
        pos_of[verts[i]] = UNVISITED;
    }
    /* Breadth first; pos_of (by global id) doubles as the visited mark. */
    head = tail = 0;
    for (s = 0; s < n; s++) {
        if (pos_of[verts[s]] != UNVISITED)
            continue;
        pos_of[verts[s]] = tail;
        out->order[tail++] = s;
        while (head < tail) {
            const uint32_t at = head, gv = verts[out->order[head++]];
            for (e = graph->start[gv]; e < graph->start[gv + 1]; e++) {
                const uint32_t w = graph->adj[e], pw = pos_of[w];
                if (pw == UNVISITED) {
                    pos_of[w] = tail;
                    out->order[tail++] = local[w];
                } else if (pw < at) {
                    /* An earlier neighbour of position at (list_predictors): a
                     * neighbour without a position yet gets one after it. */
                    cnt.nb++;
                }
            }
        }
    }
    out->num_edges =
        number_edges(tri, verts, n, pos_of, ws->mark, ws->idof, ws->edge, ws->corner, &cnt);
    ok = list_predictors(mem, graph, tri, verts, pos_of, ws->edge, ws->corner, &cnt, out);
    /* Leave the workspace as found: only the group's own vertices were set (mark is
     * set on triangle corners inside the group only). */
    for (i = 0; i < n; i++)
        local[verts[i]] = pos_of[verts[i]] = ws->mark[verts[i]] = NONE;
    if (!ok) {
        stm__traversal_free(mem, out);
        return STM_ERROR_OUT_OF_MEMORY;
    }
    return STM_OK;
}

stm_status stm__traversal_build(const stm__mem *mem, const stm__graph *graph,
                                const stm__tri_mesh *tri, const uint32_t *verts, uint32_t n,
                                stm__traversal *out)
{
    stm__traversal_ws ws;
    stm_status st = stm__traversal_ws_init(mem, &ws, graph->num_vertices, tri->num_tris);
    if (st != STM_OK) {
        memset(out, 0, sizeof(*out));
        return st;
    }
    st = stm__traversal_build_ws(mem, &ws, graph, tri, verts, n, out);
    stm__traversal_ws_free(mem, &ws);
    return st;
}

void stm__traversal_free(const stm__mem *mem, stm__traversal *t)
{
    stm__free(mem, t->order);
    stm__free(mem, t->nb_start);
    stm__free(mem, t->nb);
    stm__free(mem, t->pg_start);
    stm__free(mem, t->pg);
    stm__free(mem, t->up_start);
    stm__free(mem, t->up);
    memset(t, 0, sizeof(*t));
}

stm_status stm__pg_state_alloc(const stm__mem *mem, const stm__traversal *t, stm__pg_state *s)
{
    s->num_edges = t->num_edges;
    s->count = (uint32_t *)stm__alloc_array(mem, (size_t)t->num_edges + 1, sizeof(uint32_t));
    s->sum = (uint64_t *)stm__alloc_array(mem, (size_t)t->num_edges + 1, sizeof(uint64_t));
    if (!s->count || !s->sum) {
        stm__pg_state_free(mem, s);
        return STM_ERROR_OUT_OF_MEMORY;
    }
    stm__pg_state_reset(s);
    return STM_OK;
}

void stm__pg_state_reset(stm__pg_state *s)
{
    memset(s->count, 0, (size_t)s->num_edges * sizeof(uint32_t));
    memset(s->sum, 0, (size_t)s->num_edges * sizeof(uint64_t));
}

void stm__pg_state_free(const stm__mem *mem, stm__pg_state *s)
{
    stm__free(mem, s->count);
    stm__free(mem, s->sum);
    s->count = NULL;
    s->sum = NULL;
    s->num_edges = 0;
}

/* ---- prediction ---- */

/* The bodies are traj.h's inline functions (one definition; the decoder's column loop
 * inlines them, payload_traj.c). */
int64_t stm__predict(const stm__traversal *t, uint32_t pred, const int32_t *vals, uint32_t i,
                     const stm__pg_state *pg)
{
    return stm__predict_inline(t, pred, vals, i, pg);
}

void stm__predict_decoded(const stm__traversal *t, const int32_t *vals, uint32_t i,
                          stm__pg_state *pg)
{
    stm__predict_decoded_inline(t, vals[i], i, pg);
}

unsigned stm__predict_ctx(const stm__traversal *t, const int32_t *resid, uint32_t i)
{
    return stm__predict_ctx_inline(t, resid, i);
}

unsigned stm__predict_ctx5(const stm__traversal *t, const int32_t *resid, uint32_t i,
                           unsigned *sign_ctx)
{
    size_t x, b = t->nb_start[i], e = t->nb_start[i + 1];
    uint64_t s = 0;
    int64_t sum = 0;
    *sign_ctx = 0;
    if (e == b)
        return 1;
    for (x = b; x < e; x++) {
        int32_t r = resid[t->nb[x]];
        s += (uint64_t)(r < 0 ? -(int64_t)r : r);
        sum += r;
    }
    *sign_ctx = sum == 0 ? 0u : sum > 0 ? 1u : 2u;
    return stm__predict_level5(s, (uint64_t)(e - b));
}
