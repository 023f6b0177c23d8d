/*
 * conn_traversal.c - the traversal order and the CONN encoding 3 coder of
 * conn_traversal.h.  docs/connectivity.md ("Encoding 3") is the normative description of
 * the stream; keep the two in step.
 *
 * Coder and decoder share one model (ct_model) and take the same decisions from what is
 * already coded.  State: a FIFO of gates (directed edges of coded triangles), per coded
 * vertex a list of its neighbours in the coded triangles (most recent first) with the
 * number of coded triangles on each edge, and `next_new`, one past the largest id
 * coded.  A gate whose edge already has two triangles is dropped without a symbol; for
 * any other gate one bit tells whether the next triangle is across it.  When the FIFO
 * is empty the next triangle is a seed: its three ids are coded as vertices.  A vertex
 * is "the next new one" (id next_new), else one of at most CT_NCAND candidates (the
 * neighbours of the gate's ends, those on open edges first), else explicit.
 *
 * Work is bounded: a triangle pushes at most 3 gates, each popped once; every list walk
 * stops after CT_SCAN nodes; every array is O(number of point ids).
 */
#include "coding/conn_traversal.h"

#include "coding/range_coder.h"

#define CT_NCAND 8     /* candidates for a vertex */
#define CT_SCAN 32     /* list nodes walked per look-up */
#define CT_KINDS 4     /* vertex kinds: seed point 0, 1, 2; third vertex of a gate */
#define CT_NONE 0xFFFFFFFFu
#define CT_ORDER_SCAN 256 /* incidence entries the order looks at per gate */

typedef struct ct_node {
    uint32_t id;    /* the neighbour */
    uint32_t next;  /* next node, CT_NONE at the end */
    uint32_t count; /* coded triangles on the edge (saturating at 255) */
} ct_node;

typedef struct ct_model {
    stm__rc_prob attach[2];            /* [more gates queued] */
    stm__rc_prob is_new[CT_KINDS][3];  /* [kind][min(candidates, 2)] */
    stm__rc_prob hit[CT_KINDS][3];
    stm__rc_prob idx[2][CT_NCAND - 1]; /* [kind == 3][position] */
    stm__rc_prob flip;
    stm__rc_prob rot_nz[2], rot_two[2]; /* [flip] */
    stm__int_model expl;
    uint32_t limit;    /* ids are below this: min(V, 3 num_cells) */
    uint32_t next_new; /* one past the largest id coded */
    uint32_t *head;    /* per id: its first node */
    ct_node *nodes;
    size_t num_nodes, node_cap;
    uint32_t *gates;   /* pairs */
    size_t qhead, qtail, qcap; /* in gates */
} ct_model;

static void ct_free(const stm__mem *mem, ct_model *m)
{
    stm__free(mem, m->head);
    stm__free(mem, m->nodes);
    stm__free(mem, m->gates);
}

static int ct_init(const stm__mem *mem, ct_model *m, uint32_t limit, size_t num_cells)
{
    uint32_t i;
    memset(m, 0, sizeof(*m));
    stm__rc_prob_init(m->attach, 2);
    stm__rc_prob_init(&m->is_new[0][0], CT_KINDS * 3);
    stm__rc_prob_init(&m->hit[0][0], CT_KINDS * 3);
    stm__rc_prob_init(&m->idx[0][0], 2 * (CT_NCAND - 1));
    stm__rc_prob_init(&m->flip, 1);
    stm__rc_prob_init(m->rot_nz, 2);
    stm__rc_prob_init(m->rot_two, 2);
    stm__int_model_init(&m->expl);
    m->limit = limit;
    if (num_cells > (SIZE_MAX - 16) / 6)
        return 0;
    m->node_cap = 6 * num_cells + 8;
    m->qcap = 3 * num_cells + 3;
    m->head = (uint32_t *)stm__alloc_array(mem, (size_t)limit + 1, sizeof(uint32_t));
    m->nodes = (ct_node *)stm__alloc_array(mem, m->node_cap, sizeof(ct_node));
    m->gates = (uint32_t *)stm__alloc_array(mem, m->qcap, 2 * sizeof(uint32_t));
    if (!m->head || !m->nodes || !m->gates)
        return 0;
    for (i = 0; i <= limit; i++)
        m->head[i] = CT_NONE;
    return 1;
}

