/*
 * conn_codec.c - the connectivity coder of conn_codec.h.
 *
 * Encoder and decoder share one model (cc_model) and make the same decisions from the
 * same already coded data; only the choice between equivalent fallbacks is the
 * encoder's, and it is transmitted.  Per cell: the type (a "same as the previous cell"
 * flag, else its byte through a 256-leaf binary tree), for polygons and poly-lines the
 * size (a "same as the previous one of this type" flag, else the signed difference),
 * then each point id through the first of these predictors that holds it:
 *
 *   1. the neighbours of the previous point of the cell in the edges of the cells
 *      already coded, most recently used edge first, then those of the cell's first
 *      point, points already in the cell skipped (at most CC_NCAND of them;
 *      truncated unary index);
 *   2. a move-to-front cache of the last CC_CACHE distinct ids coded (5-bit index);
 *   3. the successor of the most recently introduced id ("the next new vertex");
 *   4. a base chosen by the encoder among the successors of CC_RECENT recently
 *      introduced ids and the cache entries (6-bit index), and the wrapped signed
 *      difference to it (stm__int_model).
 *
 * Contexts are separated by the position of the point in its cell (0, 1, 2, 3+).
 * Adjacency lists are singly linked lists in one pool of nodes; a vertex's list is
 * looked up through an open-addressing hash table from id to a dense local index (in
 * the decoder, an array over the ids when that is no larger), so memory depends on the
 * number of points only.  docs/connectivity.md is the normative
 * description of the stream; keep the two in step.
 */
#include "coding/conn_codec.h"

#include "coding/range_coder.h"

#include <math.h>

#define CC_NCAND 16     /* neighbour candidates considered per point */
#define CC_CACHE_BITS 5
#define CC_CACHE (1u << CC_CACHE_BITS)
#define CC_RECENT_BITS 3
#define CC_RECENT (1u << CC_RECENT_BITS)
#define CC_BASES (CC_RECENT + CC_CACHE) /* fallback bases: recent successors, cache */
#define CC_BASE_BITS 6
#define CC_POS 4        /* point position contexts: 0, 1, 2, 3+ */
#define CC_NBLEN 4      /* candidate count contexts: 1, 2, 3, 4+ */
#define CC_SCAN 32      /* list nodes searched for an existing edge before adding one */
#define CC_EXCL 16      /* points of the cell (the latest ones) skipped as candidates */
#define CC_STREAM 64    /* |difference| below which an id continues its recent stream */
#define CC_NONE 0xFFFFFFFFu
#define CC_MAX_CELL_POINTS 0x7FFFFFFFu

typedef struct cc_node {
    uint32_t id;   /* the neighbour */
    uint32_t next; /* next node of the list, CC_NONE at the end */
} cc_node;

typedef struct cc_model {
    /* Contexts. */
    stm__rc_prob type_same;
    stm__rc_prob type_tree[256];
    stm__rc_prob size_same[2]; /* polygon, poly-line */
    stm__int_model size_diff;
    stm__rc_prob nb_hit[CC_POS][CC_NBLEN];
    stm__rc_prob nb_idx[CC_POS][CC_NCAND - 1];
    stm__rc_prob cache_hit[CC_POS];
    stm__rc_prob cache_tree[2][CC_CACHE];
    stm__rc_prob new_hit[CC_POS];
    stm__rc_prob base_tree[1u << CC_BASE_BITS];
    stm__int_model id_diff;
    /* State. */
    uint32_t num_vertices;
    uint8_t prev_type;
    uint32_t prev_size[2];
    uint32_t cache[CC_CACHE];
    uint32_t cache_count;
    uint32_t recent[CC_RECENT];
    /* id -> local index: keys hold id + 1 (0: empty slot).  When the table would take
     * at least as much memory as a plain array over the ids, the decoder uses that
     * array (direct, CC_NONE for ids not seen yet) instead: the same indices, without
     * hashing and with the locality of the ids. */
    uint32_t *keys, *vals, *direct;
    size_t mask;
    int shift; /* 64 - log2(slots): the hash takes the top bits of a product */
    uint32_t num_local;
    uint32_t *head;  /* per local index: first node of its list */
    cc_node *nodes;
    size_t num_nodes, node_cap;
    uint32_t *locals; /* per point of the cells: its local index */
    float *cost;      /* encoder only: cost[p] = -log2(p / 4096), p = 1..4095 */
} cc_model;

