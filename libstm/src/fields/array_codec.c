/*
 * array_codec.c - one block of array values: symbols, prediction, range coding
 * (array_codec.h says what each step is; docs/format.md has the block's bytes).
 */
#include "fields/array_codec.h"
#include "coding/zlib_codec.h"

#include "fields/array_mix_tables.h"

#include <math.h>
#include <stdlib.h>

/* Block modes: exact symbols, grid symbols (range coded, predicted), or the values'
 * little-endian bytes deflated (exact; for data that repeats byte patterns the
 * predictors miss, such as solver output printed with 6 digits). */
enum { MODE_EXACT = 0, MODE_GRID = 1, MODE_DEFLATE = 2 };
/* Residual models (the block header's byte 4): 0 the 3-context model of format 1.3 on,
 * 1 the mixed model of format 1.8, grid blocks only (model 1 below). */
enum { MODEL_BASIC = 0, MODEL_MIXED = 1, NUM_MODELS = 2 };
/* The first format minor version whose blocks may use model 1. */
#define MODEL_MIXED_SINCE 8
enum {
    PRED_NONE = 0,
    PRED_TUPLE = 1,        /* the previous tuple */
    PRED_FRAME = 2,        /* the same tuple in the previous frame */
    PRED_LORENZO = 3,      /* both: previous frame + previous tuple's change */
    PRED_MESH_AVG = 4,     /* mesh order: the parallelograms' mean, else the decoded
                            * neighbours' mean */
    PRED_MESH_LORENZO = 5, /* previous frame + the same of the changes */
    PRED_MESH_SOLID = 6,   /* mesh order: a hexahedron's 7 other corners, signed (exact
                            * for a trilinear field), else as 4 */
    PRED_MESH_SOLID_LORENZO = 7, /* previous frame + the same of the changes, else as 5 */
    NUM_PREDICTORS = 8
};
#define ESTIMATE_VALUES 4194304.0  /* values the predictor choice looks at, at most (the
                                    * first frames of a larger block; 1 at least) */
#define CHOICE_CODED 3             /* predictors of least estimated cost range coded to
                                    * choose among them */
#define MESH_DENSITY 128.0         /* most values per byte of a mesh-predicted block, so
                                    * that its order and its two frames of symbols stay
                                    * within the decoder's allocation bound */

#define GRID_MAX 1125899906842624.0 /* 2^50: the largest |g| of a bounded value */
#define ESCAPE_CLASS 63             /* a residual class only exact blocks can reach */

/* The helpers of the decoder's and the encoder's inner loops (prediction, model 1's
 * contexts): always inlined.  Left to itself, the compiler stopped inlining them into
 * the decoder once the encoder's walks called them too (4 % more instructions per
 * decoded value, callgrind on S of the beam). */
#if defined(__GNUC__) || defined(__clang__)
#define AC_INLINE __attribute__((always_inline)) inline
#else
#define AC_INLINE inline
#endif

/* ---- values and symbols ---- */

static int is_float(stm_dtype d)
{
    return d == STM_DTYPE_FLOAT32 || d == STM_DTYPE_FLOAT64;
}

/* The element at index k, as its 64-bit pattern: integers sign- or zero-extended,
 * floats as their raw bits. */
static uint64_t load_bits(stm_dtype d, const void *values, size_t k)
{
    const uint8_t *p = (const uint8_t *)values;
    switch (d) {
    case STM_DTYPE_INT8: return (uint64_t)(int64_t)((const int8_t *)p)[k];
    case STM_DTYPE_UINT8: return p[k];
    case STM_DTYPE_INT16: { int16_t v; memcpy(&v, p + 2 * k, 2); return (uint64_t)(int64_t)v; }
    case STM_DTYPE_UINT16: { uint16_t v; memcpy(&v, p + 2 * k, 2); return v; }
    case STM_DTYPE_INT32: { int32_t v; memcpy(&v, p + 4 * k, 4); return (uint64_t)(int64_t)v; }
    case STM_DTYPE_UINT32:
    case STM_DTYPE_FLOAT32: { uint32_t v; memcpy(&v, p + 4 * k, 4); return v; }
    default: { uint64_t v; memcpy(&v, p + 8 * k, 8); return v; }
    }
}

static void store_bits(stm_dtype d, void *values, size_t k, uint64_t bits)
{
    uint8_t *p = (uint8_t *)values;
    switch (d) {
    case STM_DTYPE_INT8:
    case STM_DTYPE_UINT8: p[k] = (uint8_t)bits; break;
    case STM_DTYPE_INT16:
    case STM_DTYPE_UINT16: { uint16_t v = (uint16_t)bits; memcpy(p + 2 * k, &v, 2); break; }
    case STM_DTYPE_INT32:
    case STM_DTYPE_UINT32:
    case STM_DTYPE_FLOAT32: { uint32_t v = (uint32_t)bits; memcpy(p + 4 * k, &v, 4); break; }
    default: memcpy(p + 8 * k, &bits, 8); break;
    }
}

static double bits_to_double(stm_dtype d, uint64_t bits)
{
    if (d == STM_DTYPE_FLOAT32) {
        uint32_t u = (uint32_t)bits;
        float f;
        memcpy(&f, &u, 4);
        return (double)f;
    } else {
        double x;
        memcpy(&x, &bits, 8);
        return x;
    }
}

/* Float bits to an ordered integer and back (exact mode). */
static uint64_t order_float(stm_dtype d, uint64_t bits)
{
    if (d == STM_DTYPE_FLOAT32) {
        uint32_t u = (uint32_t)bits;
        return (u & 0x80000000u) ? (uint32_t)~u : (u | 0x80000000u);
    }
    return (bits >> 63) ? ~bits : (bits | ((uint64_t)1 << 63));
}

static uint64_t unorder_float(stm_dtype d, uint64_t s)
{
    if (d == STM_DTYPE_FLOAT32) {
        uint32_t u = (uint32_t)s;
        return (u & 0x80000000u) ? (u & 0x7FFFFFFFu) : (uint32_t)~u;
    }
    return (s >> 63) ? (s & ~((uint64_t)1 << 63)) : ~s;
}

/* llround(x) for |x| <= 2^62 (grid indices, within 2^50, and the mesh predictors'
 * means, clamped to 2^62), inline: the libm call was ~2 % of a mesh-predicted block's
 * decoding, and the encoder makes one per value for its symbols.  The
 * conversion truncates; for |x| < 2^52 the truncation and x - it are exact (Sterbenz),
 * and from 2^52 on x is an integer (frac 0), so a half is rounded away from zero
 * exactly as llround does. */
static int64_t round_half_away(double x)
{
    int64_t i = (int64_t)x;
    double frac = x - (double)i;
    return i + (frac >= 0.5) - (frac <= -0.5);
}

/* The grid index of x: a function of x alone, so that the decoder computes the same
 * one for an escaped value from its stored bits. */
static int64_t grid_index(double x, double step)
{
    double q;
    if (!isfinite(x))
        return 0;
    q = x / step;
    if (!(fabs(q) <= GRID_MAX))
        return 0;
    return round_half_away(q);
}

/* The decoded value of grid index g in the dtype, as its bits. */
static uint64_t grid_bits(stm_dtype d, int64_t g, double step)
{
    double x = (double)g * step;
    if (d == STM_DTYPE_FLOAT32) {
        float f = (float)x;
        uint32_t u;
        memcpy(&u, &f, 4);
        return u;
    } else {
        uint64_t u;
        memcpy(&u, &x, 8);
        return u;
    }
}

/* ---- the mesh order ---- */

/* Adds parallelogram (a, b, c) to position p's list unless it is full or holds it. */
static void add_parallelogram(uint32_t *pg, uint8_t *count, uint32_t p, uint32_t a,
                              uint32_t b, uint32_t c)
{
    uint32_t *list = pg + (size_t)p * 3 * STM__ARRAY_MESH_PARALLELOGRAMS;
    uint32_t k;
    if (a > c) { /* a + c - b is symmetric in a and c */
        uint32_t t = a;
        a = c;
        c = t;
    }
    for (k = 0; k < count[p]; k++)
        if (list[3 * k] == a && list[3 * k + 1] == b && list[3 * k + 2] == c)
            return;
    if (count[p] == STM__ARRAY_MESH_PARALLELOGRAMS)
        return;
    list[3 * k] = a;
    list[3 * k + 1] = b;
    list[3 * k + 2] = c;
    count[p]++;
}

/* An edge of a triangle face and the face's third vertex (sorted by edge). */
typedef struct edge_opposite {
    uint32_t lo, hi, opp;
} edge_opposite;

static int by_edge(const void *pa, const void *pb)
{
    const edge_opposite *a = (const edge_opposite *)pa, *b = (const edge_opposite *)pb;
    if (a->lo != b->lo)
        return a->lo < b->lo ? -1 : 1;
    if (a->hi != b->hi)
        return a->hi < b->hi ? -1 : 1;
    return a->opp < b->opp ? -1 : a->opp > b->opp;
}

/* The faces of cell c: 2D cells of 3 or 4 points are their own face; 3D cells their
 * table's; 2D quadratic cells their linear pieces (mesh.h).  Calls back with each face's points (3 or 4). */
typedef void (*face_fn)(void *ctx, const uint32_t *v, unsigned n);
static void for_each_face(const stm__cells *cells, size_t c, face_fn fn, void *ctx)
{
    const uint32_t *p = cells->points + cells->offsets[c];
    uint32_t n = cells->offsets[c + 1] - cells->offsets[c];
    uint8_t type = cells->types ? cells->types[c] : STM_CELL_POLYGON;
    size_t count, f;
    const uint8_t(*table)[4] = stm__cell_faces(type, &count);
    if (!table)
        table = stm__cell_tiles(type, &count); /* a 2D quadratic cell: its pieces */
    if (!table) {
        if ((type == STM_CELL_TRIANGLE || type == STM_CELL_QUAD || type == STM_CELL_POLYGON) &&
            (n == 3 || n == 4))
            fn(ctx, p, n);
        return;
    }
    for (f = 0; f < count; f++) {
        uint32_t v[4];
        unsigned k, m = table[f][3] == 255 ? 3 : 4;
        for (k = 0; k < m; k++)
            v[k] = p[table[f][k]];
        fn(ctx, v, m);
    }
}

typedef struct face_pass {
    const uint32_t *pos;
    uint32_t *pg;
    uint8_t *count;
    edge_opposite *edges;  /* the second pass: triangle edges, sorted */
    size_t num_edges, filled;
    int collect;           /* 1: collect triangle edges; 0: add parallelograms */
} face_pass;

static void face_visit(void *ctx, const uint32_t *v, unsigned n)
{
    face_pass *fp = (face_pass *)ctx;
    unsigned k;
    if (n == 4) {
        if (fp->collect)
            return;
        for (k = 0; k < 4; k++) {
            uint32_t p = fp->pos[v[k]], a = fp->pos[v[(k + 1) & 3]], b = fp->pos[v[(k + 2) & 3]],
                     c = fp->pos[v[(k + 3) & 3]];
            if (a < p && b < p && c < p)
                add_parallelogram(fp->pg, fp->count, p, a, b, c);
        }
        return;
    }
    for (k = 0; k < 3; k++) {
        uint32_t x = v[(k + 1) % 3], y = v[(k + 2) % 3];
        edge_opposite e;
        e.lo = x < y ? x : y;
        e.hi = x < y ? y : x;
        e.opp = v[k];
        if (fp->collect) {
            if (fp->edges)
                fp->edges[fp->filled] = e;
            fp->filled++;
        } else {
            /* Vertex v[k] opposite edge xy: the triangles on the other side. */
            uint32_t p = fp->pos[v[k]], a = fp->pos[x], c = fp->pos[y];
            size_t lo = 0, hi = fp->num_edges, scanned;
            if (!(a < p && c < p))
                continue;
            while (lo < hi) {
                size_t mid = lo + (hi - lo) / 2;
                const edge_opposite *m = &fp->edges[mid];
                if (m->lo < e.lo || (m->lo == e.lo && m->hi < e.hi))
                    lo = mid + 1;
                else
                    hi = mid;
            }
            for (scanned = 0; lo < fp->num_edges && scanned < 8 && fp->edges[lo].lo == e.lo &&
                              fp->edges[lo].hi == e.hi;
                 lo++, scanned++) {
                uint32_t b = fp->pos[fp->edges[lo].opp];
                if (fp->edges[lo].opp != v[k] && b < p) {
                    add_parallelogram(fp->pg, fp->count, p, a, b, c);
                    break;
                }
            }
        }
    }
}