/* The node of b in a's list (within its first CT_SCAN nodes), or CT_NONE. */
static uint32_t ct_find(const ct_model *m, uint32_t a, uint32_t b, uint32_t *prev_out)
{
    uint32_t cur = m->head[a], prev = CT_NONE;
    int steps = 0;
    while (cur != CT_NONE && steps < CT_SCAN) {
        if (m->nodes[cur].id == b) {
            if (prev_out)
                *prev_out = prev;
            return cur;
        }
        prev = cur;
        cur = m->nodes[cur].next;
        steps++;
    }
    return CT_NONE;
}

static uint32_t ct_count(const ct_model *m, uint32_t a, uint32_t b)
{
    uint32_t n = ct_find(m, a, b, NULL);
    return n == CT_NONE ? 0 : m->nodes[n].count;
}

/* One more triangle on edge (a, b), in a's list: b moves to the front.  fresh: b is
 * known not to be in a's list (ct_add_triangle), so no walk is needed to say so. */
static void ct_link(ct_model *m, uint32_t a, uint32_t b, int fresh)
{
    uint32_t prev = CT_NONE, n = fresh ? CT_NONE : ct_find(m, a, b, &prev);
    if (n != CT_NONE) {
        if (m->nodes[n].count < 255)
            m->nodes[n].count++;
        if (prev != CT_NONE) {
            m->nodes[prev].next = m->nodes[n].next;
            m->nodes[n].next = m->head[a];
            m->head[a] = n;
        }
        return;
    }
    if (m->num_nodes >= m->node_cap)
        return; /* cannot happen: 6 nodes per triangle at most (so links stay paired) */
    m->nodes[m->num_nodes].id = b;
    m->nodes[m->num_nodes].count = 1;
    m->nodes[m->num_nodes].next = m->head[a];
    m->head[a] = (uint32_t)m->num_nodes++;
}

static void ct_push_gate(ct_model *m, uint32_t a, uint32_t b)
{
    if (a == b || m->qtail >= m->qcap)
        return;
    m->gates[2 * m->qtail] = a;
    m->gates[2 * m->qtail + 1] = b;
    m->qtail++;
}

/* Adds a coded triangle's edges (p0 p1, p1 p2, p2 p0; repeated ids skipped).  Links are
 * made in pairs and lists only grow, so an end whose list is empty (a vertex just met:
 * most triangles bring one) is in no list, and the other end is not in its: both links
 * insert without a walk (a failed walk was the whole list, up to CT_SCAN dependent
 * loads). */
static void ct_add_triangle(ct_model *m, const uint32_t *p)
{
    int i;
    for (i = 0; i < 3; i++) {
        uint32_t x = p[i], y = p[i == 2 ? 0 : i + 1];
        if (x != y) {
            const int fresh = m->head[x] == CT_NONE || m->head[y] == CT_NONE;
            ct_link(m, x, y, fresh);
            ct_link(m, y, x, fresh);
        }
    }
}

/* The candidates given anchors a1 and a2 (CT_NONE when absent), neither of which is a
 * candidate: the neighbours of a1 on open edges (one triangle), of a2 on open edges,
 * then the other neighbours of a1, of a2; CT_NCAND at most.  Returns their count. */
static uint32_t ct_candidates(const ct_model *m, uint32_t a1, uint32_t a2, uint32_t *cand)
{
    uint32_t count = 0;
    int pass;
    for (pass = 0; pass < 4 && count < CT_NCAND; pass++) {
        uint32_t anchor = (pass & 1) ? a2 : a1, cur;
        int open = pass < 2, steps = 0;
        if (anchor == CT_NONE)
            continue;
        cur = m->head[anchor];
        while (cur != CT_NONE && steps < CT_SCAN && count < CT_NCAND) {
            const ct_node *nd = &m->nodes[cur];
            if ((nd->count == 1) == open && nd->id != a1 && nd->id != a2) {
                uint32_t k;
                for (k = 0; k < count && cand[k] != nd->id; k++) {
                }
                if (k == count)
                    cand[count++] = nd->id;
            }
            cur = nd->next;
            steps++;
        }
    }
    return count;
}

static unsigned ct_cls(uint32_t n)
{
    return n < 2 ? n : 2;
}

/* ---- Encoder ------------------------------------------------------------------ */