/* Local edges of the 3D cells, in VTK point order (as in mesh.c). */
static const uint8_t cc_tetra_edges[6][2] = {{0, 1}, {1, 2}, {2, 0}, {0, 3}, {1, 3}, {2, 3}};
static const uint8_t cc_hex_edges[12][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6},
                                            {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
static const uint8_t cc_wedge_edges[9][2] = {{0, 1}, {1, 2}, {2, 0}, {3, 4}, {4, 5},
                                             {5, 3}, {0, 3}, {1, 4}, {2, 5}};
static const uint8_t cc_pyramid_edges[8][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0},
                                               {0, 4}, {1, 4}, {2, 4}, {3, 4}};

static void cc_free(const stm__mem *mem, cc_model *m)
{
    stm__free(mem, m->keys);
    stm__free(mem, m->vals);
    stm__free(mem, m->direct);
    stm__free(mem, m->head);
    stm__free(mem, m->nodes);
    stm__free(mem, m->locals);
    stm__free(mem, m->cost);
}

/* direct_ok: every id passed to cc_local will be below num_vertices (the decoder's
 * ids are, by construction; the encoder's are its caller's). */
static int cc_init(const stm__mem *mem, cc_model *m, uint32_t num_vertices,
                   size_t total_points, int direct_ok)
{
    size_t distinct = total_points < num_vertices ? total_points : num_vertices;
    size_t slots = 16, i;
    int bits = 4;
    memset(m, 0, sizeof(*m));
    m->type_same = (stm__rc_prob)STM__RC_PROB_INIT;
    stm__rc_prob_init(m->type_tree, 256);
    stm__rc_prob_init(m->size_same, 2);
    stm__int_model_init(&m->size_diff);
    stm__rc_prob_init(&m->nb_hit[0][0], CC_POS * CC_NBLEN);
    stm__rc_prob_init(&m->nb_idx[0][0], CC_POS * (CC_NCAND - 1));
    stm__rc_prob_init(m->cache_hit, CC_POS);
    stm__rc_prob_init(&m->cache_tree[0][0], 2 * CC_CACHE);
    stm__rc_prob_init(m->new_hit, CC_POS);
    stm__rc_prob_init(m->base_tree, 1u << CC_BASE_BITS);
    stm__int_model_init(&m->id_diff);
    m->num_vertices = num_vertices;
    m->prev_type = STM_CELL_TRIANGLE;
    m->prev_size[0] = 4;
    m->prev_size[1] = 2;
    for (i = 0; i < CC_RECENT; i++)
        m->recent[i] = num_vertices - 1; /* successor: id 0 */
    while (slots < 2 * distinct + 2) {
        if (slots > SIZE_MAX / 4)
            return 0;
        slots *= 2;
        bits++;
    }
    m->mask = slots - 1;
    m->shift = 64 - bits;
    if (direct_ok && num_vertices <= 2 * slots) {
        m->direct = (uint32_t *)stm__alloc_array(mem, num_vertices, sizeof(uint32_t));
        if (m->direct)
            memset(m->direct, 0xFF, (size_t)num_vertices * sizeof(uint32_t));
    } else {
        m->keys = (uint32_t *)stm__calloc_array(mem, slots, sizeof(uint32_t));
        m->vals = (uint32_t *)stm__alloc_array(mem, slots, sizeof(uint32_t));
    }
    m->head = (uint32_t *)stm__alloc_array(mem, distinct + 1, sizeof(uint32_t));
    /* A cell of n points has at most 2n edges (a hexahedron: 12 for 8), each added
     * to two lists. */
    if (total_points > (SIZE_MAX - 8) / 4)
        return 0;
    m->node_cap = 4 * total_points + 8;
    m->nodes = (cc_node *)stm__alloc_array(mem, m->node_cap, sizeof(cc_node));
    m->locals = (uint32_t *)stm__alloc_array(mem, total_points + 1, sizeof(uint32_t));
    return (m->direct || (m->keys && m->vals)) && m->head && m->nodes && m->locals;
}