stm_status stm__array_mesh_build(const stm__mem *mem, const stm__graph *graph,
                                 const stm__cells *cells, stm__array_mesh *out)
{
    uint32_t n = graph->num_vertices, head = 0, tail = 0, s, p;
    uint32_t *pos, *pg;
    uint8_t *count;
    size_t total = 0, c;
    face_pass fp;
    memset(out, 0, sizeof(*out));
    out->n = n;
    out->order = (uint32_t *)stm__alloc_array(mem, (size_t)n + 1, sizeof(uint32_t));
    out->nb_start = (uint32_t *)stm__alloc_array(mem, (size_t)n + 1, sizeof(uint32_t));
    out->pg_start = (uint32_t *)stm__alloc_array(mem, (size_t)n + 1, sizeof(uint32_t));
    pos = (uint32_t *)stm__alloc_array(mem, (size_t)n + 1, sizeof(uint32_t));
    out->nb = (uint32_t *)stm__alloc_array(mem, (size_t)n * STM__ARRAY_MESH_NEIGHBOURS + 1,
                                           sizeof(uint32_t));
    pg = (uint32_t *)stm__alloc_array(mem, (size_t)n * 3 * STM__ARRAY_MESH_PARALLELOGRAMS + 1,
                                      sizeof(uint32_t));
    count = (uint8_t *)stm__calloc_array(mem, (size_t)n + 1, 1);
    memset(&fp, 0, sizeof(fp));
    if (!out->order || !out->nb_start || !out->pg_start || !pos || !out->nb || !pg || !count)
        goto oom;
    for (s = 0; s < n; s++)
        pos[s] = UINT32_MAX;
    /* Breadth first from each unvisited vertex in id order. */
    for (s = 0; s < n; s++) {
        if (pos[s] != UINT32_MAX)
            continue;
        pos[s] = tail;
        out->order[tail++] = s;
        while (head < tail) {
            uint32_t v = out->order[head++];
            size_t e;
            for (e = graph->start[v]; e < graph->start[v + 1]; e++) {
                uint32_t w = graph->adj[e];
                if (pos[w] == UINT32_MAX) {
                    pos[w] = tail;
                    out->order[tail++] = w;
                }
            }
        }
    }
    /* Earlier neighbours, the first STM__ARRAY_MESH_NEIGHBOURS in position order. */
    for (p = 0; p < n; p++) {
        uint32_t v = out->order[p], k = 0, i, j;
        uint32_t *list = out->nb + total;
        size_t e;
        out->nb_start[p] = (uint32_t)total;
        for (e = graph->start[v]; e < graph->start[v + 1]; e++) {
            uint32_t q = pos[graph->adj[e]];
            if (q >= p || (k == STM__ARRAY_MESH_NEIGHBOURS && q > list[k - 1]))
                continue;
            i = k < STM__ARRAY_MESH_NEIGHBOURS ? k++ : k - 1;
            for (j = i; j > 0 && list[j - 1] > q; j--)
                list[j] = list[j - 1];
            list[j] = q;
        }
        total += k;
    }
    out->nb_start[n] = (uint32_t)total;
    /* Solids: the first hexahedron (in cell order) whose other 7 corners come before a
     * vertex in the order, its corners as positions, one edge away first. */
    out->solid = (uint32_t *)stm__alloc_array(mem, (size_t)n + 1, sizeof(uint32_t));
    if (!out->solid)
        goto oom;
    for (p = 0; p < n; p++)
        out->solid[p] = UINT32_MAX;
    {
        size_t num_solids = 0;
        for (c = 0; c < cells->num_cells; c++)
            if (cells->types && cells->types[c] == STM_CELL_HEXAHEDRON)
                num_solids++;
        if (num_solids > n)
            num_solids = n;
        out->solid_corners = (uint32_t *)stm__alloc_array(mem, 7 * num_solids + 1,
                                                          sizeof(uint32_t));
        if (!out->solid_corners)
            goto oom;
        num_solids = 0;
        for (c = 0; c < cells->num_cells; c++) {
            /* VTK's hexahedron: corner k at (x, y, z) bits below. */
            static const uint8_t xyz[8] = {0, 1, 3, 2, 4, 5, 7, 6};
            const uint32_t *h = cells->points + cells->offsets[c];
            uint32_t last = 0, k, m, at[3] = {0, 3, 6};
            if (!cells->types || cells->types[c] != STM_CELL_HEXAHEDRON)
                continue;
            for (k = 1; k < 8; k++)
                if (pos[h[k]] > pos[h[last]])
                    last = k;
            for (k = 0; k < 8; k++)
                if (k != last && pos[h[k]] == pos[h[last]])
                    break; /* a repeated corner: no solid */
            if (k < 8 || out->solid[pos[h[last]]] != UINT32_MAX)
                continue;
            for (k = 0; k < 8; k++) {
                unsigned d = 0, x;
                if (k == last)
                    continue;
                for (x = xyz[k] ^ xyz[last]; x; x >>= 1)
                    d += x & 1u;
                m = d == 1 ? at[0]++ : d == 2 ? at[1]++ : at[2]++;
                out->solid_corners[7 * num_solids + m] = pos[h[k]];
            }
            out->solid[pos[h[last]]] = (uint32_t)num_solids++;
        }
    }
    /* Parallelograms: the quads, then the triangles through their sorted edges. */
    fp.pos = pos;
    fp.pg = pg;
    fp.count = count;
    fp.collect = 1;
    for (c = 0; c < cells->num_cells; c++)
        for_each_face(cells, c, face_visit, &fp);
    if (fp.filled) {
        fp.edges = (edge_opposite *)stm__alloc_array(mem, fp.filled, sizeof(edge_opposite));
        if (!fp.edges)
            goto oom;
        fp.num_edges = fp.filled;
        fp.filled = 0;
        for (c = 0; c < cells->num_cells; c++)
            for_each_face(cells, c, face_visit, &fp);
        qsort(fp.edges, fp.num_edges, sizeof(edge_opposite), by_edge);
    }
    fp.collect = 0;
    for (c = 0; c < cells->num_cells; c++)
        for_each_face(cells, c, face_visit, &fp);
    stm__free(mem, fp.edges);
    /* Compacted, in place (each list moves to or before where it was). */
    total = 0;
    for (p = 0; p < n; p++) {
        size_t k;
        out->pg_start[p] = (uint32_t)total;
        for (k = 0; k < 3 * (size_t)count[p]; k++)
            pg[total + k] = pg[(size_t)p * 3 * STM__ARRAY_MESH_PARALLELOGRAMS + k];
        total += 3 * (size_t)count[p];
    }
    out->pg_start[n] = (uint32_t)total;
    out->pg = pg;
    stm__free(mem, pos);
    stm__free(mem, count);
    return STM_OK;
oom:
    stm__free(mem, fp.edges);
    stm__free(mem, pos);
    stm__free(mem, pg);
    stm__free(mem, count);
    stm__array_mesh_free(mem, out);
    return STM_ERROR_OUT_OF_MEMORY;
}

void stm__array_mesh_free(const stm__mem *mem, stm__array_mesh *m)
{
    stm__free(mem, m->solid);
    stm__free(mem, m->solid_corners);
    stm__free(mem, m->order);
    stm__free(mem, m->nb_start);
    stm__free(mem, m->nb);
    stm__free(mem, m->pg_start);
    stm__free(mem, m->pg);
    memset(m, 0, sizeof(*m));
}

int stm__array_mesh_row_fits(size_t size, double row)
{
    return size >= STM__ARRAY_BLOCK_HEADER &&
           !(row > MESH_DENSITY * (double)(size - STM__ARRAY_BLOCK_HEADER) + 4096.0);
}

int stm__array_block_uses_mesh(const uint8_t *block, size_t size)
{
    return size >= STM__ARRAY_BLOCK_HEADER &&
           block[0] >= PRED_MESH_AVG && block[0] < NUM_PREDICTORS;
}

static int mesh_predictor(unsigned p)
{
    return p >= PRED_MESH_AVG && p < NUM_PREDICTORS;
}

/* ---- the residual model ---- */

/* One residual model per component: zero flag, sign, the bit-length class 0..63 as a
 * 6-level binary tree, the two bits below the leading one; contexts 0..2 from the
 * previous residual of the component. */
typedef struct stm__array_model {
    stm__rc_prob zero[3];
    stm__rc_prob sign;
    stm__rc_prob cls[3][64];
    stm__rc_prob mant[64][3];
} stm__array_model;

static void model_init(stm__array_model *m)
{
    stm__rc_prob_init(m->zero, 3);
    stm__rc_prob_init(&m->sign, 1);
    stm__rc_prob_init(&m->cls[0][0], 3 * 64);
    stm__rc_prob_init(&m->mant[0][0], 64 * 3);
}

/* floor(log2 m), m >= 1: one instruction where the compiler has it (the encoder's
 * estimates and trials take one per value and pass; the loop took a step per bit). */
static unsigned bit_class(uint64_t m)
{
#if defined(__GNUC__) || defined(__clang__)
    return 63u - (unsigned)__builtin_clzll(m);
#else
    unsigned e = 0;
    while (m >>= 1)
        e++;
    return e;
#endif
}

static unsigned next_ctx(unsigned zero, unsigned e)
{
    return zero ? 0 : (e < 3 ? 1 : 2);
}

/* The range coder's bit for the encoders below, inline: coding/range_coder.c's
 * stm__rc_enc_bit is a call per bit (12 % of the encoder's time on the beam, and the
 * state it keeps in memory around each).  The same arithmetic (bound, range, low, and
 * the context's move of 1/2^STM__RC_MOVE); only a bit that leaves the range under
 * 2^24, which renormalises and writes bytes (about once per byte written), is left to
 * stm__rc_enc_bit_q, which codes it from the same state with the same q: the same
 * bytes. */
#define ENC_TOP (1u << 24) /* range_coder.c's RC_TOP */
static AC_INLINE void enc_bit_q(stm__rc_enc *e, uint32_t q, int bit)
{
    uint32_t bound = (e->range >> STM__RC_PROB_BITS) * q;
    uint32_t range = bit ? e->range - bound : bound;
    if (range < ENC_TOP) {
        stm__rc_enc_bit_q(e, q, bit);
        return;
    }
    if (bit)
        e->low += bound;
    e->range = range;
}

/* An adaptive bit: stm__rc_enc_bit's. */
static AC_INLINE void enc_bit(stm__rc_enc *e, stm__rc_prob *p, int bit)
{
    uint32_t q = *p;
    *p = (stm__rc_prob)(bit ? q - (q >> STM__RC_MOVE)
                            : q + (((1u << STM__RC_PROB_BITS) - q) >> STM__RC_MOVE));
    enc_bit_q(e, q, bit);
}

/* The rest bits of a magnitude below its two adaptive mantissa bits, direct (both
 * models; up to 61 of them, in two calls above 32). */
static void enc_low_bits(stm__rc_enc *e, uint64_t mag, int rest)
{
    if (rest > 32) {
        stm__rc_enc_direct(e, (uint32_t)(mag >> 32) & ((1u << (rest - 32)) - 1u), rest - 32);
        rest = 32;
    }
    if (rest > 0)
        stm__rc_enc_direct(e, (uint32_t)mag & (rest == 32 ? 0xFFFFFFFFu : ((1u << rest) - 1u)),
                           rest);
}