static void ct_enc_vertex(stm__rc_enc *e, ct_model *m, unsigned kind, uint32_t a1,
                          uint32_t a2, uint32_t id)
{
    uint32_t cand[CT_NCAND], n = ct_candidates(m, a1, a2, cand), k;
    unsigned cls = ct_cls(n);
    stm__rc_enc_bit(e, &m->is_new[kind][cls], id != m->next_new);
    if (id == m->next_new) {
        m->next_new++;
        return;
    }
    if (n > 0) {
        for (k = 0; k < n && cand[k] != id; k++) {
        }
        stm__rc_enc_bit(e, &m->hit[kind][cls], k >= n);
        if (k < n) {
            uint32_t i;
            for (i = 0; i + 1 < n; i++) {
                stm__rc_enc_bit(e, &m->idx[kind == 3][i], k > i);
                if (k == i)
                    break;
            }
            return;
        }
    }
    stm__rc_enc_int(e, &m->expl, kind == 3 ? 0u : 1u,
                    (int32_t)((int64_t)id - (int64_t)m->next_new));
    if (id >= m->next_new)
        m->next_new = id + 1;
}

int stm__conn_trav_applicable(const stm__cells *cells)
{
    size_t nc = cells->num_cells, c;
    uint64_t limit = cells->num_vertices;
    if (cells->num_vertices == 0 || nc >= (1u << 30))
        return 0;
    if (limit > 3 * (uint64_t)nc)
        limit = 3 * (uint64_t)nc;
    for (c = 0; c < nc; c++) {
        const uint32_t *p = cells->points + 3 * c;
        if (cells->types[c] != STM_CELL_TRIANGLE || cells->offsets[c + 1] != 3 * (c + 1) ||
            p[0] >= limit || p[1] >= limit || p[2] >= limit)
            return 0;
    }
    return 1;
}

static uint32_t ct_limit(uint32_t num_vertices, size_t num_cells)
{
    uint64_t limit = 3 * (uint64_t)num_cells;
    return limit < num_vertices ? (uint32_t)limit : num_vertices;
}

stm_status stm__conn_trav_encode(const stm__mem *mem, const stm__cells *cells, stm__buf *out,
                                 char *detail)
{
    size_t nc = cells->num_cells, c = 0;
    ct_model m;
    stm__rc_enc e;
    stm_status st;
    if (!stm__conn_trav_applicable(cells))
        return STM_ERROR_NUMERIC;
    if (!ct_init(mem, &m, ct_limit(cells->num_vertices, nc), nc)) {
        ct_free(mem, &m);
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (connectivity)");
    }
    stm__rc_enc_init(&e, out);
    while (c < nc) {
        const uint32_t *p = cells->points + 3 * c;
        uint32_t a, b, base[3] = {0, 0, 0};
        int flip, rot = 0, found = 0;
        if (m.qhead == m.qtail) { /* a seed */
            ct_enc_vertex(&e, &m, 0, CT_NONE, CT_NONE, p[0]);
            ct_enc_vertex(&e, &m, 1, p[0], CT_NONE, p[1]);
            ct_enc_vertex(&e, &m, 2, p[1], p[0], p[2]);
            ct_add_triangle(&m, p);
            ct_push_gate(&m, p[0], p[1]);
            ct_push_gate(&m, p[1], p[2]);
            ct_push_gate(&m, p[2], p[0]);
            c++;
            continue;
        }
        a = m.gates[2 * m.qhead];
        b = m.gates[2 * m.qhead + 1];
        m.qhead++;
        if (ct_count(&m, a, b) >= 2)
            continue;
        /* stored[i] = base[(i + rot) % 3], base = (b, a, w) or, flipped, (a, b, w). */
        for (flip = 0; flip < 2 && !found; flip++)
            for (rot = 0; rot < 3; rot++) {
                base[0] = p[(3 - rot) % 3];
                base[1] = p[(4 - rot) % 3];
                base[2] = p[(5 - rot) % 3];
                if (base[0] == (flip ? a : b) && base[1] == (flip ? b : a)) {
                    found = 1;
                    break;
                }
            }
        flip--; /* the loop's increment ran once more */
        stm__rc_enc_bit(&e, &m.attach[m.qhead < m.qtail], !found);
        if (!found)
            continue;
        ct_enc_vertex(&e, &m, 3, b, a, base[2]);
        stm__rc_enc_bit(&e, &m.flip, flip);
        stm__rc_enc_bit(&e, &m.rot_nz[flip], rot != 0);
        if (rot != 0)
            stm__rc_enc_bit(&e, &m.rot_two[flip], rot == 2);
        ct_add_triangle(&m, p);
        ct_push_gate(&m, base[1], base[2]);
        ct_push_gate(&m, base[2], base[0]);
        c++;
    }
    st = stm__rc_enc_finish(&e);
    ct_free(mem, &m);
    if (st != STM_OK)
        return stm__fail(detail, st, "out of memory (connectivity)");
    return STM_OK;
}