/* The local index of id, added (with an empty list) when new. */
static uint32_t cc_local(cc_model *m, uint32_t id)
{
    size_t h;
    uint32_t key = id + 1u;
    if (m->direct) { /* id < num_vertices (cc_init) */
        if (m->direct[id] == CC_NONE) {
            m->direct[id] = m->num_local;
            m->head[m->num_local] = CC_NONE;
            return m->num_local++;
        }
        return m->direct[id];
    }
    h = (size_t)(((uint64_t)id * 0x9E3779B97F4A7C15ull) >> m->shift);
    for (;;) {
        uint32_t k = m->keys[h];
        if (k == key)
            return m->vals[h];
        if (k == 0) {
            m->keys[h] = key;
            m->vals[h] = m->num_local;
            m->head[m->num_local] = CC_NONE;
            return m->num_local++;
        }
        h = (h + 1) & m->mask;
    }
}

/* Puts `nbr` at the front of the list of local vertex `a`. */
static void cc_link(cc_model *m, uint32_t a, uint32_t nbr)
{
    uint32_t prev = CC_NONE, cur = m->head[a];
    int steps = 0;
    while (cur != CC_NONE && steps < CC_SCAN) {
        if (m->nodes[cur].id == nbr) {
            if (prev != CC_NONE) {
                m->nodes[prev].next = m->nodes[cur].next;
                m->nodes[cur].next = m->head[a];
                m->head[a] = cur;
            }
            return;
        }
        prev = cur;
        cur = m->nodes[cur].next;
        steps++;
    }
    if (m->num_nodes >= m->node_cap)
        return; /* cannot happen (see cc_init); both sides skip alike */
    m->nodes[m->num_nodes].id = nbr;
    m->nodes[m->num_nodes].next = m->head[a];
    m->head[a] = (uint32_t)m->num_nodes++;
}

static void cc_edge(cc_model *m, const uint32_t *ids, const uint32_t *loc, uint32_t i,
                    uint32_t j)
{
    if (ids[i] == ids[j])
        return;
    cc_link(m, loc[i], ids[j]);
    cc_link(m, loc[j], ids[i]);
}

/* Adds the edges of a coded cell (ids and their local indices) to the lists. */
static void cc_add_cell_edges(cc_model *m, uint8_t type, const uint32_t *ids,
                              const uint32_t *loc, uint32_t n)
{
    const uint8_t(*table)[2] = NULL;
    uint32_t i, count = 0;
    switch (type) {
    case STM_CELL_VERTEX: return;
    case STM_CELL_LINE:
    case STM_CELL_POLY_LINE:
        for (i = 0; i + 1 < n; i++)
            cc_edge(m, ids, loc, i, i + 1);
        return;
    case STM_CELL_TETRA: table = cc_tetra_edges; count = 6; break;
    case STM_CELL_HEXAHEDRON: table = cc_hex_edges; count = 12; break;
    case STM_CELL_WEDGE: table = cc_wedge_edges; count = 9; break;
    case STM_CELL_PYRAMID: table = cc_pyramid_edges; count = 8; break;
    default:
        if (type >= STM_CELL_QUADRATIC_EDGE) {
            /* The quadratic cells (format 1.5): mesh.c's tables, at most 2n edges. */
            size_t edges = 0;
            table = stm__cell_quadratic_edges(type, &edges);
            count = (uint32_t)edges;
            break;
        }
        /* triangle, quad, polygon: the closed boundary */
        for (i = 0; i < n; i++)
            cc_edge(m, ids, loc, i, i + 1 < n ? i + 1 : 0);
        return;
    }
    for (i = 0; i < count; i++)
        cc_edge(m, ids, loc, table[i][0], table[i][1]);
}