/* Codes residual r; escape codes the escape mark instead (class 63, no mantissa). */
static void enc_residual(stm__rc_enc *e, stm__array_model *m, unsigned *ctx, uint64_t r,
                         int escape)
{
    unsigned cls, node = 1, b;
    uint64_t mag;
    int neg;
    if (!escape && r == 0) {
        enc_bit(e, &m->zero[*ctx], 1);
        *ctx = 0;
        return;
    }
    enc_bit(e, &m->zero[*ctx], 0);
    neg = !escape && (r >> 63);
    mag = neg ? (uint64_t)0 - r : r;
    enc_bit(e, &m->sign, neg);
    cls = escape ? ESCAPE_CLASS : bit_class(mag);
    for (b = 6; b-- > 0;) {
        int bit = (int)((cls >> b) & 1u);
        enc_bit(e, &m->cls[*ctx][node], bit);
        node = 2 * node + (unsigned)bit;
    }
    *ctx = next_ctx(0, cls);
    if (escape)
        return;
    if (cls >= 1) {
        int b1 = (int)((mag >> (cls - 1)) & 1u);
        enc_bit(e, &m->mant[cls][0], b1);
        if (cls >= 2) {
            int rest = (int)cls - 2;
            enc_bit(e, &m->mant[cls][1 + b1], (int)((mag >> (cls - 2)) & 1u));
            enc_low_bits(e, mag, rest);
        }
    }
}

/* Decodes a residual; *escape is set for the escape mark. */
static uint64_t dec_residual(stm__rc_dec *d, stm__array_model *m, unsigned *ctx, int grid,
                             int *escape)
{
    unsigned cls = 0, node = 1, b;
    uint64_t mag;
    int neg;
    *escape = 0;
    if (stm__rc_dec_bit(d, &m->zero[*ctx])) {
        *ctx = 0;
        return 0;
    }
    neg = stm__rc_dec_bit(d, &m->sign);
    for (b = 0; b < 6; b++) {
        int bit = stm__rc_dec_bit(d, &m->cls[*ctx][node]);
        node = 2 * node + (unsigned)bit;
        cls = 2 * cls + (unsigned)bit;
    }
    *ctx = next_ctx(0, cls);
    if (grid && cls == ESCAPE_CLASS) {
        *escape = 1;
        return 0;
    }
    mag = (uint64_t)1 << cls;
    if (cls >= 1) {
        int b1 = stm__rc_dec_bit(d, &m->mant[cls][0]);
        mag |= (uint64_t)b1 << (cls - 1);
        if (cls >= 2) {
            int rest = (int)cls - 2;
            mag |= (uint64_t)stm__rc_dec_bit(d, &m->mant[cls][1 + b1]) << (cls - 2);
            if (rest > 32) {
                mag |= (uint64_t)stm__rc_dec_direct(d, rest - 32) << 32;
                rest = 32;
            }
            if (rest > 0)
                mag |= stm__rc_dec_direct(d, rest);
        }
    }
    return neg ? (uint64_t)0 - mag : mag;
}

/* The symbol of element k (exact or grid mode), and for the grid whether it escapes. */
static uint64_t symbol(const stm__array_shape *s, const void *values, size_t k, int mode,
                       double step, double bound, int *escape)
{
    uint64_t bits = load_bits(s->dtype, values, k);
    *escape = 0;
    if (mode == MODE_EXACT)
        return is_float(s->dtype) ? order_float(s->dtype, bits) : bits;
    {
        double x = bits_to_double(s->dtype, bits);
        int64_t g = grid_index(x, step);
        if (!isfinite(x) || !(fabs(x / step) <= GRID_MAX) ||
            !(fabs(bits_to_double(s->dtype, grid_bits(s->dtype, g, step)) - x) <= bound))
            *escape = 1;
        return (uint64_t)g;
    }
}

/* ---- one frame: prediction, then coding or decoding ---- */

/* ---- residual model 1: contexts from the neighbours, counts, mixing (format 1.8) ---- */

/* Model 1 (issue 15; bench/prototypes/field_rate/mixing.py and extra.py, "counts+mix,
 * 6 levels"), for grid blocks: the binarisation of model 0 (zero flag, sign, class tree,
 * two modelled mantissa bits, the rest direct), with
 *  - contexts for the zero flag and the class tree from the previous residual of the
 *    component (model 0's 3) x the mean |residual| of the tuple's earlier mesh
 *    neighbours in this frame (the previous tuple for predictors 0-3; FM_LEVELS levels)
 *    x that of the same tuple in the previous frame, with the previous component's at
 *    the tuple (FM_LEVELS levels);
 *  - a sign context (27) from the signs of the neighbours' residual sum, of the tuple's
 *    residual in the previous frame and of the previous component's;
 *  - count-based adaptation: a context moves 1/(n + 1.5) of the way towards its n-th
 *    bit, never less than 1/64 (stm__fm_rate);
 *  - for the zero flag and each class-tree node, the probability actually coded is a
 *    logistic mix of that context and model 0's 3-context one (also counted), with two
 *    weights per decision learnt online (learning rate 0.02).
 * Every step is integer arithmetic on the constant tables of array_mix_tables.h, so
 * that the decoder gives the same bits everywhere. */
#define FM_LEVELS 6                          /* activity levels per context input */
#define FM_CTX (3 * FM_LEVELS * FM_LEVELS)   /* zero-flag and class-tree contexts */
#define FM_SIGN_CTX 27                       /* sign contexts */
#define FM_ACT_CAP 127                       /* |residual| kept per value, at most */
#define FM_W_INIT 19661                      /* a mixing weight's start, 0.3 in 1/65536 */
#define FM_W_MAX (1 << 22)                   /* |weight| at most 64 (never reached on
                                              * data; bounds the arithmetic) */
#define FM_LR 1311                           /* learning rate 0.02, in 1/65536 */
#define FM_P_MIN 1                          /* the 12-bit probabilities coded stay in */
#define FM_P_MAX 4095                        /* [1, 4095] (model 0's: [31, 4065]), */
#define FM_ZERO_MIN 23                       /* the zero flag's in [23, 4073]: every */
#define FM_ZERO_MAX 4073                     /* value costs at least 0.0081 bits (at most
                                              * 985 values per byte), so the cursor's
                                              * 1024 values per byte check holds.  The
                                              * clamp of model 0 would cost 4-10 % on the
                                              * beam (S at 1e-3: 0.459 against 0.444). */

/* A counted binary context: P(bit == 0) in 1/65536, kept in [16, 65520], and the bits
 * it has seen (saturating at 63). */
typedef struct fm_bit {
    uint16_t p, n;
} fm_bit;

/* Model 1 of one component.  The FM_CTX rows of `tree` (slot 0 the zero flag, slot
 * node 1..63 the class tree) are reset lazily, on a row's first use in a chunk (stamp
 * != epoch), so that starting a chunk costs what model 0's does. */
typedef struct stm__array_model1 {
    fm_bit tree[FM_CTX][64];
    uint32_t stamp[FM_CTX];
    uint32_t epoch;
    fm_bit base[3][64];  /* model 0's contexts, counted, the mix's second input */
    fm_bit sign[FM_SIGN_CTX];
    fm_bit mant[64][3];
    int32_t w[64][2];    /* per decision (slot as in tree): the two weights, 1/65536 */
} stm__array_model1;

/* fm_contexts' arithmetic as lookups, filled per pass (fm_tables_init; constant for
 * it): per clamped residual r (as a byte), |r| + (sign(r) + 1) x 2^9, so that one sum
 * over the at most 4 neighbours gives both the sum of |r| (under 2^9) and that of the
 * signs; the levels of the neighbours' mean (per count 0..4 and sum) and of the
 * tuple's in time (per c > 0 and numerator). */
#define FM_NB_SIGN 9
typedef struct fm_tables {
    uint16_t nb[256];
    uint8_t level_nb[STM__ARRAY_MESH_NEIGHBOURS + 1][STM__ARRAY_MESH_NEIGHBOURS * FM_ACT_CAP + 1];
    uint8_t level_t[2][3 * FM_ACT_CAP + 1];
} fm_tables;

/* The decoder's pass over a block.  Symbols are kept by position (the tuple order, or
 * the mesh order for the mesh predictors), component-major: a frame is coded component
 * after component, each over every position, and reads the neighbours of its own
 * component only, so that one component's plane (8 N bytes) is what a pass walks
 * through rather than the whole frame's 8 N C with a stride (S of the beam: 31 KB
 * against 190 KB).
 * Index predictors update one buffer in place (cur == prev), mesh predictors read the
 * neighbours' previous-frame values and so keep two. */
typedef struct pass {
    const stm__array_shape *s;
    unsigned predictor;
    int mode;
    double step;
    uint64_t *cur, *prev;
    stm__array_model *model;
    unsigned ctx[STM_ARRAY_MAX_COMPONENTS];
    stm__rc_dec *dec;
    void *out;                 /* one frame, or NULL */
    unsigned model_id;         /* the residual model: 0, or 1 (then model1 and act) */
    stm__array_model1 *model1; /* model 1, per component */
    int8_t *act;               /* model 1: each value's residual, clamped (fm_contexts),
                                * component-major as the symbols */
    fm_tables fm;              /* model 1: fm_contexts' lookups */
} pass;

static void fm_bits_init(fm_bit *b, size_t n)
{
    size_t k;
    for (k = 0; k < n; k++) {
        b[k].p = 32768;
        b[k].n = 0;
    }
}

/* A fresh model for a chunk (memory from pass_start, stamps zeroed there). */
static void model1_init(stm__array_model1 *m)
{
    size_t k;
    if (++m->epoch == 0) { /* wrapped: every row is stale again */
        memset(m->stamp, 0, sizeof(m->stamp));
        m->epoch = 1;
    }
    fm_bits_init(&m->base[0][0], 3 * 64);
    fm_bits_init(m->sign, FM_SIGN_CTX);
    fm_bits_init(&m->mant[0][0], 64 * 3);
    for (k = 0; k < 64; k++)
        m->w[k][0] = m->w[k][1] = FM_W_INIT;
}

static fm_bit *model1_row(stm__array_model1 *m, unsigned cx)
{
    if (m->stamp[cx] != m->epoch) {
        fm_bits_init(m->tree[cx], 64);
        m->stamp[cx] = m->epoch;
    }
    return m->tree[cx];
}

/* floor(x / 2^n) for n <= 20 and |x| < 2^40, defined for negative x too (>> of a
 * negative value is not) and without a branch: x + 2^40 is positive, and 2^40 a
 * multiple of 2^n, so shifting the sum as unsigned and taking 2^(40 - n) off again is
 * the floor.  Both uses stay far inside: the mix's w_a s_a + w_b s_b has |w| <= 2^22
 * and |s| <= 2307 < 2^12 (under 2^35), a weight's step err s 1311 has |err| <= 4096
 * (under 2^35). */
#define FM_FLOOR_BIAS ((uint64_t)1 << 40)
static int64_t fm_floor_shift(int64_t x, unsigned n)
{
    return (int64_t)(((uint64_t)x + FM_FLOOR_BIAS) >> n) - (int64_t)(FM_FLOOR_BIAS >> n);
}

static unsigned fm_p12(const fm_bit *b)
{
    unsigned q = (unsigned)b->p >> 4;
    return q < FM_P_MIN ? FM_P_MIN : q > FM_P_MAX ? FM_P_MAX : q;
}

/* Decodes a bit of the fixed 12-bit P(0) q in [1, 4095] (the coder's decoding of an
 * adaptive bit without its update).  A probability below 31 or above 4065 may leave
 * the range as low as 2^12, so the range is renormalised by up to two bytes, which
 * brings it back to at least 2^24 (the encoder's stm__rc_enc_bit loops). */
static int fm_dec_bit(stm__rc_dec *d, unsigned q)
{
    const uint32_t bound = (d->range >> STM__RC_PROB_BITS) * q;
    int bit = 0;
    if (d->code < bound) {
        d->range = bound;
    } else {
        d->code -= bound;
        d->range -= bound;
        bit = 1;
    }
    stm__rc_dec_norm1(d);
    stm__rc_dec_norm1(d);
    return bit;
}

/* Counts bit into b: P moves by P x rate >> 16 towards it, clamped to [16, 65520].  A
 * 0 only raises P and a 1 only lowers it (from a P within the clamp), so each outcome
 * needs one side of the clamp; both are computed and one is kept, without a branch on
 * the bit (the least predictable thing here). */