/* ---- Decoder ------------------------------------------------------------------ */

/* The candidates of ct_candidates, generated on demand (the decoder needs only as many
 * as its bits ask for: two for the context, then one past the index being read): the
 * same passes over the same lists in the same order, so any prefix is ct_candidates'. */
typedef struct ct_gen {
    uint32_t a1, a2, cur, count;
    int pass, steps;
    uint32_t cand[CT_NCAND];
} ct_gen;

static void ct_gen_pass(const ct_model *m, ct_gen *g)
{
    uint32_t anchor = (g->pass & 1) ? g->a2 : g->a1;
    g->cur = anchor == CT_NONE ? CT_NONE : m->head[anchor];
    g->steps = 0;
}

static void ct_gen_init(const ct_model *m, ct_gen *g, uint32_t a1, uint32_t a2)
{
    g->a1 = a1;
    g->a2 = a2;
    g->count = 0;
    g->pass = 0;
    ct_gen_pass(m, g);
}

/* Generates until there are `want` (<= CT_NCAND) candidates or no more. */
static void ct_gen_until(const ct_model *m, ct_gen *g, uint32_t want)
{
    while (g->count < want) {
        const ct_node *nd;
        if (g->cur == CT_NONE || g->steps >= CT_SCAN) {
            if (++g->pass >= 4)
                return;
            ct_gen_pass(m, g);
            continue;
        }
        nd = &m->nodes[g->cur];
        if ((nd->count == 1) == (g->pass < 2) && nd->id != g->a1 && nd->id != g->a2) {
            uint32_t k;
            for (k = 0; k < g->count && g->cand[k] != nd->id; k++) {
            }
            if (k == g->count)
                g->cand[g->count++] = nd->id;
        }
        g->cur = nd->next;
        g->steps++;
    }
}

/* Decodes a vertex into *id; 0 when the stream is invalid.  The candidates are generated
 * only as far as the bits need them (ct_gen): the same bits as with the whole list. */
static int ct_dec_vertex(stm__rc_dec *d, ct_model *m, unsigned kind, uint32_t a1,
                         uint32_t a2, uint32_t *id)
{
    ct_gen g;
    uint32_t k;
    unsigned cls;
    int64_t v;
    ct_gen_init(m, &g, a1, a2);
    ct_gen_until(m, &g, 2);
    cls = ct_cls(g.count);
    if (!stm__rc_dec_bit_fast(d, &m->is_new[kind][cls])) {
        if (m->next_new >= m->limit)
            return 0;
        *id = m->next_new++;
        return 1;
    }
    if (g.count > 0 && !stm__rc_dec_bit_fast(d, &m->hit[kind][cls])) {
        /* k < n - 1 of the whole list: one candidate past k is needed */
        for (k = 0;; k++) {
            ct_gen_until(m, &g, k + 2 < CT_NCAND ? k + 2 : CT_NCAND);
            if (k + 1 >= g.count || !stm__rc_dec_bit_fast(d, &m->idx[kind == 3][k]))
                break;
        }
        *id = g.cand[k];
        return 1;
    }
    v = (int64_t)m->next_new + stm__rc_dec_int_fast(d, &m->expl, kind == 3 ? 0u : 1u);
    if (v < 0 || v >= (int64_t)m->limit)
        return 0;
    *id = (uint32_t)v;
    if (*id >= m->next_new)
        m->next_new = *id + 1;
    return 1;
}

/* Everything it calls is inlined (flatten), so that the range decoder's state, a local,
 * stays in registers: through calls it lived in memory, and each bit stored and
 * reloaded it. */