/* The candidates for point j (>= 1) of a cell whose points so far are ids[0..j-1]:
 * the neighbours of ids[j-1], then (j >= 2) those of ids[0] not listed yet, skipping
 * ids among the latest CC_EXCL points of the cell, CC_NCAND at most.  Returns their
 * count. */
static uint32_t cc_candidates(const cc_model *m, const uint32_t *ids, const uint32_t *loc,
                              uint32_t j, uint32_t *cand)
{
    uint32_t count = 0, lo = j > CC_EXCL ? j - CC_EXCL : 0, pass;
    for (pass = 0; pass < 2 && count < CC_NCAND; pass++) {
        uint32_t cur, first = count;
        if (pass == 1 && j < 2)
            break;
        cur = m->head[loc[pass == 0 ? j - 1 : 0]];
        while (cur != CC_NONE && count < CC_NCAND) {
            uint32_t id = m->nodes[cur].id, k;
            for (k = lo; k < j && ids[k] != id; k++) {
            }
            if (k == j) {
                for (k = 0; k < first && cand[k] != id; k++) {
                }
                if (k == first)
                    cand[count++] = id;
            }
            cur = m->nodes[cur].next;
        }
    }
    return count;
}

/* Moves id to the front of the cache (inserting it when absent). */
static void cc_cache_touch(cc_model *m, uint32_t id)
{
    uint32_t k;
    for (k = 0; k < m->cache_count && m->cache[k] != id; k++) {
    }
    if (k == m->cache_count) {
        if (m->cache_count < CC_CACHE)
            m->cache_count++;
        else
            k = CC_CACHE - 1;
    }
    memmove(m->cache + 1, m->cache, k * sizeof(m->cache[0]));
    m->cache[0] = id;
}

/* The successor (r + 1) mod num_vertices of recent[slot]. */
static uint32_t cc_successor(const cc_model *m, unsigned slot)
{
    uint32_t r = m->recent[slot];
    return r + 1u >= m->num_vertices ? 0u : r + 1u;
}

/* The base of fallback index b (b < CC_BASES; cache entries must exist). */
static uint32_t cc_base(const cc_model *m, unsigned b)
{
    return b < CC_RECENT ? cc_successor(m, b) : m->cache[b - CC_RECENT];
}

/* Records id as introduced through recent slot `slot` with difference d. */
static void cc_recent_update(cc_model *m, unsigned slot, int64_t d, uint32_t id)
{
    unsigned k = (slot < CC_RECENT && d > -CC_STREAM && d < CC_STREAM) ? slot
                                                                        : CC_RECENT - 1;
    for (; k > 0; k--)
        m->recent[k] = m->recent[k - 1];
    m->recent[0] = id;
}

/* id - base wrapped into [-h, V-1-h] with h = floor((V-1)/2); fits in an int32. */
static int32_t cc_wrap_diff(uint32_t id, uint32_t base, uint32_t nv)
{
    uint64_t r = ((uint64_t)id + nv - base) % nv;
    uint64_t h = ((uint64_t)nv - 1) / 2;
    return r < (uint64_t)nv - h ? (int32_t)r : (int32_t)((int64_t)r - (int64_t)nv);
}

static uint32_t cc_unwrap(int32_t d, uint32_t base, uint32_t nv)
{
    int64_t t = ((int64_t)base + d) % (int64_t)nv;
    return (uint32_t)(t < 0 ? t + nv : t);
}

static unsigned cc_pos(uint32_t j)
{
    return j < CC_POS - 1 ? j : CC_POS - 1;
}

static unsigned cc_size_kind(uint8_t type)
{
    return type == STM_CELL_POLYGON ? 0u : 1u;
}

/* ---- Encoder ------------------------------------------------------------------ */

static void cc_enc_tree(stm__rc_enc *e, stm__rc_prob *tree, uint32_t v, int bits)
{
    uint32_t node = 1;
    int i;
    for (i = bits - 1; i >= 0; i--) {
        int b = (int)((v >> i) & 1u);
        stm__rc_enc_bit(e, &tree[node], b);
        node = 2 * node + (uint32_t)b;
    }
}