static inline void fm_update(fm_bit *b, int bit)
{
    uint32_t p = b->p, n = b->n, r = stm__fm_rate[n];
    uint32_t up = p + (((65536u - p) * r) >> 16), down = p - ((p * r) >> 16);
    up = up > 65520 ? 65520 : up;
    down = down < 16 ? 16 : down;
    b->p = (uint16_t)(bit ? down : up);
    b->n = (uint16_t)(n + (n < 63));
}

/* Codes `bit` with the 12-bit P(0) q (fm_dec_bit decodes it). */
static AC_INLINE void fm_enc_bit(stm__rc_enc *e, unsigned q, int bit)
{
    enc_bit_q(e, q, bit);
}

/* A counted bit, coded with its own probability. */
static AC_INLINE void fm_enc_plain(stm__rc_enc *e, fm_bit *b, int bit)
{
    fm_enc_bit(e, fm_p12(b), bit);
    fm_update(b, bit);
}

/* The mix of counted contexts a and b under weights w: the 12-bit probability
 * squash[t + 2048] before its clamp, t = floor((w_a s_a + w_b s_b) / 65536) clamped to
 * [-2048, 2047], s = stretch of each context's P; *sa and *sb get the logits, which
 * fm_learn needs again. */
static inline unsigned fm_mix(const fm_bit *a, const fm_bit *b, const int32_t *w, int32_t *sa,
                              int32_t *sb)
{
    int64_t t;
    *sa = stm__fm_stretch[a->p >> 4];
    *sb = stm__fm_stretch[b->p >> 4];
    t = fm_floor_shift((int64_t)w[0] * *sa + (int64_t)w[1] * *sb, 16);
    t = t > 2047 ? 2047 : t < -2048 ? -2048 : t;
    return stm__fm_squash[t + 2048];
}

/* After a mixed bit: w moves by the learning rate times the error of the squashed value
 * `mixed` (before the clamp: with the clamp's error, the weights of a near-certain zero
 * flag grew without end, which cost 3 % on the beam's S at 1e-3) times each logit, and
 * a and b are counted. */
static inline void fm_learn(fm_bit *a, fm_bit *b, int32_t *w, int32_t sa, int32_t sb,
                            unsigned mixed, int bit)
{
    int32_t err = (bit ? 0 : 4096) - (int32_t)mixed;
    int64_t wa = w[0] + fm_floor_shift((int64_t)err * sa * FM_LR, 20);
    int64_t wb = w[1] + fm_floor_shift((int64_t)err * sb * FM_LR, 20);
    w[0] = (int32_t)(wa > FM_W_MAX ? FM_W_MAX : wa < -FM_W_MAX ? -FM_W_MAX : wa);
    w[1] = (int32_t)(wb > FM_W_MAX ? FM_W_MAX : wb < -FM_W_MAX ? -FM_W_MAX : wb);
    fm_update(a, bit);
    fm_update(b, bit);
}

/* A mixed bit: the mix of a and b, clamped to [lo, hi], coded; then fm_learn. */
static inline void fm_enc_mixed(stm__rc_enc *e, fm_bit *a, fm_bit *b, int32_t *w, unsigned lo,
                                unsigned hi, int bit)
{
    int32_t sa, sb;
    unsigned mixed = fm_mix(a, b, w, &sa, &sb);
    fm_enc_bit(e, mixed < lo ? lo : mixed > hi ? hi : mixed, bit);
    fm_learn(a, b, w, sa, sb, mixed, bit);
}

/* fm_enc_plain and fm_enc_mixed of the decoder, on a decoder state the caller keeps in
 * a local (fm_dec_residual): the same bits and the same state. */
static inline int fm_dec_plain(stm__rc_dec *d, fm_bit *b)
{
    int bit = fm_dec_bit(d, fm_p12(b));
    fm_update(b, bit);
    return bit;
}

static inline int fm_dec_mixed(stm__rc_dec *d, fm_bit *a, fm_bit *b, int32_t *w, unsigned lo,
                               unsigned hi)
{
    int32_t sa, sb;
    unsigned mixed = fm_mix(a, b, w, &sa, &sb);
    int bit = fm_dec_bit(d, mixed < lo ? lo : mixed > hi ? hi : mixed);
    fm_learn(a, b, w, sa, sb, mixed, bit);
    return bit;
}

/* The level 0..FM_LEVELS-1 of the mean num / den (den >= 1) of |residuals|: 0, under
 * 0.75, 1.75, 3.5, 7.5, above (ctx2.py's q6). */
static unsigned fm_level(uint32_t num, uint32_t den)
{
    /* The thresholds rise, so the level is the number of them the mean reaches (num 0
     * reaches none, den >= 1): compares summed, without the branches of a chain,
     * whose outcome is the data's. */
    return (unsigned)(num != 0) + (4 * num >= 3 * den) + (4 * num >= 7 * den) +
           (2 * num >= 7 * den) + (2 * num >= 15 * den);
}

static int fm_signum(int v)
{
    return (v > 0) - (v < 0);
}

static void fm_tables_init(fm_tables *t)
{
    unsigned k, n;
    for (k = 0; k < 256; k++) {
        int v = (int8_t)(uint8_t)k;
        t->nb[k] = (uint16_t)((unsigned)(v < 0 ? -v : v) + ((unsigned)(fm_signum(v) + 1) << FM_NB_SIGN));
    }
    for (n = 0; n <= STM__ARRAY_MESH_NEIGHBOURS; n++)
        for (k = 0; k <= STM__ARRAY_MESH_NEIGHBOURS * FM_ACT_CAP; k++)
            t->level_nb[n][k] = (uint8_t)fm_level(k, n ? n : 1);
    for (k = 0; k <= 3 * FM_ACT_CAP; k++) {
        t->level_t[0][k] = (uint8_t)fm_level(k, 2);
        t->level_t[1][k] = (uint8_t)fm_level(k, 3);
    }
}

/* The contexts of the value at tuple position p of component c: *cx for the zero flag
 * and the class tree (before the previous-residual part), *sx for the sign.  act is
 * component c's plane of each value's residual clamped to +-FM_ACT_CAP (an escape:
 * FM_ACT_CAP): this frame's for positions before p, the previous frame's at p itself
 * (read only when has_prev), so that one buffer serves; comp_act is component c - 1's
 * plane (this frame's), NULL for c = 0.  nb: the earlier mesh neighbours' positions
 * (count of them), or NULL for the previous tuple (count 1, or 0 at the first); t
 * the pass's lookups. */
static AC_INLINE void fm_contexts(const fm_tables *t, const int8_t *act,
                                  const int8_t *comp_act, size_t p, const uint32_t *nb,
                                  uint32_t count, int has_prev, unsigned *cx, unsigned *sx)
{
    uint32_t packed = 0, k, num, sum;
    int sgn, prev = has_prev ? act[p] : 0, comp = comp_act ? comp_act[p] : 0;
    for (k = 0; k < count; k++) /* nb NULL: the previous tuple (predictors 0-3) */
        packed += t->nb[(uint8_t)act[nb ? (size_t)nb[k] : p - 1]];
    sum = packed & ((1u << FM_NB_SIGN) - 1);
    sgn = (int)(packed >> FM_NB_SIGN) - (int)count;
    num = 2u * (uint32_t)(prev < 0 ? -prev : prev) + (uint32_t)(comp < 0 ? -comp : comp);
    *cx = t->level_nb[count][sum] * FM_LEVELS + t->level_t[comp_act != NULL][num];
    *sx = (unsigned)((fm_signum(sgn) + 1) * 9 + (fm_signum(prev) + 1) * 3 + fm_signum(comp) + 1);
}

/* Codes residual r of a grid block with model 1 (escape: the escape mark instead);
 * *pc is model 0's context, cx and sx from fm_contexts.  The binarisation of model 0:
 * the zero flag and the 6 class-tree bits mixed, the sign and the two mantissa bits
 * counted, the rest direct. */
static void fm_enc_residual(stm__rc_enc *e, stm__array_model1 *m, unsigned *pc, unsigned cx,
                            unsigned sx, uint64_t r, int escape)
{
    fm_bit *row = model1_row(m, *pc * (FM_LEVELS * FM_LEVELS) + cx), *base = m->base[*pc];
    int neg = !escape && (r >> 63);
    uint64_t mag = neg ? (uint64_t)0 - r : r;
    unsigned cls = escape ? ESCAPE_CLASS : mag ? bit_class(mag) : 0, node = 1, b;
    fm_enc_mixed(e, &row[0], &base[0], m->w[0], FM_ZERO_MIN, FM_ZERO_MAX, escape || r != 0);
    if (!escape && r == 0) {
        *pc = 0;
        return;
    }
    fm_enc_plain(e, &m->sign[sx], neg);
    for (b = 6; b-- > 0;) {
        int bit = (int)((cls >> b) & 1u);
        fm_enc_mixed(e, &row[node], &base[node], m->w[node], FM_P_MIN, FM_P_MAX, bit);
        node = 2 * node + (unsigned)bit;
    }
    *pc = next_ctx(0, cls);
    if (escape)
        return;
    if (cls >= 1) {
        int b1 = (int)((mag >> (cls - 1)) & 1u);
        fm_enc_plain(e, &m->mant[cls][0], b1);
        if (cls >= 2) {
            int rest = (int)cls - 2;
            fm_enc_plain(e, &m->mant[cls][1 + b1], (int)((mag >> (cls - 2)) & 1u));
            enc_low_bits(e, mag, rest);
        }
    }
}

/* fm_enc_residual's decoding (the decoder's inner loop): the same bits in the same
 * order, so the same residual and state.  The coder's state is copied to a local for
 * the value, so that it stays in registers: through the pointer, every store to a
 * weight (int32_t, which may alias the state's uint32_t) would make the compiler
 * reload it. */
static uint64_t fm_dec_residual(stm__rc_dec *dec, stm__array_model1 *m, unsigned *pc,
                                unsigned cx, unsigned sx, int *escape)
{
    stm__rc_dec d = *dec;
    fm_bit *row = model1_row(m, *pc * (FM_LEVELS * FM_LEVELS) + cx), *base = m->base[*pc];
    unsigned node = 1, cls, b;
    uint64_t mag;
    int neg;
    *escape = 0;
    if (!fm_dec_mixed(&d, &row[0], &base[0], m->w[0], FM_ZERO_MIN, FM_ZERO_MAX)) {
        *dec = d;
        *pc = 0;
        return 0;
    }
    neg = fm_dec_plain(&d, &m->sign[sx]);
    for (b = 0; b < 6; b++)
        node = 2 * node + (unsigned)fm_dec_mixed(&d, &row[node], &base[node], m->w[node],
                                                 FM_P_MIN, FM_P_MAX);
    cls = node - 64;
    *pc = next_ctx(0, cls);
    if (cls == ESCAPE_CLASS) {
        *dec = d;
        *escape = 1;
        return 0;
    }
    mag = (uint64_t)1 << cls;
    if (cls >= 1) {
        int b1 = fm_dec_plain(&d, &m->mant[cls][0]);
        mag |= (uint64_t)b1 << (cls - 1);
        if (cls >= 2) {
            int rest = (int)cls - 2;
            mag |= (uint64_t)fm_dec_plain(&d, &m->mant[cls][1 + b1]) << (cls - 2);
            if (rest > 32) {
                mag |= (uint64_t)stm__rc_dec_direct_fast(&d, rest - 32) << 32;
                rest = 32;
            }
            if (rest > 0)
                mag |= stm__rc_dec_direct_fast(&d, rest);
        }
    }
    *dec = d;
    return neg ? (uint64_t)0 - mag : mag;
}

/* base plus the neighbours' mean of (a[q] - b[q]), or of (a[q] - base) when b is NULL,
 * in wrapping integers: the differences as signed 64-bit values, their mean in double,
 * summed in a fixed order, so the same numbers on every machine and never an
 * overflow. */