#if defined(__GNUC__) || defined(__clang__)
__attribute__((flatten))
#endif
stm_status stm__conn_trav_decode(const stm__mem *mem, const uint8_t *data, size_t size,
                                 uint32_t num_vertices, size_t num_cells, size_t total_points,
                                 stm__cells *out, char *detail)
{
    ct_model m;
    stm__rc_dec d;
    size_t c = 0;
    memset(out, 0, sizeof(*out));
    if (num_vertices == 0)
        return stm__fail(detail, STM_ERROR_CORRUPT, "the mesh has no vertices");
    if (num_cells >= (1u << 30) || total_points != 3 * num_cells)
        return stm__fail(detail, STM_ERROR_CORRUPT,
                         "encoding 3 holds triangles only (%zu cells, %zu points)", num_cells,
                         total_points);
    out->num_vertices = num_vertices;
    out->num_cells = num_cells;
    out->types = (uint8_t *)stm__alloc_array(mem, num_cells + 1, 1);
    out->offsets = (uint32_t *)stm__alloc_array(mem, num_cells + 1, sizeof(uint32_t));
    out->points = (uint32_t *)stm__alloc_array(mem, total_points + 1, sizeof(uint32_t));
    if (!out->types || !out->offsets || !out->points ||
        !ct_init(mem, &m, ct_limit(num_vertices, num_cells), num_cells)) {
        if (out->types && out->offsets && out->points)
            ct_free(mem, &m);
        stm__cells_free(mem, out);
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (connectivity)");
    }
    stm__rc_dec_init(&d, data, size);
    out->offsets[0] = 0;
    while (c < num_cells) {
        uint32_t *p = out->points + 3 * c, a, b, w, base[3];
        int flip, rot = 0, i;
        if (m.qhead == m.qtail) {
            if (!ct_dec_vertex(&d, &m, 0, CT_NONE, CT_NONE, &p[0]) ||
                !ct_dec_vertex(&d, &m, 1, p[0], CT_NONE, &p[1]) ||
                !ct_dec_vertex(&d, &m, 2, p[1], p[0], &p[2]))
                goto corrupt;
            ct_add_triangle(&m, p);
            ct_push_gate(&m, p[0], p[1]);
            ct_push_gate(&m, p[1], p[2]);
            ct_push_gate(&m, p[2], p[0]);
        } else {
            a = m.gates[2 * m.qhead];
            b = m.gates[2 * m.qhead + 1];
            m.qhead++;
            if (ct_count(&m, a, b) >= 2)
                continue;
            if (stm__rc_dec_bit_fast(&d, &m.attach[m.qhead < m.qtail])) {
                if (stm__rc_dec_overrun_fast(&d))
                    goto corrupt;
                continue;
            }
            if (!ct_dec_vertex(&d, &m, 3, b, a, &w))
                goto corrupt;
            flip = stm__rc_dec_bit_fast(&d, &m.flip);
            if (stm__rc_dec_bit_fast(&d, &m.rot_nz[flip]))
                rot = 1 + stm__rc_dec_bit_fast(&d, &m.rot_two[flip]);
            base[0] = flip ? a : b;
            base[1] = flip ? b : a;
            base[2] = w;
            for (i = 0; i < 3; i++)
                p[i] = base[(i + rot) % 3];
            ct_add_triangle(&m, p);
            ct_push_gate(&m, base[1], base[2]);
            ct_push_gate(&m, base[2], base[0]);
        }
        out->types[c] = STM_CELL_TRIANGLE;
        out->offsets[c + 1] = (uint32_t)(3 * (c + 1));
        c++;
        if (stm__rc_dec_overrun_fast(&d))
            goto corrupt;
    }
    if (stm__rc_dec_overrun_fast(&d))
        goto corrupt;
    ct_free(mem, &m);
    return STM_OK;
corrupt:
    ct_free(mem, &m);
    stm__cells_free(mem, out);
    return stm__fail(detail, STM_ERROR_CORRUPT, "the connectivity stream is corrupt");
}

/* ---- The traversal order ---------------------------------------------------------- */

/* Vertex -> incident cells (CSR, a cell listed once per point). */
typedef struct ct_incidence {
    size_t *start;
    uint32_t *cells;
} ct_incidence;