static float cc_bit_cost(const cc_model *m, stm__rc_prob p, int bit)
{
    return m->cost[bit ? (1u << STM__RC_PROB_BITS) - p : p];
}

static float cc_tree_cost(const cc_model *m, const stm__rc_prob *tree, uint32_t v, int bits)
{
    uint32_t node = 1;
    float c = 0;
    int i;
    for (i = bits - 1; i >= 0; i--) {
        int b = (int)((v >> i) & 1u);
        c += cc_bit_cost(m, tree[node], b);
        node = 2 * node + (uint32_t)b;
    }
    return c;
}

/* stm__int_model_cost through the table (the binarization of range_coder.h). */
static float cc_int_cost(const cc_model *m, const stm__int_model *im, unsigned ctx,
                         int32_t v, float limit)
{
    uint32_t mag;
    int cls = 0, i, node = 1;
    float c;
    if (v == 0)
        return cc_bit_cost(m, im->zero[ctx], 0);
    mag = v < 0 ? (uint32_t)-(int64_t)v : (uint32_t)v;
    while (mag >> (cls + 1))
        cls++;
    c = cc_bit_cost(m, im->zero[ctx], 1) + cc_bit_cost(m, im->sign, v < 0) +
        (float)(cls > 2 ? cls - 2 : 0);
    if (c >= limit)
        return c;
    for (i = 0; i < STM__INT_CLASSES - 1; i++) {
        c += cc_bit_cost(m, im->cls[ctx][i], cls > i);
        if (cls == i)
            break;
    }
    for (i = cls - 1; i >= 0 && i >= cls - 2; i--) {
        int bit = (int)((mag >> i) & 1u);
        c += cc_bit_cost(m, im->mant[cls][node - 1], bit);
        node = 2 * node + bit;
    }
    return c;
}

static void cc_enc_point(stm__rc_enc *e, cc_model *m, const uint32_t *ids,
                         const uint32_t *loc, uint32_t j)
{
    uint32_t id = ids[j], cand[CC_NCAND], n, k;
    unsigned pos = cc_pos(j), best = 0, s;
    int32_t best_d = 0;
    if (j > 0 && (n = cc_candidates(m, ids, loc, j, cand)) > 0) {
        for (k = 0; k < n && cand[k] != id; k++) {
        }
        stm__rc_enc_bit(e, &m->nb_hit[pos][(n < CC_NBLEN ? n : CC_NBLEN) - 1], k >= n);
        if (k < n) {
            uint32_t i;
            for (i = 0; i + 1 < n; i++) {
                stm__rc_enc_bit(e, &m->nb_idx[pos][i], k > i);
                if (k == i)
                    break;
            }
            return;
        }
    }
    if (m->cache_count > 0) {
        for (k = 0; k < m->cache_count && m->cache[k] != id; k++) {
        }
        stm__rc_enc_bit(e, &m->cache_hit[pos], k >= m->cache_count);
        if (k < m->cache_count) {
            cc_enc_tree(e, m->cache_tree[j > 0], k, CC_CACHE_BITS);
            return;
        }
    }
    stm__rc_enc_bit(e, &m->new_hit[pos], id != cc_successor(m, 0));
    if (id == cc_successor(m, 0)) {
        m->recent[0] = id;
        return;
    }
    {
        unsigned ictx = pos > 2 ? 2 : pos, nb = CC_RECENT + m->cache_count;
        float best_cost = 0;
        for (s = 0; s < nb; s++) {
            int32_t d = cc_wrap_diff(id, cc_base(m, s), m->num_vertices);
            float c = cc_tree_cost(m, m->base_tree, s, CC_BASE_BITS);
            if (s == 0 || c < best_cost) {
                c += cc_int_cost(m, &m->id_diff, ictx, d, s == 0 ? 1e30f : best_cost - c);
                if (s == 0 || c < best_cost) {
                    best = s;
                    best_cost = c;
                    best_d = d;
                }
            }
        }
        cc_enc_tree(e, m->base_tree, best, CC_BASE_BITS);
        stm__rc_enc_int(e, &m->id_diff, ictx, best_d);
        cc_recent_update(m, best, best_d, id);
    }
}