static AC_INLINE uint64_t add_mean_change(uint64_t base, const uint32_t *nb, uint32_t count,
                                          const uint64_t *a, const uint64_t *b, uint32_t C,
                                          uint32_t c)
{
    double acc = 0, mean;
    uint32_t k;
    for (k = 0; k < count; k++) {
        size_t q = (size_t)nb[k] * C + c;
        acc += (double)(int64_t)(a[q] - (b ? b[q] : base));
    }
    mean = acc / (double)count;
    if (mean > 4611686018427387904.0)
        mean = 4611686018427387904.0;
    if (mean < -4611686018427387904.0)
        mean = -4611686018427387904.0;
    return base + (uint64_t)round_half_away(mean);
}

/* base plus the mean over parallelograms (a, b, c) of a[a] + a[c] - a[b] - b[a] - b[c] +
 * b[b] (the change of the parallelogram's prediction since the previous frame), or,
 * when b is NULL, of a[a] + a[c] - a[b] - base (the prediction itself); as above. */
static AC_INLINE uint64_t add_mean_parallelogram(uint64_t base, const uint32_t *pg,
                                                 uint32_t count, const uint64_t *a,
                                                 const uint64_t *b, uint32_t C, uint32_t c)
{
    double acc = 0, mean;
    uint32_t k;
    for (k = 0; k < count; k++) {
        size_t qa = (size_t)pg[3 * k] * C + c, qb = (size_t)pg[3 * k + 1] * C + c,
               qc = (size_t)pg[3 * k + 2] * C + c;
        uint64_t v = a[qa] + a[qc] - a[qb];
        acc += (double)(int64_t)(v - (b ? b[qa] + b[qc] - b[qb] : base));
    }
    mean = acc / (double)count;
    if (mean > 4611686018427387904.0)
        mean = 4611686018427387904.0;
    if (mean < -4611686018427387904.0)
        mean = -4611686018427387904.0;
    return base + (uint64_t)round_half_away(mean);
}

/* A hexahedron's prediction of its last corner: the signed sum of its 7 other corners
 * (+ for those an odd number of edges away, - for the others), exact for a trilinear
 * field, in wrapping integers (exact, no mean); with b, base plus the same sum of the
 * changes a - b. */
static AC_INLINE uint64_t add_solid(uint64_t base, const uint32_t *corners,
                                    const uint64_t *a, const uint64_t *b, uint32_t C,
                                    uint32_t c)
{
    /* corners[0..2] one edge away, [3..5] two, [6] three. */
    uint64_t sum = base;
    unsigned k;
    for (k = 0; k < 7; k++) {
        size_t q = (size_t)corners[k] * C + c;
        uint64_t v = b ? a[q] - b[q] : a[q];
        if (k < 3 || k == 6)
            sum += v;
        else
            sum -= v;
    }
    return sum;
}

/* The prediction of mesh predictor `predictor` at position p of one component's
 * planes: cur this frame's symbols (read at earlier positions only), prv the previous
 * frame's (read only when has_prev), both in position order.  The decoder (run_frame)
 * and the encoder's trials (trial_frame) share it. */
/* The predictors without a mesh (format.md "The block"), of the tuple's symbol `here`
 * in the previous frame (0 without one), the previous tuple's `cur_prev` in this frame
 * and `prev_prev` in the previous frame; `later` is 0 for the frame's first tuple. */
static AC_INLINE uint64_t plain_predict(unsigned predictor, int later, int has_prev,
                                        uint64_t here, uint64_t cur_prev, uint64_t prev_prev)
{
    switch (predictor) {
    case PRED_TUPLE: return later ? cur_prev : 0;
    case PRED_FRAME: return has_prev ? here : (later ? cur_prev : 0);
    case PRED_LORENZO:
        return has_prev ? (later ? here + cur_prev - prev_prev : here) : (later ? cur_prev : 0);
    default: return 0;
    }
}

static AC_INLINE uint64_t mesh_predict(const stm__array_mesh *mesh, unsigned predictor,
                                       size_t p, const uint64_t *cur, const uint64_t *prv,
                                       int has_prev)
{
    const uint32_t *nb = mesh->nb + mesh->nb_start[p];
    const uint32_t *pg = mesh->pg + mesh->pg_start[p];
    uint32_t count = mesh->nb_start[p + 1] - mesh->nb_start[p];
    uint32_t pgs = (mesh->pg_start[p + 1] - mesh->pg_start[p]) / 3;
    int solid = predictor >= PRED_MESH_SOLID && mesh->solid[p] != UINT32_MAX;
    int lorenzo = (predictor == PRED_MESH_LORENZO || predictor == PRED_MESH_SOLID_LORENZO) &&
                  has_prev;
    if (solid)
        return add_solid(lorenzo ? prv[p] : 0, mesh->solid_corners + 7 * (size_t)mesh->solid[p],
                         cur, lorenzo ? prv : NULL, 1, 0);
    if (lorenzo)
        return pgs     ? add_mean_parallelogram(prv[p], pg, pgs, cur, prv, 1, 0)
               : count ? add_mean_change(prv[p], nb, count, cur, prv, 1, 0)
                       : prv[p];
    if (pgs)
        return add_mean_parallelogram(cur[pg[0]], pg, pgs, cur, NULL, 1, 0);
    if (count)
        return add_mean_change(cur[nb[0]], nb, count, cur, NULL, 1, 0);
    return has_prev ? prv[p] : 0;
}

/* Decodes the next frame of the block; has_prev is 0 at the first frame of a chunk (the
 * chunk's prediction starts afresh there).  (The encoder has its own walks over its
 * symbols: estimate_index, estimate_mesh, trial_frame.) */
static void run_frame(pass *ps, int has_prev)
{
    const stm__array_shape *s = ps->s;
    const stm__array_mesh *mesh = mesh_predictor(ps->predictor) ? s->mesh : NULL;
    uint32_t C = s->components, c;
    size_t N = (size_t)s->num_tuples;
    int grid = ps->mode == MODE_GRID;
    uint64_t p;
    for (c = 0; c < C; c++) {
        stm__array_model *m = &ps->model[c];
        uint64_t cur_prev = 0, prev_prev = 0;
        /* Component c's planes (the buffers are component-major: see pass_start). */
        uint64_t *cur = ps->cur + c * N, *prv = ps->prev + c * N;
        int8_t *act = ps->act ? ps->act + c * N : NULL;
        const int8_t *comp_act = act && c ? act - N : NULL;
        for (p = 0; p < s->num_tuples; p++) {
            size_t at = (size_t)p;
            size_t tuple = mesh ? mesh->order[p] : (size_t)p;
            size_t k = tuple * C + c; /* the element in the frame */
            uint64_t pred, sym, bits = 0, res;
            unsigned cx = 0, sx = 0;
            int escape = 0;
            if (mesh) {
                pred = mesh_predict(mesh, ps->predictor, at, cur, prv, has_prev);
            } else {
                uint64_t here = has_prev ? prv[at] : 0;
                pred = plain_predict(ps->predictor, p != 0, has_prev, here, cur_prev, prev_prev);
                prev_prev = here;
            }
            if (ps->model1) {
                /* Model 1's contexts: the earlier mesh neighbours, or the previous
                 * tuple. */
                const uint32_t *nb = mesh ? mesh->nb + mesh->nb_start[p] : NULL;
                uint32_t count = mesh ? mesh->nb_start[p + 1] - mesh->nb_start[p] : p ? 1 : 0;
                fm_contexts(&ps->fm, act, comp_act, at, nb, count, has_prev, &cx, &sx);
            }
            res = ps->model1 ? fm_dec_residual(ps->dec, &ps->model1[c], &ps->ctx[c], cx, sx,
                                               &escape)
                             : dec_residual(ps->dec, m, &ps->ctx[c], grid, &escape);
            if (escape) {
                if (s->dtype == STM_DTYPE_FLOAT64)
                    bits = (uint64_t)stm__rc_dec_direct(ps->dec, 32) << 32;
                bits |= stm__rc_dec_direct(ps->dec, 32);
                sym = (uint64_t)grid_index(bits_to_double(s->dtype, bits), ps->step);
            } else {
                sym = pred + res;
                if (grid) {
                    /* A valid block's indices lie within 2^50; garbage is clamped so
                     * that the product stays finite and defined. */
                    int64_t g = (int64_t)sym;
                    if (g > (int64_t)GRID_MAX || g < -(int64_t)GRID_MAX)
                        g = 0;
                    sym = (uint64_t)g;
                    bits = grid_bits(s->dtype, g, ps->step);
                } else {
                    bits = is_float(s->dtype) ? unorder_float(s->dtype, sym) : sym;
                }
            }
            if (ps->out)
                store_bits(s->dtype, ps->out, k, bits);
            if (ps->model1) {
                int64_t v = (int64_t)res;
                act[at] = (int8_t)(escape || v > FM_ACT_CAP ? FM_ACT_CAP
                                       : v < -FM_ACT_CAP   ? -FM_ACT_CAP
                                                           : v);
            }
            cur_prev = sym;
            cur[at] = sym;
        }
    }
    if (ps->cur != ps->prev) {
        uint64_t *t = ps->prev;
        ps->prev = ps->cur;
        ps->cur = t;
    }
}

static void pass_free(const stm__mem *mem, pass *ps);

/* Fresh models of component c for a chunk. */
static void models_init(pass *ps, uint32_t c)
{
    if (ps->model1)
        model1_init(&ps->model1[c]);
    else
        model_init(&ps->model[c]);
    ps->ctx[c] = 0;
}

/* Buffers of a pass: one frame of symbols, two for a mesh predictor; model 1 and one
 * frame of clamped residuals with `model` 1. */
static stm_status pass_start(pass *ps, const stm__mem *mem, const stm__array_shape *s,
                             unsigned predictor, unsigned model, int mode, double step)
{
    size_t row = (size_t)s->num_tuples * s->components;
    uint32_t c;
    memset(ps, 0, sizeof(*ps));
    ps->s = s;
    ps->predictor = predictor;
    ps->mode = mode;
    ps->step = step;
    ps->prev = (uint64_t *)stm__calloc_array(mem, row ? row : 1, sizeof(uint64_t));
    ps->cur = ps->prev;
    if (ps->prev && mesh_predictor(predictor)) {
        ps->cur = (uint64_t *)stm__calloc_array(mem, row ? row : 1, sizeof(uint64_t));
        if (!ps->cur) {
            stm__free(mem, ps->prev);
            ps->prev = NULL;
        }
    }
    ps->model = (stm__array_model *)stm__alloc_array(mem, s->components, sizeof(stm__array_model));
    if (!ps->prev || !ps->model) {
        if (ps->cur != ps->prev)
            stm__free(mem, ps->cur);
        stm__free(mem, ps->prev);
        stm__free(mem, ps->model);
        memset(ps, 0, sizeof(*ps));
        return STM_ERROR_OUT_OF_MEMORY;
    }
    ps->model_id = model;
    if (model == MODEL_MIXED) {
        ps->model1 = (stm__array_model1 *)stm__calloc_array(mem, s->components,
                                                            sizeof(stm__array_model1));
        ps->act = (int8_t *)stm__calloc_array(mem, row ? row : 1, 1);
        if (!ps->model1 || !ps->act) {
            pass_free(mem, ps);
            return STM_ERROR_OUT_OF_MEMORY;
        }
        fm_tables_init(&ps->fm);
    }
    for (c = 0; c < s->components; c++)
        models_init(ps, c);
    return STM_OK;
}

static void pass_free(const stm__mem *mem, pass *ps)
{
    if (ps->cur != ps->prev)
        stm__free(mem, ps->cur);
    stm__free(mem, ps->prev);
    stm__free(mem, ps->model);
    stm__free(mem, ps->model1);
    stm__free(mem, ps->act);
    memset(ps, 0, sizeof(*ps));
}

/* ---- encoding ---- */

/* The encoder's symbols.  A block is passed over about 14 times (8 predictors
 * estimated, 3 coded with each of 2 models, then decoded), and a grid symbol costs a
 * division, a product and the escape test (symbol()), so the symbols of the frames the
 * choice looks at (at most ESTIMATE_VALUES values, else one frame) are computed once
 * per block and kept in the values' order: 8 bytes per value, 32 MB at most.  Frames
 * after them (a block larger than that, coded once with the chosen predictor) are
 * computed one at a time into two frames of spill.  A grid symbol lies within 2^50,
 * so its bits 62 and 63 are equal (the sign): an escape is marked by flipping bit 62.
 * Exact symbols use all 64 bits, but never escape. */