static int ct_incidence_build(const stm__mem *mem, const stm__cells *in, ct_incidence *inc)
{
    size_t nv = in->num_vertices, nc = in->num_cells, total = nc ? in->offsets[nc] : 0, c, k;
    inc->start = (size_t *)stm__calloc_array(mem, nv + 1, sizeof(size_t));
    inc->cells = (uint32_t *)stm__alloc_array(mem, total + 1, sizeof(uint32_t));
    if (!inc->start || !inc->cells)
        return 0;
    for (k = 0; k < total; k++)
        inc->start[in->points[k] + 1]++;
    for (k = 0; k < nv; k++)
        inc->start[k + 1] += inc->start[k];
    for (c = 0; c < nc; c++)
        for (k = in->offsets[c]; k < in->offsets[c + 1]; k++)
            inc->cells[inc->start[in->points[k]]++] = (uint32_t)c;
    for (k = nv; k > 0; k--)
        inc->start[k] = inc->start[k - 1];
    inc->start[0] = 0;
    return 1;
}

static int ct_has(const uint32_t *t, uint32_t v)
{
    return t[0] == v || t[1] == v || t[2] == v;
}

stm_status stm__conn_trav_order(const stm__mem *mem, const stm__cells *in, stm__cells *out,
                                uint32_t **vorder_out, uint32_t **corder_out, char *detail)
{
    size_t nv = in->num_vertices, nc = in->num_cells, total = nc ? in->offsets[nc] : 0;
    size_t c, k, placed = 0, seed = 0, next_id = 0;
    uint32_t *vorder, *corder, *vnew, *gates = NULL, *rot_points = NULL;
    uint8_t *done;
    ct_incidence inc = {NULL, NULL};
    int triangles = 1;
    stm_status st = STM_OK;
    memset(out, 0, sizeof(*out));
    *vorder_out = *corder_out = NULL;
    for (c = 0; c < nc && triangles; c++)
        triangles = in->types[c] == STM_CELL_TRIANGLE;
    vorder = (uint32_t *)stm__alloc_array(mem, nv + 1, sizeof(uint32_t));
    corder = (uint32_t *)stm__alloc_array(mem, nc + 1, sizeof(uint32_t));
    vnew = (uint32_t *)stm__alloc_array(mem, nv + 1, sizeof(uint32_t));
    done = (uint8_t *)stm__calloc_array(mem, nc + 1, 1);
    if (triangles) {
        gates = (uint32_t *)stm__alloc_array(mem, 3 * nc + 3, 2 * sizeof(uint32_t));
        rot_points = (uint32_t *)stm__alloc_array(mem, total + 1, sizeof(uint32_t));
    }
    out->types = (uint8_t *)stm__alloc_array(mem, nc + 1, 1);
    out->offsets = (uint32_t *)stm__alloc_array(mem, nc + 1, sizeof(uint32_t));
    out->points = (uint32_t *)stm__alloc_array(mem, total + 1, sizeof(uint32_t));
    if (!vorder || !corder || !vnew || !done || (triangles && (!gates || !rot_points)) ||
        !out->types || !out->offsets || !out->points || !ct_incidence_build(mem, in, &inc)) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (reordering)");
        goto done;
    }
    for (k = 0; k < nv; k++)
        vnew[k] = CT_NONE;
    if (triangles) {
        /* The gate walk of the coder: FIFO of gates; a gate whose edge has two placed
         * triangles is dropped; else the first unplaced triangle with both ends (in the
         * shorter incidence list), rotated to (b, a, w), or (a, b, w) when its
         * orientation is the other. */
        size_t qh = 0, qt = 0;
        while (placed < nc) {
            const uint32_t *t;
            uint32_t *o = rot_points + 3 * placed, a, b;
            size_t lo, hi, i, found = (size_t)-1;
            unsigned on_edge = 0;
            if (qh == qt) {
                while (done[seed])
                    seed++;
                t = in->points + 3 * seed;
                done[seed] = 1;
                corder[placed] = (uint32_t)seed;
                o[0] = t[0];
                o[1] = t[1];
                o[2] = t[2];
                for (i = 0; i < 3; i++) {
                    uint32_t x = o[i], y = o[i == 2 ? 0 : i + 1];
                    if (x != y) {
                        gates[2 * qt] = x;
                        gates[2 * qt + 1] = y;
                        qt++;
                    }
                }
                placed++;
                continue;
            }
            a = gates[2 * qh];
            b = gates[2 * qh + 1];
            qh++;
            if (inc.start[a + 1] - inc.start[a] <= inc.start[b + 1] - inc.start[b]) {
                lo = inc.start[a];
                hi = inc.start[a + 1];
            } else {
                lo = inc.start[b];
                hi = inc.start[b + 1];
            }
            /* Bounded, so that an edge of many triangles between two vertices of many
             * triangles costs no quadratic time: what is not seen here is reached
             * through another gate or as a seed (the coder takes any order). */
            if (hi - lo > CT_ORDER_SCAN)
                hi = lo + CT_ORDER_SCAN;
            for (i = lo; i < hi; i++) {
                uint32_t tc = inc.cells[i];
                t = in->points + 3 * (size_t)tc;
                if (!ct_has(t, a) || !ct_has(t, b))
                    continue;
                if (i > lo && inc.cells[i - 1] == tc)
                    continue; /* listed twice (a repeated id) */
                if (done[tc])
                    on_edge++;
                else if (found == (size_t)-1)
                    found = tc;
            }
            if (on_edge >= 2 || found == (size_t)-1)
                continue;
            t = in->points + 3 * found;
            done[found] = 1;
            corder[placed] = (uint32_t)found;
            for (i = 0; i < 3; i++)
                if (t[i] == b && t[(i + 1) % 3] == a)
                    break;
            if (i < 3) {
                o[0] = b;
                o[1] = a;
            } else {
                for (i = 0; i < 3 && !(t[i] == a && t[(i + 1) % 3] == b); i++) {
                }
                o[0] = a;
                o[1] = b;
            }
            o[2] = t[(i + 2) % 3];
            if (o[1] != o[2]) {
                gates[2 * qt] = o[1];
                gates[2 * qt + 1] = o[2];
                qt++;
            }
            if (o[2] != o[0]) {
                gates[2 * qt] = o[2];
                gates[2 * qt + 1] = o[0];
                qt++;
            }
            placed++;
        }
        for (k = 0; k < total; k++)
            if (vnew[rot_points[k]] == CT_NONE) {
                vnew[rot_points[k]] = (uint32_t)next_id;
                vorder[next_id++] = rot_points[k];
            }
        for (c = 0; c < nc; c++) {
            out->types[c] = STM_CELL_TRIANGLE;
            out->offsets[c] = (uint32_t)(3 * c);
        }
        out->offsets[nc] = (uint32_t)total;
        for (k = 0; k < total; k++)
            out->points[k] = vnew[rot_points[k]];
    } else {
        /* Breadth first over the vertices in their new order: each vertex brings its
         * unplaced cells (in input order), which number their new points. */
        size_t ptr = 0, off = 0, scan = 0;
        int scanning = 0; /* scan is a position in the list of vorder[ptr] */
        while (placed < nc) {
            size_t cell;
            if (ptr == next_id) {
                while (done[seed])
                    seed++;
                cell = seed;
            } else {
                uint32_t v = vorder[ptr];
                if (!scanning) {
                    scan = inc.start[v];
                    scanning = 1;
                }
                while (scan < inc.start[v + 1] && done[inc.cells[scan]])
                    scan++;
                if (scan == inc.start[v + 1]) {
                    ptr++;
                    scanning = 0;
                    continue;
                }
                cell = inc.cells[scan];
            }
            done[cell] = 1;
            corder[placed] = (uint32_t)cell;
            out->types[placed] = in->types[cell];
            out->offsets[placed] = (uint32_t)off;
            for (k = in->offsets[cell]; k < in->offsets[cell + 1]; k++) {
                uint32_t v = in->points[k];
                if (vnew[v] == CT_NONE) {
                    vnew[v] = (uint32_t)next_id;
                    vorder[next_id++] = v;
                }
                out->points[off++] = vnew[v];
            }
            placed++;
        }
        out->offsets[nc] = (uint32_t)off;
    }
    for (k = 0; k < nv; k++)
        if (vnew[k] == CT_NONE) {
            vnew[k] = (uint32_t)next_id;
            vorder[next_id++] = (uint32_t)k;
        }
    out->num_vertices = in->num_vertices;
    out->num_cells = nc;
done:
    stm__free(mem, vnew);
    stm__free(mem, done);
    stm__free(mem, gates);
    stm__free(mem, rot_points);
    stm__free(mem, inc.start);
    stm__free(mem, inc.cells);
    if (st != STM_OK) {
        stm__free(mem, vorder);
        stm__free(mem, corder);
        stm__cells_free(mem, out);
        return st;
    }
    *vorder_out = vorder;
    *corder_out = corder;
    return STM_OK;
}