stm_status stm__conn_encode(const stm__mem *mem, const stm__cells *cells, stm__buf *out,
                            char *detail)
{
    size_t nc = cells->num_cells, total = nc ? cells->offsets[nc] : 0, c;
    cc_model m;
    stm__rc_enc e;
    stm_status st;
    if (cells->num_vertices == 0)
        return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT, "the mesh has no vertices");
    if (!cc_init(mem, &m, cells->num_vertices, total, 0)) {
        cc_free(mem, &m);
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (connectivity)");
    }
    m.cost = (float *)stm__alloc_array(mem, (size_t)1 << STM__RC_PROB_BITS, sizeof(float));
    if (!m.cost) {
        cc_free(mem, &m);
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (connectivity)");
    }
    m.cost[0] = (float)STM__RC_PROB_BITS + 1; /* never used: probabilities are >= 1 */
    for (c = 1; c < ((size_t)1 << STM__RC_PROB_BITS); c++)
        m.cost[c] = (float)(STM__RC_PROB_BITS - log2((double)c));
    stm__rc_enc_init(&e, out);
    for (c = 0; c < nc; c++) {
        uint8_t type = cells->types[c];
        uint32_t off = cells->offsets[c], n = cells->offsets[c + 1] - off, j;
        const uint32_t *ids = cells->points + off;
        uint32_t *loc = m.locals + off;
        if (n > CC_MAX_CELL_POINTS) {
            cc_free(mem, &m);
            return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                             "cell %zu has too many points (%u)", c, (unsigned)n);
        }
        stm__rc_enc_bit(&e, &m.type_same, type != m.prev_type);
        if (type != m.prev_type)
            cc_enc_tree(&e, m.type_tree, type, 8);
        m.prev_type = type;
        if (stm__cell_point_count(type) < 0) {
            unsigned kind = cc_size_kind(type);
            stm__rc_enc_bit(&e, &m.size_same[kind], n != m.prev_size[kind]);
            if (n != m.prev_size[kind])
                stm__rc_enc_int(&e, &m.size_diff, kind,
                                (int32_t)((int64_t)n - (int64_t)m.prev_size[kind]));
            m.prev_size[kind] = n;
        }
        for (j = 0; j < n; j++) {
            cc_enc_point(&e, &m, ids, loc, j);
            loc[j] = cc_local(&m, ids[j]);
            cc_cache_touch(&m, ids[j]);
        }
        cc_add_cell_edges(&m, type, ids, loc, n);
    }
    st = stm__rc_enc_finish(&e);
    cc_free(mem, &m);
    if (st != STM_OK)
        return stm__fail(detail, st, "out of memory (connectivity)");
    return STM_OK;
}

/* ---- Decoder ------------------------------------------------------------------ */

static uint32_t cc_dec_tree(stm__rc_dec *d, stm__rc_prob *tree, int bits)
{
    uint32_t node = 1;
    int i;
    for (i = 0; i < bits; i++)
        node = 2 * node + (uint32_t)stm__rc_dec_bit_data(d, &tree[node]);
    return node - (1u << bits);
}

/* Decodes point j into ids[j]; 0 when the stream is invalid. */
static int cc_dec_point(stm__rc_dec *d, cc_model *m, uint32_t *ids, const uint32_t *loc,
                        uint32_t j)
{
    uint32_t cand[CC_NCAND], n, k;
    unsigned pos = cc_pos(j), s;
    int32_t diff;
    if (j > 0 && (n = cc_candidates(m, ids, loc, j, cand)) > 0) {
        if (!stm__rc_dec_bit_fast(d, &m->nb_hit[pos][(n < CC_NBLEN ? n : CC_NBLEN) - 1])) {
            for (k = 0; k + 1 < n && stm__rc_dec_bit_fast(d, &m->nb_idx[pos][k]); k++) {
            }
            ids[j] = cand[k];
            return 1;
        }
    }
    if (m->cache_count > 0 && !stm__rc_dec_bit_fast(d, &m->cache_hit[pos])) {
        k = cc_dec_tree(d, m->cache_tree[j > 0], CC_CACHE_BITS);
        if (k >= m->cache_count)
            return 0;
        ids[j] = m->cache[k];
        return 1;
    }
    if (!stm__rc_dec_bit_fast(d, &m->new_hit[pos])) {
        ids[j] = m->recent[0] = cc_successor(m, 0);
        return 1;
    }
    s = cc_dec_tree(d, m->base_tree, CC_BASE_BITS);
    if (s >= CC_RECENT + m->cache_count)
        return 0;
    diff = stm__rc_dec_int(d, &m->id_diff, pos > 2 ? 2 : pos);
    ids[j] = cc_unwrap(diff, cc_base(m, s), m->num_vertices);
    cc_recent_update(m, s, diff, ids[j]);
    return 1;
}