#define SYM_ESCAPE ((uint64_t)1 << 62)

typedef struct enc_symbols {
    const stm__array_shape *s;
    const void *values;
    int mode;
    double step, bound;
    uint64_t *cache;        /* frames [0, cached) */
    uint32_t cached;
    uint64_t *spill[2];     /* frame f >= cached in spill[f & 1], when allocated */
    uint32_t spill_frame[2];
} enc_symbols;

static inline uint64_t sym_get(uint64_t s, int grid, int *escape)
{
    uint64_t e = grid ? ((s >> 62) ^ (s >> 63)) & 1u : 0;
    *escape = (int)e;
    return s ^ (e << 62);
}

/* count symbols from element `first` of the values into out, escapes marked. */
static void fill_symbols(const enc_symbols *es, size_t first, size_t count, uint64_t *out)
{
    size_t k;
    for (k = 0; k < count; k++) {
        int escape;
        uint64_t g = symbol(es->s, es->values, first + k, es->mode, es->step, es->bound,
                            &escape);
        out[k] = escape ? g ^ SYM_ESCAPE : g;
    }
}

/* Frame f's symbols (row of them, marked). */
static const uint64_t *frame_symbols(enc_symbols *es, uint32_t f)
{
    size_t row = (size_t)es->s->num_tuples * es->s->components;
    unsigned b = f & 1u;
    if (f < es->cached)
        return es->cache + (size_t)f * row;
    if (es->spill_frame[b] != f) {
        fill_symbols(es, (size_t)f * row, row, es->spill[b]);
        es->spill_frame[b] = f;
    }
    return es->spill[b];
}

/* The estimated bits of residual r (the predictor choice's first ranking). */
static inline double residual_cost(uint64_t r)
{
    uint64_t mag = (r >> 63) ? (uint64_t)0 - r : r;
    return r == 0 ? 0.2 : 8.0 + bit_class(mag);
}

/* The estimated cost of predictors 0-3 over the first `frames` frames (cached), added
 * to cost[0..3]: the four in one walk, each summed in the order of its own pass of
 * before (frame, component, tuple), so the same doubles.  The previous frame and the
 * previous tuple are the cached symbols themselves. */
static void estimate_index(enc_symbols *es, uint32_t frames, double *cost)
{
    const stm__array_shape *s = es->s;
    uint32_t C = s->components, c, f;
    size_t N = (size_t)s->num_tuples, p;
    int grid = es->mode == MODE_GRID, escape;
    for (f = 0; f < frames; f++) {
        int has_prev = f % STM__ARRAY_CHUNK_FRAMES != 0;
        const uint64_t *fr = frame_symbols(es, f);
        const uint64_t *pf = has_prev ? frame_symbols(es, f - 1) : fr;
        for (c = 0; c < C; c++) {
            double c0 = cost[0], c1 = cost[1], c2 = cost[2], c3 = cost[3];
            uint64_t cur_prev = 0, prev_prev = 0;
            for (p = 0; p < N; p++) {
                size_t k = p * C + c;
                uint64_t sym = sym_get(fr[k], grid, &escape);
                uint64_t here = has_prev ? sym_get(pf[k], grid, &escape) : 0;
                uint64_t tuple = p ? cur_prev : 0;
                c0 += residual_cost(sym);
                c1 += residual_cost(sym - tuple);
                c2 += residual_cost(sym - (has_prev ? here : tuple));
                c3 += residual_cost(
                    sym - (has_prev ? (p ? here + cur_prev - prev_prev : here) : tuple));
                prev_prev = here;
                cur_prev = sym;
            }
            cost[0] = c0;
            cost[1] = c1;
            cost[2] = c2;
            cost[3] = c3;
        }
    }
}

/* Component c of frame symbols fr in position order (marks dropped). */
static void gather_plane(const stm__array_mesh *mesh, const uint64_t *fr, uint32_t C,
                         uint32_t c, int grid, uint64_t *plane)
{
    size_t p;
    int escape;
    for (p = 0; p < mesh->n; p++)
        plane[p] = sym_get(fr[(size_t)mesh->order[p] * C + c], grid, &escape);
}

/* The same for the mesh predictors 4-7, added to cost[4..7], with two planes of N
 * symbols (cur, prv): one walk in the mesh order, in which predictor 6 is 4 and 7 is
 * 5 wherever a position has no solid, and 5 and 7 are 4 and 6 at a chunk's first
 * frame (mesh_predict). */
static void estimate_mesh(enc_symbols *es, uint32_t frames, uint64_t *cur, uint64_t *prv,
                          double *cost)
{
    const stm__array_shape *s = es->s;
    const stm__array_mesh *mesh = s->mesh;
    uint32_t C = s->components, c, f;
    size_t N = (size_t)s->num_tuples, p;
    int grid = es->mode == MODE_GRID;
    for (f = 0; f < frames; f++) {
        int has_prev = f % STM__ARRAY_CHUNK_FRAMES != 0;
        const uint64_t *fr = frame_symbols(es, f);
        for (c = 0; c < C; c++) {
            double c4 = cost[4], c5 = cost[5], c6 = cost[6], c7 = cost[7];
            gather_plane(mesh, fr, C, c, grid, cur);
            if (has_prev)
                gather_plane(mesh, frame_symbols(es, f - 1), C, c, grid, prv);
            for (p = 0; p < N; p++) {
                const uint32_t *nb = mesh->nb + mesh->nb_start[p];
                const uint32_t *pg = mesh->pg + mesh->pg_start[p];
                uint32_t count = mesh->nb_start[p + 1] - mesh->nb_start[p];
                uint32_t pgs = (mesh->pg_start[p + 1] - mesh->pg_start[p]) / 3;
                uint64_t sym = cur[p], avg, lor, sol, sol_lor;
                avg = pgs     ? add_mean_parallelogram(cur[pg[0]], pg, pgs, cur, NULL, 1, 0)
                      : count ? add_mean_change(cur[nb[0]], nb, count, cur, NULL, 1, 0)
                      : has_prev ? prv[p]
                                 : 0;
                lor = !has_prev ? avg
                      : pgs     ? add_mean_parallelogram(prv[p], pg, pgs, cur, prv, 1, 0)
                      : count   ? add_mean_change(prv[p], nb, count, cur, prv, 1, 0)
                                : prv[p];
                sol = avg;
                sol_lor = lor;
                if (mesh->solid[p] != UINT32_MAX) {
                    const uint32_t *corners = mesh->solid_corners + 7 * (size_t)mesh->solid[p];
                    sol = add_solid(0, corners, cur, NULL, 1, 0);
                    sol_lor = has_prev ? add_solid(prv[p], corners, cur, prv, 1, 0) : sol;
                }
                c4 += residual_cost(sym - avg);
                c5 += residual_cost(sym - lor);
                c6 += residual_cost(sym - sol);
                c7 += residual_cost(sym - sol_lor);
            }
            cost[4] = c4;
            cost[5] = c5;
            cost[6] = c6;
            cost[7] = c7;
        }
    }
}

/* One coding of a block with one predictor and one or both residual models at once:
 * the symbols and the prediction, the same for both, are computed once for both
 * coders. */
typedef struct trial_coder {
    enc_symbols *es;
    unsigned predictor;
    int live[NUM_MODELS];         /* the model is still coded (not given up) */
    stm__rc_enc rc[NUM_MODELS];
    stm__array_model *model;      /* model 0, per component */
    stm__array_model1 *model1;    /* model 1, per component */
    unsigned ctx[NUM_MODELS][STM_ARRAY_MAX_COMPONENTS];
    int8_t *act;                  /* model 1: as pass's */
    fm_tables fm;
    uint64_t *cur, *prv;          /* mesh predictors: one component's planes */
    uint64_t escapes;
} trial_coder;

/* An escape's bits, after its mark. */
static void enc_escape_bits(stm__rc_enc *e, stm_dtype d, uint64_t bits)
{
    if (d == STM_DTYPE_FLOAT64)
        stm__rc_enc_direct(e, (uint32_t)(bits >> 32), 32);
    stm__rc_enc_direct(e, (uint32_t)bits, 32);
}

/* Frame f of a trial: run_frame's encoding, from the symbols of es, for every live
 * model. */
static void trial_frame(trial_coder *t, uint32_t f, int has_prev)
{
    const stm__array_shape *s = t->es->s;
    const stm__array_mesh *mesh = mesh_predictor(t->predictor) ? s->mesh : NULL;
    uint32_t C = s->components, c;
    size_t N = (size_t)s->num_tuples, row = N * C, p;
    int grid = t->es->mode == MODE_GRID, m0 = t->live[MODEL_BASIC], m1 = t->live[MODEL_MIXED];
    const uint64_t *fr = frame_symbols(t->es, f);
    const uint64_t *pf = has_prev ? frame_symbols(t->es, f - 1) : fr;
    for (c = 0; c < C; c++) {
        uint64_t cur_prev = 0, prev_prev = 0;
        int8_t *act = m1 ? t->act + c * N : NULL;
        const int8_t *comp_act = act && c ? act - N : NULL;
        if (mesh) {
            gather_plane(mesh, fr, C, c, grid, t->cur);
            if (has_prev)
                gather_plane(mesh, pf, C, c, grid, t->prv);
        }
        for (p = 0; p < N; p++) {
            size_t k = (mesh ? (size_t)mesh->order[p] : p) * C + c;
            int escape, e2;
            uint64_t sym = sym_get(fr[k], grid, &escape), pred, res;
            if (mesh) {
                pred = mesh_predict(mesh, t->predictor, p, t->cur, t->prv, has_prev);
            } else {
                uint64_t here = has_prev ? sym_get(pf[k], grid, &e2) : 0;
                pred = plain_predict(t->predictor, p != 0, has_prev, here, cur_prev, prev_prev);
                prev_prev = here;
            }
            res = sym - pred;
            if (m0) {
                enc_residual(&t->rc[MODEL_BASIC], &t->model[c], &t->ctx[MODEL_BASIC][c], res,
                             escape);
                if (escape)
                    enc_escape_bits(&t->rc[MODEL_BASIC], s->dtype,
                                    load_bits(s->dtype, t->es->values, (size_t)f * row + k));
            }
            if (m1) {
                unsigned cx, sx;
                int64_t v = (int64_t)res;
                fm_contexts(&t->fm, act, comp_act, p, mesh ? mesh->nb + mesh->nb_start[p] : NULL,
                            mesh ? mesh->nb_start[p + 1] - mesh->nb_start[p] : p ? 1 : 0,
                            has_prev, &cx, &sx);
                fm_enc_residual(&t->rc[MODEL_MIXED], &t->model1[c], &t->ctx[MODEL_MIXED][c], cx,
                                sx, res, escape);
                if (escape)
                    enc_escape_bits(&t->rc[MODEL_MIXED], s->dtype,
                                    load_bits(s->dtype, t->es->values, (size_t)f * row + k));
                act[p] = (int8_t)(escape || v > FM_ACT_CAP ? FM_ACT_CAP
                                  : v < -FM_ACT_CAP        ? -FM_ACT_CAP
                                                           : v);
            }
            t->escapes += (uint64_t)escape;
            cur_prev = sym;
        }
    }
}

/* Codes the block `shape` (its frames from es) with one predictor and each residual
 * model m of the mask `models`, appending model m's block to out[m].  A model whose
 * bytes (out[m]'s, from where it started) reach `limit` is given up at the end of a
 * frame (done[m] 0, out[m] left with a part): the bytes only grow, so it could not
 * have been smaller than a block of `limit` bytes, which is all the caller asks of it
 * (every other block, done[m] 1).  *escapes: the escapes coded. */
static stm_status encode_with(const stm__mem *mem, enc_symbols *es,
                              const stm__array_shape *shape, unsigned predictor,
                              unsigned models, stm__buf **out, size_t limit, int *done,
                              uint64_t *escapes)
{
    uint32_t chunks = (shape->num_frames + STM__ARRAY_CHUNK_FRAMES - 1) / STM__ARRAY_CHUNK_FRAMES;
    uint32_t k, c, f;
    size_t start[NUM_MODELS], table[NUM_MODELS], begin[NUM_MODELS];
    size_t N = (size_t)shape->num_tuples, row = N * shape->components;
    stm_status st = STM_OK;
    unsigned m;
    trial_coder t;
    memset(&t, 0, sizeof(t));
    t.es = es;
    t.predictor = predictor;
    for (m = 0; m < NUM_MODELS; m++) {
        uint8_t header[STM__ARRAY_BLOCK_HEADER];
        done[m] = 0;
        if (!(models & (1u << m)))
            continue;
        t.live[m] = 1;
        memset(header, 0, sizeof(header));
        header[0] = (uint8_t)predictor;
        header[1] = (uint8_t)es->mode;
        stm__put_u16(header + 2, STM__ARRAY_CHUNK_FRAMES);
        header[4] = (uint8_t)m;
        stm__put_f64(header + 8, es->step);
        start[m] = out[m]->size;
        if (!stm__buf_append(out[m], header, sizeof(header)))
            return STM_ERROR_OUT_OF_MEMORY;
        /* The chunks' sizes, filled in as they are coded. */
        table[m] = out[m]->size;
        for (k = 0; k < chunks; k++)
            if (!stm__buf_put_u64(out[m], 0))
                return STM_ERROR_OUT_OF_MEMORY;
    }
    if (t.live[MODEL_BASIC])
        t.model = (stm__array_model *)stm__alloc_array(mem, shape->components,
                                                       sizeof(stm__array_model));
    if (t.live[MODEL_MIXED]) {
        /* calloc: model1_init needs the rows' stamps zeroed. */
        t.model1 = (stm__array_model1 *)stm__calloc_array(mem, shape->components,
                                                          sizeof(stm__array_model1));
        t.act = (int8_t *)stm__calloc_array(mem, row ? row : 1, 1);
        fm_tables_init(&t.fm);
    }
    if (mesh_predictor(predictor)) {
        t.cur = (uint64_t *)stm__calloc_array(mem, N ? N : 1, sizeof(uint64_t));
        t.prv = (uint64_t *)stm__calloc_array(mem, N ? N : 1, sizeof(uint64_t));
    }
    if ((t.live[MODEL_BASIC] && !t.model) || (t.live[MODEL_MIXED] && (!t.model1 || !t.act)) ||
        (mesh_predictor(predictor) && (!t.cur || !t.prv)))
        st = STM_ERROR_OUT_OF_MEMORY;
    for (k = 0; k < chunks && st == STM_OK && (t.live[0] || t.live[1]); k++) {
        uint32_t first = k * STM__ARRAY_CHUNK_FRAMES;
        for (m = 0; m < NUM_MODELS; m++) {
            if (!t.live[m])
                continue;
            for (c = 0; c < shape->components; c++) {
                if (m == MODEL_BASIC)
                    model_init(&t.model[c]);
                else
                    model1_init(&t.model1[c]);
                t.ctx[m][c] = 0;
            }
            begin[m] = out[m]->size;
            stm__rc_enc_init(&t.rc[m], out[m]);
        }
        for (f = first; f < shape->num_frames && f < first + STM__ARRAY_CHUNK_FRAMES; f++) {
            trial_frame(&t, f, f > first);
            for (m = 0; m < NUM_MODELS; m++)
                if (t.live[m] && out[m]->size - start[m] >= limit)
                    t.live[m] = 0;
            if (!t.live[0] && !t.live[1])
                break;
        }
        for (m = 0; m < NUM_MODELS && st == STM_OK; m++) {
            if (!t.live[m])
                continue;
            st = stm__rc_enc_finish(&t.rc[m]);
            if (st == STM_OK)
                stm__put_u64(out[m]->data + table[m] + 8 * (size_t)k,
                             (uint64_t)(out[m]->size - begin[m]));
        }
    }
    for (m = 0; m < NUM_MODELS; m++)
        done[m] = st == STM_OK && t.live[m];
    *escapes = t.escapes;
    stm__free(mem, t.model);
    stm__free(mem, t.model1);
    stm__free(mem, t.act);
    stm__free(mem, t.cur);
    stm__free(mem, t.prv);
    return st;
}

/* The block's values as little-endian bytes, each frame deflated on its own (u32 size,
 * then the stream), so that a reader inflates one frame at a time; replaces the block
 * at `start` of out when that is smaller. */
static stm_status try_deflate(const stm__mem *mem, const stm__array_shape *shape,
                              const void *values, stm__buf *out, size_t start)
{
    size_t es = stm_dtype_size(shape->dtype), row, k;
    size_t coded = out->size - start;
    uint8_t header[STM__ARRAY_BLOCK_HEADER];
    stm__buf z;
    uint8_t *le;
    uint32_t f;
    stm_status st = STM_OK;
    row = (size_t)shape->num_tuples * shape->components;
    le = (uint8_t *)stm__alloc(mem, row * es + 1);
    if (!le)
        return STM_ERROR_OUT_OF_MEMORY;
    stm__buf_init(&z, mem);
    memset(header, 0, sizeof(header));
    header[1] = MODE_DEFLATE;
    if (!stm__buf_append(&z, header, sizeof(header)))
        st = STM_ERROR_OUT_OF_MEMORY;
    for (f = 0; st == STM_OK && f < shape->num_frames && z.size < coded; f++) {
        size_t at;
        for (k = 0; k < row; k++) {
            uint64_t bits = load_bits(shape->dtype, values, (size_t)f * row + k);
            size_t b;
            for (b = 0; b < es; b++)
                le[k * es + b] = (uint8_t)(bits >> (8 * b));
        }
        at = z.size;
        if (!stm__buf_put_u32(&z, 0)) {
            st = STM_ERROR_OUT_OF_MEMORY;
            break;
        }
        st = stm__deflate_all(mem, &z, le, row * es, 6);
        if (st == STM_OK)
            stm__put_u32(z.data + at, (uint32_t)(z.size - at - 4));
    }
    stm__free(mem, le);
    if (st == STM_OK && f == shape->num_frames && z.size < coded) {
        out->size = start;
        if (!stm__buf_append(out, z.data, z.size))
            st = STM_ERROR_OUT_OF_MEMORY;
    }
    stm__buf_free(&z);
    return st;
}

stm_status stm__array_encode(const stm__mem *mem, const stm__array_shape *shape,
                             const void *values, double bound, stm__buf *out,
                             stm__array_figures *fig, char *detail)
{
    return stm__array_encode_models(mem, shape, values, bound, STM__ARRAY_MODELS_ALL, out,
                                    fig, detail);
}

stm_status stm__array_encode_models(const stm__mem *mem, const stm__array_shape *shape,
                                    const void *values, double bound, unsigned models,
                                    stm__buf *out, stm__array_figures *fig, char *detail)
{
    size_t row = (size_t)shape->num_tuples * shape->components, i, start = out->size;
    int mode = (bound > 0 && is_float(shape->dtype)) ? MODE_GRID : MODE_EXACT;
    /* Just under twice the bound, so that rounding the product rarely escapes. */
    double step = mode == MODE_GRID ? 2.0 * bound * (1.0 - 1.0 / 1048576.0) : 0.0;
    double cost[NUM_PREDICTORS];
    unsigned predictor = PRED_NONE, model = MODEL_BASIC, p, k, m;
    enc_symbols es;
    double fit = row ? floor(ESTIMATE_VALUES / (double)row) : 1.0;
    uint32_t f, frames = fit >= shape->num_frames ? shape->num_frames : fit < 1 ? 1 : (uint32_t)fit;
    stm_status st = STM_OK;
    memset(fig, 0, sizeof(*fig));
    /* Model 1 codes grid blocks only; other blocks, and an empty mask, take model 0. */
    if (mode != MODE_GRID || !(models & STM__ARRAY_MODELS_ALL))
        models = STM__ARRAY_MODELS_BASIC;
    /* The symbols of the frames the choice looks at, once (enc_symbols). */
    memset(&es, 0, sizeof(es));
    es.s = shape;
    es.values = values;
    es.mode = mode;
    es.step = step;
    es.bound = bound;
    es.cached = frames;
    es.spill_frame[0] = es.spill_frame[1] = UINT32_MAX;
    es.cache = (uint64_t *)stm__alloc_array(mem, (size_t)frames * row + 1, sizeof(uint64_t));
    if (frames < shape->num_frames) {
        es.spill[0] = (uint64_t *)stm__alloc_array(mem, row + 1, sizeof(uint64_t));
        es.spill[1] = (uint64_t *)stm__alloc_array(mem, row + 1, sizeof(uint64_t));
    }
    if (!es.cache || (frames < shape->num_frames && (!es.spill[0] || !es.spill[1])))
        st = STM_ERROR_OUT_OF_MEMORY;
    else
        fill_symbols(&es, 0, (size_t)frames * row, es.cache);
    /* Every predictor's estimated cost over the first frames of a large block (a quick
     * pass without the range coder), the index predictors in one walk and the mesh
     * predictors in another... */
    for (p = 0; p < NUM_PREDICTORS; p++)
        cost[p] = p < PRED_MESH_AVG ? 0.0 : HUGE_VAL;
    if (st == STM_OK)
        estimate_index(&es, frames, cost);
    if (st == STM_OK && shape->mesh && shape->mesh->n == shape->num_tuples) {
        size_t n = (size_t)shape->num_tuples;
        uint64_t *cur = (uint64_t *)stm__calloc_array(mem, n + 1, sizeof(uint64_t));
        uint64_t *prv = (uint64_t *)stm__calloc_array(mem, n + 1, sizeof(uint64_t));
        if (cur && prv) {
            for (p = PRED_MESH_AVG; p < NUM_PREDICTORS; p++)
                cost[p] = 0.0;
            estimate_mesh(&es, frames, cur, prv, cost);
        } else {
            st = STM_ERROR_OUT_OF_MEMORY;
        }
        stm__free(mem, cur);
        stm__free(mem, prv);
    }
    /* ...then the CHOICE_CODED best of them range coded over those frames, the one of
     * fewest bytes kept: the estimate's ranking missed by up to 20 % (RF of the beam at
     * 1e-3 of its range, bench/prototypes/field_rate).  When those frames are the whole
     * block, the best trial is the block itself. */
    if (st == STM_OK) {
        stm__array_shape prefix = *shape;
        stm__buf trial[NUM_MODELS], best;
        uint64_t escapes = 0, best_escapes = 0;
        int have = 0, done[NUM_MODELS];
        prefix.num_frames = frames;
        for (m = 0; m < NUM_MODELS; m++)
            stm__buf_init(&trial[m], mem);
        stm__buf_init(&best, mem);
        for (k = 0; k < CHOICE_CODED && st == STM_OK; k++) {
            unsigned next = NUM_PREDICTORS;
            stm__buf *outs[NUM_MODELS];
            for (p = 0; p < NUM_PREDICTORS; p++)
                if (cost[p] < HUGE_VAL && (next == NUM_PREDICTORS || cost[p] < cost[next]))
                    next = p;
            if (next == NUM_PREDICTORS)
                break;
            cost[next] = HUGE_VAL;
            /* Each residual model allowed (model 1: grid blocks), coded side by side, and
             * taken in the order model 0, model 1: a block keeps model 0, byte for byte
             * what it was before model 1, unless model 1 is smaller.  A trial can only
             * be kept if it is smaller than the best so far, so one that reaches its
             * size is given up (encode_with). */
            for (m = 0; m < NUM_MODELS; m++) {
                trial[m].size = 0;
                outs[m] = &trial[m];
            }
            st = encode_with(mem, &es, &prefix, next, models, outs, have ? best.size : SIZE_MAX,
                             done, &escapes);
            for (m = 0; m < NUM_MODELS && st == STM_OK; m++) {
                if (done[m] && (!have || trial[m].size < best.size)) {
                    stm__buf swap = best;
                    best = trial[m];
                    trial[m] = swap;
                    best_escapes = escapes;
                    predictor = next;
                    model = m;
                    have = 1;
                }
            }
        }
        if (st == STM_OK && have && frames == shape->num_frames) {
            if (!stm__buf_append(out, best.data, best.size))
                st = STM_ERROR_OUT_OF_MEMORY;
            fig->exact_values = best_escapes;
        } else if (st == STM_OK) {
            stm__buf *outs[NUM_MODELS] = {NULL, NULL};
            outs[model] = out;
            st = encode_with(mem, &es, shape, predictor, 1u << model, outs, SIZE_MAX, done,
                             &fig->exact_values);
        }
        for (m = 0; m < NUM_MODELS; m++)
            stm__buf_free(&trial[m]);
        stm__buf_free(&best);
        /* A mesh-predicted block keeps two frames in the decoder: at most MESH_DENSITY
         * values per byte, or the best other predictor instead. */
        if (st == STM_OK && mesh_predictor(predictor) &&
            (double)row > MESH_DENSITY * (double)(out->size - start - STM__ARRAY_BLOCK_HEADER)) {
            stm__buf *outs[NUM_MODELS] = {NULL, NULL};
            outs[model] = out;
            out->size = start;
            st = encode_with(mem, &es, shape, PRED_LORENZO, 1u << model, outs, SIZE_MAX, done,
                             &fig->exact_values);
        }
    }
    stm__free(mem, es.cache);
    stm__free(mem, es.spill[0]);
    stm__free(mem, es.spill[1]);
    /* Exact blocks: deflated bytes instead when they are smaller. */
    if (st == STM_OK && mode == MODE_EXACT)
        st = try_deflate(mem, shape, values, out, start);
    if (st != STM_OK)
        return stm__fail(detail, st, "out of memory (array block)");

    /* Decode it again, as a reader will, and compare every value. */
    {
        stm__array_cursor cur;
        size_t bytes = row * stm_dtype_size(shape->dtype);
        uint8_t *frame = (uint8_t *)stm__alloc(mem, bytes ? bytes : 1);
        if (!frame)
            return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (array block)");
        st = stm__array_cursor_start(&cur, mem, shape, out->data + start, out->size - start,
                                     detail);
        for (f = 0; st == STM_OK && f < shape->num_frames; f++) {
            st = stm__array_cursor_next(&cur, frame, detail);
            for (i = 0; st == STM_OK && i < row; i++) {
                size_t at = (size_t)f * row + i;
                uint64_t a = load_bits(shape->dtype, values, at);
                uint64_t b = load_bits(shape->dtype, frame, i);
                if (mode == MODE_EXACT) {
                    if (a != b)
                        fig->mismatch = 1;
                } else {
                    double x = bits_to_double(shape->dtype, a);
                    double y = bits_to_double(shape->dtype, b);
                    if (isfinite(x)) {
                        double err = fabs(y - x);
                        if (!(err <= bound))
                            fig->mismatch = 1;
                        if (err > fig->max_error)
                            fig->max_error = err;
                        fig->sse += err * err;
                    } else if (a != b) {
                        fig->mismatch = 1;
                    }
                }
            }
        }
        stm__array_cursor_free(&cur);
        stm__free(mem, frame);
        if (st == STM_ERROR_CORRUPT)
            return stm__fail(detail, STM_ERROR_NUMERIC,
                             "internal error: an array block does not decode");
        return st;
    }
}