stm_status stm__conn_decode(const stm__mem *mem, const uint8_t *data, size_t size,
                            uint32_t num_vertices, size_t num_cells, size_t total_points,
                            stm__cells *out, char *detail)
{
    cc_model m;
    stm__rc_dec d;
    size_t c;
    uint32_t off = 0;
    memset(out, 0, sizeof(*out));
    if (num_vertices == 0)
        return stm__fail(detail, STM_ERROR_CORRUPT, "the mesh has no vertices");
    if (num_cells >= UINT32_MAX || total_points >= UINT32_MAX ||
        (num_cells == 0 && total_points != 0))
        return stm__fail(detail, STM_ERROR_CORRUPT, "absurd cell counts (%zu cells, %zu points)",
                         num_cells, total_points);
    out->num_vertices = num_vertices;
    out->num_cells = num_cells;
    out->types = (uint8_t *)stm__alloc_array(mem, num_cells + 1, 1);
    out->offsets = (uint32_t *)stm__alloc_array(mem, num_cells + 1, sizeof(uint32_t));
    out->points = (uint32_t *)stm__alloc_array(mem, total_points + 1, sizeof(uint32_t));
    if (!out->types || !out->offsets || !out->points || !cc_init(mem, &m, num_vertices,
                                                                  total_points, 1)) {
        if (out->types && out->offsets && out->points)
            cc_free(mem, &m);
        stm__cells_free(mem, out);
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (connectivity)");
    }
    stm__rc_dec_init(&d, data, size);
    out->offsets[0] = 0;
    for (c = 0; c < num_cells; c++) {
        uint8_t type = m.prev_type;
        int want;
        uint32_t n, j, *ids = out->points + off, *loc = m.locals + off;
        if (stm__rc_dec_bit_fast(&d, &m.type_same))
            type = (uint8_t)cc_dec_tree(&d, m.type_tree, 8);
        m.prev_type = type;
        want = stm__cell_point_count(type);
        if (want == 0)
            goto corrupt;
        if (want < 0) {
            unsigned kind = cc_size_kind(type);
            int64_t sz = m.prev_size[kind];
            if (stm__rc_dec_bit_fast(&d, &m.size_same[kind]))
                sz += stm__rc_dec_int(&d, &m.size_diff, kind);
            if (sz < -want || sz > (int64_t)(total_points - off))
                goto corrupt;
            n = (uint32_t)sz;
            m.prev_size[kind] = n;
        } else {
            n = (uint32_t)want;
            if (n > total_points - off)
                goto corrupt;
        }
        for (j = 0; j < n; j++) {
            if (!cc_dec_point(&d, &m, ids, loc, j))
                goto corrupt;
            loc[j] = cc_local(&m, ids[j]);
            cc_cache_touch(&m, ids[j]);
        }
        cc_add_cell_edges(&m, type, ids, loc, n);
        out->types[c] = type;
        off += n;
        out->offsets[c + 1] = off;
        if (stm__rc_dec_overrun(&d))
            goto corrupt;
    }
    if (off != total_points || stm__rc_dec_overrun(&d))
        goto corrupt;
    cc_free(mem, &m);
    return STM_OK;
corrupt:
    cc_free(mem, &m);
    stm__cells_free(mem, out);
    return stm__fail(detail, STM_ERROR_CORRUPT, "the connectivity stream is corrupt");
}