/* ---- decoding ---- */

static void start_chunk(stm__array_cursor *c, uint32_t k);

stm_status stm__array_cursor_start(stm__array_cursor *c, const stm__mem *mem,
                                   const stm__array_shape *shape, const uint8_t *block,
                                   size_t size, char *detail)
{
    return stm__array_cursor_open(c, mem, shape, block, size, STM_FORMAT_VERSION_MINOR,
                                  detail);
}

stm_status stm__array_cursor_open(stm__array_cursor *c, const stm__mem *mem,
                                  const stm__array_shape *shape, const uint8_t *block,
                                  size_t size, unsigned format_minor, char *detail)
{
    double values, row;
    pass *ps;
    memset(c, 0, sizeof(*c));
    c->mem = mem;
    c->shape = *shape;
    if (size < STM__ARRAY_BLOCK_HEADER)
        return stm__fail(detail, STM_ERROR_CORRUPT, "an array block is cut short");
    c->predictor = block[0];
    c->mode = block[1];
    c->step = stm__get_f64(block + 8);
    if (c->mode == MODE_DEFLATE) {
        size_t raw = (size_t)shape->num_tuples * shape->components * stm_dtype_size(shape->dtype);
        if (c->predictor || block[2] || block[3] || stm__get_u32(block + 4) || c->step != 0)
            return stm__fail(detail, STM_ERROR_CORRUPT, "an array block's header is invalid");
        c->inflated = (uint8_t *)stm__alloc(mem, raw + 1);
        if (!c->inflated)
            return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (array values)");
        c->deflated.p = block + STM__ARRAY_BLOCK_HEADER;
        c->deflated.left = size - STM__ARRAY_BLOCK_HEADER;
        c->deflated.bad = 0;
        c->deflated_start = c->deflated;
        return STM_OK;
    }
    c->chunk_frames = stm__get_u16(block + 2);
    c->model = block[4];
    /* Model 1: grid blocks of format 1.8 on (said by name: a file of an older version
     * or another model is the likeliest cause). */
    if (c->model == MODEL_MIXED && format_minor < MODEL_MIXED_SINCE)
        return stm__fail(detail, STM_ERROR_CORRUPT,
                         "an array block uses residual model 1 in a format 1.%u file (model 1 "
                         "needs 1.8)", format_minor);
    if (c->model >= NUM_MODELS)
        return stm__fail(detail, STM_ERROR_CORRUPT, "an array block's model %u is unknown",
                         (unsigned)c->model);
    if (c->predictor >= NUM_PREDICTORS || c->mode > MODE_GRID || c->chunk_frames == 0 ||
        block[5] || block[6] || block[7] ||
        (c->model == MODEL_MIXED && c->mode != MODE_GRID) ||
        (c->mode == MODE_GRID ? !(is_float(shape->dtype) && isfinite(c->step) && c->step > 0)
                              : c->step != 0) ||
        (mesh_predictor(c->predictor) &&
         (!shape->mesh || shape->mesh->n != shape->num_tuples)))
        return stm__fail(detail, STM_ERROR_CORRUPT, "an array block's header is invalid");
    row = (double)shape->num_tuples * shape->components;
    values = row * shape->num_frames;
    if (values > 1024.0 * (double)(size - STM__ARRAY_BLOCK_HEADER) + 4096.0 ||
        (mesh_predictor(c->predictor) && !stm__array_mesh_row_fits(size, row)))
        return stm__fail(detail, STM_ERROR_CORRUPT,
                         "an array block of %zu bytes cannot hold %.0f values", size, values);
    /* The chunk table: one u64 size per chunk of chunk_frames frames, the streams
     * filling the rest of the block exactly. */
    {
        uint64_t chunks = ((uint64_t)shape->num_frames + c->chunk_frames - 1) / c->chunk_frames;
        uint64_t left = size - STM__ARRAY_BLOCK_HEADER, total = 0, k;
        if (chunks > left / 8)
            return stm__fail(detail, STM_ERROR_CORRUPT, "an array block's chunk table is cut");
        c->table = block + STM__ARRAY_BLOCK_HEADER;
        c->streams = c->table + 8 * chunks;
        for (k = 0; k < chunks; k++) {
            uint64_t z = stm__get_u64(c->table + 8 * k);
            if (z > left - 8 * chunks - total)
                return stm__fail(detail, STM_ERROR_CORRUPT,
                                 "an array block's chunk sizes exceed it");
            total += z;
        }
        if (total != left - 8 * chunks)
            return stm__fail(detail, STM_ERROR_CORRUPT,
                             "an array block's chunk sizes do not fill it");
    }
    ps = (pass *)stm__alloc(mem, sizeof(pass));
    if (!ps || pass_start(ps, mem, shape, c->predictor, c->model, (int)c->mode, c->step) !=
                   STM_OK) {
        stm__free(mem, ps);
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (array values)");
    }
    c->pass = ps;
    ps->dec = &c->rc;
    start_chunk(c, 0);
    return STM_OK;
}

/* Positions the cursor at the first frame of chunk k: its stream, fresh models. */
static void start_chunk(stm__array_cursor *c, uint32_t k)
{
    pass *ps = (pass *)c->pass;
    const uint8_t *at = c->streams;
    uint32_t j, comp;
    for (j = 0; j < k; j++)
        at += stm__get_u64(c->table + 8 * (size_t)j);
    stm__rc_dec_init(&c->rc, at, (size_t)stm__get_u64(c->table + 8 * (size_t)k));
    for (comp = 0; comp < c->shape.components; comp++)
        models_init(ps, comp);
    c->next_frame = k * c->chunk_frames;
}

stm_status stm__array_cursor_seek(stm__array_cursor *c, uint32_t frame, char *detail)
{
    stm_status st = STM_OK;
    if (frame >= c->shape.num_frames)
        return stm__fail(detail, STM_ERROR_CORRUPT, "internal error: past an array block");
    if (c->inflated) {
        /* Deflated frames: walk their sizes, inflating none. */
        if (frame < c->next_frame) {
            c->deflated = c->deflated_start;
            c->next_frame = 0;
        }
        while (c->next_frame < frame) {
            uint32_t zsize = stm__take_u32(&c->deflated);
            if (!stm__take(&c->deflated, zsize))
                return stm__fail(detail, STM_ERROR_CORRUPT, "an array block does not inflate");
            c->next_frame++;
        }
        return STM_OK;
    }
    /* Another chunk, or back in this one: start the frame's chunk afresh. */
    if (frame < c->next_frame || frame / c->chunk_frames != c->next_frame / c->chunk_frames)
        start_chunk(c, frame / c->chunk_frames);
    while (st == STM_OK && c->next_frame < frame)
        st = stm__array_cursor_next(c, NULL, detail);
    return st;
}

stm_status stm__array_cursor_next(stm__array_cursor *c, void *out, char *detail)
{
    pass *ps = (pass *)c->pass;
    if (c->inflated && c->next_frame < c->shape.num_frames) {
        /* One deflated frame: its size checked against zlib's largest expansion before
         * it is inflated into the frame buffer. */
        size_t es = stm_dtype_size(c->shape.dtype);
        size_t row = (size_t)c->shape.num_tuples * c->shape.components, k;
        uint32_t zsize = stm__take_u32(&c->deflated);
        const uint8_t *z = stm__take(&c->deflated, zsize);
        if (!z || (double)(row * es) > (double)stm__inflate_bound(zsize) ||
            stm__inflate_exact(c->mem, z, zsize, c->inflated, row * es) != STM_OK ||
            (c->next_frame + 1 == c->shape.num_frames && c->deflated.left != 0))
            return stm__fail(detail, STM_ERROR_CORRUPT, "an array block does not inflate");
        for (k = 0; out && k < row; k++) {
            uint64_t bits = 0;
            size_t b;
            for (b = 0; b < es; b++)
                bits |= (uint64_t)c->inflated[k * es + b] << (8 * b);
            store_bits(c->shape.dtype, out, k, bits);
        }
        c->next_frame++;
        return STM_OK;
    }
    if (!ps || c->next_frame >= c->shape.num_frames)
        return stm__fail(detail, STM_ERROR_CORRUPT, "internal error: past an array block");
    if (c->next_frame % c->chunk_frames == 0 && c->next_frame > 0) {
        /* The previous chunk must have ended within its stream. */
        if (stm__rc_dec_overrun(&c->rc))
            return stm__fail(detail, STM_ERROR_CORRUPT, "an array block runs out before its end");
        start_chunk(c, c->next_frame / c->chunk_frames);
    }
    ps->s = &c->shape;
    ps->out = out;
    run_frame(ps, c->next_frame % c->chunk_frames != 0);
    c->next_frame++;
    if (stm__rc_dec_overrun(&c->rc))
        return stm__fail(detail, STM_ERROR_CORRUPT, "an array block runs out before its end");
    return STM_OK;
}

void stm__array_cursor_free(stm__array_cursor *c)
{
    stm__free(c->mem, c->inflated);
    c->inflated = NULL;
    if (c->pass) {
        pass_free(c->mem, (pass *)c->pass);
        stm__free(c->mem, c->pass);
    }
    c->pass = NULL;
}
