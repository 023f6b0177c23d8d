/*
 * conn_order.c - CONN encoding 4: encoding 3's traversal stream, then the permutations
 * back to the input cell order, rotations and vertex ids (docs/connectivity.md,
 * "Encoding 4 (order-keeping traversal)").
 *
 * The encoder and the decoder run one routine (co_run) that codes or decodes each
 * decision through co_bit / co_int, so that both sides walk the same states: every list
 * is built from what the decoder knows (the traversal cells, their traversal positions,
 * the cells placed so far and the ids decoded so far), never from the input order.
 */
#include "coding/conn_order.h"

#include "coding/conn_traversal.h"
#include "coding/range_coder.h"

#include <math.h>

#define CO_NONE 0xFFFFFFFFu
#define CO_MULTI 0xFFFFFFFEu /* an edge of more than one other cell: scan it */
#define CO_UNSET 0xFFFFFFFDu /* (co_edges) an edge not scanned yet */
#define CO_PLACED 0xFFFFFFFFu /* stamp of a placed cell: above every stamp value */
#define CO_NCAND 16  /* candidate cells per input cell */
#define CO_RECENT 8  /* recently placed cells whose edges give candidates */
#define CO_SCAN 64   /* incidence entries scanned per vertex */
#define CO_NBASE 8   /* bases of a ranked or based value */
#define CO_NNB 32    /* coded neighbours collected for a vertex's bases */
#define CO_NTYP 13   /* candidate types: E 0..8, V 9..11, T 12; 13 = a miss (X) */
#define CO_NROT 16   /* rotation contexts: nnew 0..3, or 4 + 4 e + nnew across an edge */
#define CO_HEADER 5  /* mode byte, u32 length of the encoding-3 part */

/* ---- The set of unused values 0..n-1 ---------------------------------------------- */

/* A bitmap of the unused values, 64 to a word, and a Fenwick tree of the words' counts:
 * removing a value is a bit and O(log(n / 64)) counts, a rank or a select the same plus
 * one word; 1/8 + 1/16 byte per value where a tree over the values took 4. */
typedef struct co_fen {
    uint32_t n, left;  /* values, unused values */
    uint32_t nw, top;  /* words; the largest power of two <= nw (0 when nw == 0) */
    uint64_t *w;       /* bit i % 64 of w[i / 64]: value i is unused */
    uint32_t *t;       /* t[1..nw], the Fenwick tree of the words' bit counts */
} co_fen;

/* (SWAR: __builtin_popcountll is a libgcc call on baseline x86-64.) */
static unsigned co_popcount(uint64_t x)
{
    x = x - ((x >> 1) & 0x5555555555555555u);
    x = (x & 0x3333333333333333u) + ((x >> 2) & 0x3333333333333333u);
    x = (x + (x >> 4)) & 0x0F0F0F0F0F0F0F0Fu;
    return (unsigned)((x * 0x0101010101010101u) >> 56);
}

static unsigned co_ctz(uint64_t x) /* x != 0 */
{
#if defined(__GNUC__) || defined(__clang__)
    return (unsigned)__builtin_ctzll(x);
#else
    unsigned i = 0;
    while (!(x & 1u)) {
        x >>= 1;
        i++;
    }
    return i;
#endif
}

/* One block: the words, then the tree (nw + 1 counts). */
static int co_fen_init(const stm__mem *mem, co_fen *f, uint32_t n)
{
    uint32_t i;
    f->n = f->left = n;
    f->nw = (n + 63) / 64;
    f->w = (uint64_t *)stm__alloc_array(mem, (size_t)f->nw + (f->nw + 2) / 2 + 1,
                                        sizeof(uint64_t));
    if (!f->w)
        return 0;
    f->t = (uint32_t *)(void *)(f->w + f->nw);
    for (i = 0; i < f->nw; i++)
        f->w[i] = ~(uint64_t)0;
    if (n % 64)
        f->w[f->nw - 1] = ((uint64_t)1 << (n % 64)) - 1;
    f->t[0] = 0;
    for (i = 1; i <= f->nw; i++)
        f->t[i] = co_popcount(f->w[i - 1]);
    for (i = 1; i <= f->nw; i++) {
        uint32_t j = i + (i & (0u - i));
        if (j <= f->nw)
            f->t[j] += f->t[i];
    }
    for (f->top = 1; f->top <= f->nw / 2; f->top <<= 1) {
    }
    if (f->nw == 0)
        f->top = 0;
    return 1;
}

static void co_fen_free(const stm__mem *mem, co_fen *f)
{
    stm__free(mem, f->w);
    f->w = NULL;
    f->t = NULL;
}

/* Unused values below x (x <= n). */
static uint32_t co_fen_rank(const co_fen *f, uint32_t x)
{
    uint32_t s = 0, k = x / 64;
    if (x % 64)
        s = co_popcount(f->w[k] & (((uint64_t)1 << (x % 64)) - 1));
    for (; k > 0; k &= k - 1)
        s += f->t[k];
    return s;
}

/* x, unused, becomes used. */
static void co_fen_remove(co_fen *f, uint32_t x)
{
    uint32_t i;
    f->w[x / 64] &= ~((uint64_t)1 << (x % 64));
    for (i = x / 64 + 1; i <= f->nw; i += i & (0u - i))
        f->t[i]--;
    f->left--;
}

/* The unused value of rank k (k < left). */
static uint32_t co_fen_select(const co_fen *f, uint32_t k)
{
    uint32_t pos = 0, rem = k, step;
    uint64_t w;
    unsigned c;
    for (step = f->top; step; step >>= 1)
        if (pos + step <= f->nw && f->t[pos + step] <= rem) {
            pos += step;
            rem -= f->t[pos];
        }
    /* The word pos holds it, as its unused value of rank rem (< its count). */
    w = f->w[pos];
    c = co_popcount(w & 0xFFFFFFFFu);
    if (rem >= c) {
        rem -= c;
        w >>= 32;
        pos = 2 * pos + 1;
    } else {
        w &= 0xFFFFFFFFu;
        pos = 2 * pos;
    }
    for (; rem > 0; rem--)
        w &= w - 1;
    return 32 * pos + co_ctz(w);
}

/* ---- Coding or decoding one decision ------------------------------------------------ */

/* The range decoder's state is held here by value: co_run_dec keeps it in a local co_io
 * with everything it calls inlined, so that the compiler keeps it in registers (through
 * a pointer, or once its address escaped to a call, every bit stored and reloaded the
 * range and the code: every store to a uint32_t array might have changed them). */
typedef struct co_io {
    int enc;
    stm__rc_enc *e;
    stm__rc_dec d;
} co_io;

/* The decoders' inner loops call it everywhere: always inlined (a call each was 5 % of the
 * decode). */
#if defined(__GNUC__) || defined(__clang__)
#define CO_INLINE __attribute__((always_inline)) inline
#else
#define CO_INLINE inline
#endif

static CO_INLINE int co_bit(co_io *io, stm__rc_prob *p, int bit)
{
    if (io->enc) {
        stm__rc_enc_bit(io->e, p, bit);
        return bit != 0;
    }
    return stm__rc_dec_bit_fast(&io->d, p);
}

static int32_t co_int(co_io *io, stm__int_model *m, unsigned ctx, int32_t v)
{
    if (io->enc) {
        stm__rc_enc_int(io->e, m, ctx, v);
        return v;
    }
    return stm__rc_dec_int_fast(&io->d, m, ctx); /* (inline: stm__rc_dec_int is a call) */
}

/* Truncated unary k in [0, n-1] (n >= 1): for i = 0 .. n-2, bit(ctx[min(i, nctx-1)]) =
 * k > i, stopping after the first 0. */
static uint32_t co_unary(co_io *io, stm__rc_prob *ctx, uint32_t nctx, uint32_t k, uint32_t n)
{
    uint32_t i;
    for (i = 0; i + 1 < n; i++)
        if (!co_bit(io, &ctx[i < nctx ? i : nctx - 1], k > i))
            break;
    return i;
}

static double co_bit_cost(stm__rc_prob p, int bit)
{
    double q = (double)p / 4096.0;
    return -log2(bit ? 1.0 - q : q);
}

static double co_unary_cost(const stm__rc_prob *ctx, uint32_t nctx, uint32_t k, uint32_t n)
{
    double c = 0;
    uint32_t i;
    for (i = 0; i + 1 < n; i++) {
        c += co_bit_cost(ctx[i < nctx ? i : nctx - 1], k > i);
        if (k == i)
            break;
    }
    return c;
}

/* d wrapped modulo n into [-h, n-1-h], h = floor((n-1)/2). */
static int32_t co_wrap(int64_t d, uint32_t n)
{
    int64_t h = ((int64_t)n - 1) / 2;
    d %= (int64_t)n;
    if (d < 0)
        d += n;
    if (d > (int64_t)n - 1 - h)
        d -= n;
    return (int32_t)d;
}

static uint32_t co_unwrap(int64_t base, int32_t d, uint32_t n)
{
    int64_t v = (base + d) % (int64_t)n;
    return (uint32_t)(v < 0 ? v + n : v);
}

/* A value given by the choice of a base and a difference. */
typedef struct co_based_model {
    stm__rc_prob succ;
    stm__rc_prob k[CO_NBASE - 1];
    stm__int_model d;
} co_based_model;

static void co_based_init(co_based_model *m)
{
    m->succ = STM__RC_PROB_INIT;
    stm__rc_prob_init(m->k, CO_NBASE - 1);
    stm__int_model_init(&m->d);
}

/* The encoder's base (first cheapest) for the difference function diff. */
static uint32_t co_pick(const co_based_model *m, const int64_t *dv, uint32_t nb)
{
    uint32_t i, best = 0;
    double bc = 0;
    for (i = 0; i < nb; i++) {
        double c = stm__int_model_cost(&m->d, 0, (int32_t)dv[i]) +
                   co_unary_cost(m->k, CO_NBASE - 1, i, nb);
        if (i == 0 || c < bc) {
            bc = c;
            best = i;
        }
    }
    return best;
}

/* A value of f (unused): the base (truncated unary over nb >= 1 bases) and the difference
 * of ranks among the unused values, wrapped modulo their number.  *x is the value (given
 * when encoding).  0 when no value is left (corrupt).  The value is not removed from f.
 * (The vertex ids' model first codes a bit "not the smallest unused value": co_vertex_id.) */
static int co_ranked(co_io *io, co_based_model *m, const co_fen *f, const uint32_t *bases,
                     uint32_t nb, uint32_t *x)
{
    uint32_t n = f->left, bi = 0, i;
    int32_t d = 0;
    if (n == 0)
        return 0;
    if (io->enc) {
        int64_t dv[CO_NBASE];
        uint32_t rx = co_fen_rank(f, *x);
        for (i = 0; i < nb; i++)
            dv[i] = co_wrap((int64_t)rx - co_fen_rank(f, bases[i]), n);
        bi = co_pick(m, dv, nb);
        d = (int32_t)dv[bi];
    }
    bi = co_unary(io, m->k, CO_NBASE - 1, bi, nb);
    d = co_int(io, &m->d, 0, d);
    if (!io->enc)
        *x = co_fen_select(f, co_unwrap(co_fen_rank(f, bases[bi]), d, n));
    return 1;
}

/* A value in [0, n): the base and the difference wrapped modulo n. */
static void co_based(co_io *io, co_based_model *m, const uint32_t *bases, uint32_t nb,
                     uint32_t n, uint32_t *x)
{
    uint32_t bi = 0, i;
    int32_t d = 0;
    if (io->enc) {
        int64_t dv[CO_NBASE];
        for (i = 0; i < nb; i++)
            dv[i] = co_wrap((int64_t)*x - bases[i], n);
        bi = co_pick(m, dv, nb);
        d = (int32_t)dv[bi];
    }
    bi = co_unary(io, m->k, CO_NBASE - 1, bi, nb);
    d = co_int(io, &m->d, 0, d);
    if (!io->enc)
        *x = co_unwrap(bases[bi], d, n);
}

/* Appends v to the list of distinct values b (at most CO_NBASE). */
static void co_add_base(uint32_t *b, uint32_t *nb, uint32_t v)
{
    uint32_t i;
    if (*nb >= CO_NBASE)
        return;
    for (i = 0; i < *nb; i++)
        if (b[i] == v)
            return;
    b[(*nb)++] = v;
}

/* ---- The state both sides share --------------------------------------------------- */

/* What both sides keep per traversal vertex, side by side: the lists read two or three
 * of them for the same vertex (the rotation and the new corners: inid and unpl; a
 * vertex's bases: vstamp, inid and lastc), so one cache line serves where four arrays
 * took up to four. */
typedef struct co_vert {
    uint32_t inid;   /* the input id, CO_NONE until coded */
    uint32_t unpl;   /* its incidence entries of unplaced cells */
    uint32_t lastc;  /* when its id was coded */
    uint32_t vstamp; /* vstampv: already met by the bases being gathered */
} co_vert;

typedef struct co_state {
    size_t nc;          /* T */
    uint32_t limit;     /* L = min(V, 3T): every id is below it */
    int mode;           /* 0: a missed cell as a ranked position; 1: by a seen corner */
    const uint32_t *q;  /* the traversal cells (traversal ids), 3 T */
    uint32_t *istart;   /* incidence of traversal vertices (L + 1), in traversal order */
    uint32_t *icell;    /* 3 T */
    uint32_t *epart;    /* 3 T: the one other cell the scan of edge i of cell t finds
                         * (CO_NONE: none; CO_MULTI: more, scan it when needed) */
    uint8_t *rot;       /* T: placed cell t's input corner j is q[t][(j + rot) % 3] */
    uint32_t *stamp;    /* T: CO_PLACED once placed, else stampv when already in the list
                         * being made (so stamp >= stampv: placed or listed) */
    uint32_t stampv;
    co_vert *vx;        /* L */
    uint32_t *inv;      /* L: the traversal vertex of an input id, CO_NONE if none */
    uint32_t vstampv;
    co_fen ft, fv;      /* unplaced traversal positions; unused input ids */
    uint32_t recent[CO_RECENT], nrecent, nxt_t, step, prev_id, max_id;
    /* The edges of the recent cells, scanned once when the cell is placed: edge e (input
     * corners e, e + 1) of recent[j] is redge[(rhead + j) % CO_RECENT][e]; bit 3 j + e of
     * rlive is clear once it can give no candidate any more (its one other cell placed,
     * none, or an end with no unplaced cell left: all final). */
    struct {
        uint32_t d;    /* the one other cell the scan finds; CO_MULTI: more, scan it */
        uint32_t u, v; /* the edge */
    } redge[CO_RECENT][3];
    uint32_t rhead, rlive;
    uint32_t min_id;    /* no id below it is unused: the smallest of Sv is at or after it */
    unsigned prevt;
    stm__rc_prob cand[CO_NTYP][CO_NTYP + 1];
    stm__rc_prob seen[4];
    stm__rc_prob cidx[CO_SCAN - 1];
    stm__rc_prob rot_nz[CO_NROT], rot_two[CO_NROT];
    co_based_model cellx, cellm, vid;
} co_state;

static void co_free(const stm__mem *mem, co_state *s)
{
    stm__free(mem, s->istart);
    stm__free(mem, s->icell);
    stm__free(mem, s->epart);
    stm__free(mem, s->rot);
    stm__free(mem, s->stamp);
    stm__free(mem, s->vx);
    stm__free(mem, s->inv);
    co_fen_free(mem, &s->ft);
    co_fen_free(mem, &s->fv);
    memset(s, 0, sizeof(*s));
}

static const uint8_t co_mod3[6] = {0, 1, 2, 0, 1, 2};

static int co_has(const uint32_t *t, uint32_t v)
{
    return t[0] == v || t[1] == v || t[2] == v;
}

/* The first incidence entries (CO_SCAN) of whichever of u, v has fewer (u on a tie). */
static void co_edge_range(const co_state *s, uint32_t u, uint32_t v, uint32_t *lo, uint32_t *hi)
{
    uint32_t w = s->istart[u + 1] - s->istart[u] <= s->istart[v + 1] - s->istart[v] ? u : v;
    *lo = s->istart[w];
    *hi = s->istart[w + 1];
    if (*hi - *lo > CO_SCAN)
        *hi = *lo + CO_SCAN;
}

/* The cells other than t that the scan of edge (u, v) finds: CO_NONE, one, or CO_MULTI.
 * The candidates of the edge are those of them not placed, so a single one needs no scan
 * per cell (the same list: the stream does not depend on this shortcut).  A cell of the
 * scanned vertex's list holds that vertex, so only the other end is looked for. */
static uint32_t co_edge_scan(const co_state *s, uint32_t t, uint32_t u, uint32_t v)
{
    uint32_t lo, hi, i, found = CO_NONE, o;
    if (u == v)
        return CO_NONE;
    co_edge_range(s, u, v, &lo, &hi); /* the list of u or v, as below */
    o = s->istart[u + 1] - s->istart[u] <= s->istart[v + 1] - s->istart[v] ? v : u;
    for (i = lo; i < hi; i++) {
        const uint32_t d = s->icell[i], *c = s->q + 3 * (size_t)d;
        if (((c[0] == o) | (c[1] == o) | (c[2] == o)) && d != t && d != found) {
            if (found != CO_NONE)
                return CO_MULTI;
            found = d;
        }
    }
    return found;
}

/* epart of every edge: the scans of co_edge_scan, in traversal order (neighbours are
 * near in t and in the ids, so the lists and cells read are mostly in cache).  When
 * neither end has more than CO_SCAN entries the scans see every cell of the edge, so a
 * single other cell d means the edge's cells are t and d: d's scans of that edge find t,
 * set without scanning. */
static void co_edges(co_state *s)
{
    const uint32_t *q = s->q;
    size_t t, k;
    unsigned i, j;
    for (k = 0; k < 3 * s->nc; k++)
        s->epart[k] = CO_UNSET;
    for (t = 0; t < s->nc; t++)
        for (i = 0; i < 3; i++) {
            const uint32_t u = q[3 * t + i], v = q[3 * t + co_mod3[i + 1]];
            uint32_t d;
            if (s->epart[3 * t + i] != CO_UNSET)
                continue;
            d = s->epart[3 * t + i] = co_edge_scan(s, (uint32_t)t, u, v);
            if (d == CO_NONE || d == CO_MULTI || s->istart[u + 1] - s->istart[u] > CO_SCAN ||
                s->istart[v + 1] - s->istart[v] > CO_SCAN)
                continue;
            for (j = 0; j < 3; j++) {
                const uint32_t a = q[3 * (size_t)d + j], b = q[3 * (size_t)d + co_mod3[j + 1]];
                if (((a == u && b == v) || (a == v && b == u)) &&
                    s->epart[3 * (size_t)d + j] == CO_UNSET)
                    s->epart[3 * (size_t)d + j] = (uint32_t)t;
            }
        }
}

/* Allocates and resets everything for one pass over the T traversal cells q. */
static int co_init(const stm__mem *mem, co_state *s, const uint32_t *q, size_t nc,
                   uint32_t limit, int mode)
{
    size_t k, i;
    memset(s, 0, sizeof(*s));
    s->nc = nc;
    s->limit = limit;
    s->mode = mode;
    s->q = q;
    s->istart = (uint32_t *)stm__calloc_array(mem, (size_t)limit + 2, sizeof(uint32_t));
    s->icell = (uint32_t *)stm__alloc_array(mem, 3 * nc + 1, sizeof(uint32_t));
    s->epart = (uint32_t *)stm__alloc_array(mem, 3 * nc + 1, sizeof(uint32_t));
    s->rot = (uint8_t *)stm__calloc_array(mem, nc + 1, 1);
    s->stamp = (uint32_t *)stm__calloc_array(mem, nc + 1, sizeof(uint32_t));
    s->vx = (co_vert *)stm__alloc_array(mem, (size_t)limit + 1, sizeof(co_vert));
    s->inv = (uint32_t *)stm__alloc_array(mem, (size_t)limit + 1, sizeof(uint32_t));
    if (!s->istart || !s->icell || !s->epart || !s->rot || !s->stamp || !s->vx || !s->inv ||
        !co_fen_init(mem, &s->ft, (uint32_t)nc) || !co_fen_init(mem, &s->fv, limit))
        return 0;
    for (k = 0; k < 3 * nc; k++)
        s->istart[q[k] + 2]++;
    for (k = 0; k < limit; k++) {
        s->vx[k].unpl = s->istart[k + 2];
        s->istart[k + 2] += s->istart[k + 1];
    }
    for (i = 0; i < nc; i++)
        for (k = 0; k < 3; k++)
            s->icell[s->istart[q[3 * i + k] + 1]++] = (uint32_t)i;
    co_edges(s);
    for (k = 0; k < limit; k++) {
        s->vx[k].inid = CO_NONE;
        s->vx[k].lastc = 0;
        s->vx[k].vstamp = 0;
        s->inv[k] = CO_NONE;
    }
    s->prevt = CO_NTYP;
    stm__rc_prob_init(&s->cand[0][0], sizeof(s->cand) / sizeof(stm__rc_prob));
    stm__rc_prob_init(s->seen, 4);
    stm__rc_prob_init(s->cidx, CO_SCAN - 1);
    stm__rc_prob_init(s->rot_nz, CO_NROT);
    stm__rc_prob_init(s->rot_two, CO_NROT);
    co_based_init(&s->cellx);
    co_based_init(&s->cellm);
    co_based_init(&s->vid);
    return 1;
}

/* The candidate that was the cell: its type and, for an edge candidate, the edge. */
typedef struct co_hit {
    uint32_t n;    /* candidates coded so far */
    uint32_t cell, u, v;
    unsigned typ;
} co_hit;

/* Codes (or decodes) whether candidate d of type typ is the cell (*t when encoding):
 * 1 on a hit, filling h.  A candidate that is not the cell is stamped, so that it is
 * not offered again in this list.  Always inlined: co_find calls it for each of up to
 * 16 candidates per cell, and the call was 5 % of the connectivity decode (inlined, it
 * decoded 1.02-1.04x faster). */
static CO_INLINE int co_try(co_state *s, co_io *io, co_hit *h, uint32_t t, uint32_t d, unsigned typ,
                  uint32_t u, uint32_t v)
{
    h->n++;
    if (co_bit(io, &s->cand[typ][s->prevt], io->enc ? d != t : 1)) {
        s->stamp[d] = s->stampv;
        return 0;
    }
    h->cell = d;
    h->typ = typ;
    h->u = u;
    h->v = v;
    return 1;
}

/* The candidates: the unplaced cells across the edges of the recent cells (in their
 * input rotation), around the distinct corners of the last one, then the first unplaced
 * cell in traversal order; at most CO_NCAND, each once.  They are generated in this
 * order and each is coded as soon as it is known (one bit: is it the cell?), so the list
 * stops at the hit: the bits are those of the whole list coded in order, the rest of
 * the list is never needed.  Returns 1 on a hit (h says which), 0 when every candidate
 * answered no or there was none. */
static int co_find(co_state *s, co_io *io, uint32_t t, co_hit *h)
{
    uint32_t j, i;
    h->n = 0;
    s->stampv++;
    {
        uint32_t live = s->rlive;
        while (live && h->n < CO_NCAND) { /* the edges of recent[j], e = 0, 1, 2, in order */
            const unsigned b = co_ctz(live), rj = b / 3, re = b % 3;
            const unsigned typ = (rj < 2 ? rj : 2) * 3 + re, slot = (s->rhead + rj) % CO_RECENT;
            const uint32_t d1 = s->redge[slot][re].d, u = s->redge[slot][re].u,
                           v = s->redge[slot][re].v;
            uint32_t lo, hi;
            live &= live - 1;
            if (d1 != CO_MULTI) {
                const uint32_t sd = s->stamp[d1];
                if (sd == CO_PLACED)
                    s->rlive &= ~(1u << b);
                else if (sd != s->stampv && co_try(s, io, h, t, d1, typ, u, v))
                    return 1;
                continue;
            }
            if (!s->vx[u].unpl || !s->vx[v].unpl) {
                s->rlive &= ~(1u << b);
                continue;
            }
            co_edge_range(s, u, v, &lo, &hi);
            for (i = lo; i < hi && h->n < CO_NCAND; i++) {
                uint32_t d = s->icell[i];
                if (s->stamp[d] >= s->stampv || !co_has(s->q + 3 * (size_t)d, u) || !co_has(s->q + 3 * (size_t)d, v))
                    continue;
                if (co_try(s, io, h, t, d, typ, u, v))
                    return 1;
            }
        }
    }
    if (s->nrecent && h->n < CO_NCAND) {
        const uint32_t r = s->recent[0], *qr = s->q + 3 * (size_t)r;
        const unsigned rr = s->rot[r];
        uint32_t x[3], ci = 0;
        for (j = 0; j < 3; j++) {
            uint32_t v = qr[co_mod3[j + rr]], lo, hi, left;
            x[j] = v;
            if ((j >= 1 && x[0] == v) || (j == 2 && x[1] == v))
                continue; /* a repeated corner */
            if (s->vx[v].unpl) {
                uint32_t lst[CO_SCAN], n = 0, prev = CO_NONE, k;
                lo = s->istart[v];
                hi = s->istart[v + 1];
                if (hi - lo > CO_SCAN)
                    hi = lo + CO_SCAN;
                /* The cells neither placed nor listed, in list order, gathered without a
                 * branch per entry (placed or not is unpredictable), then tried in that
                 * order: the same candidates as trying each when met, since a try only
                 * stamps its own cell, whose other entries are adjacent to it (co_init
                 * lists cell by cell): prev drops them.  (unpl[v] entries in all are of
                 * unplaced cells: none after them.) */
                for (i = lo, left = s->vx[v].unpl; i < hi && left; i++) {
                    const uint32_t d = s->icell[i], sd = s->stamp[d];
                    const uint32_t live = sd != CO_PLACED,
                                   take = live & (sd != s->stampv) & (d != prev);
                    left -= live;
                    lst[n] = d;
                    n += take;
                    prev = take ? d : prev;
                }
                for (k = 0; k < n && h->n < CO_NCAND; k++)
                    if (co_try(s, io, h, t, lst[k], 9 + ci, CO_NONE, CO_NONE))
                        return 1;
            }
            ci++;
        }
    }
    while (s->nxt_t < s->nc && s->stamp[s->nxt_t] == CO_PLACED)
        s->nxt_t++;
    if (s->nxt_t < s->nc && h->n < CO_NCAND && s->stamp[s->nxt_t] != s->stampv &&
        co_try(s, io, h, t, s->nxt_t, 12, CO_NONE, CO_NONE))
        return 1;
    return 0;
}

/* The smallest input id among the coded corners of cell d, CO_NONE if none. */
static uint32_t co_min_seen(const co_state *s, uint32_t d)
{
    uint32_t k, m = CO_NONE;
    for (k = 0; k < 3; k++) {
        uint32_t id = s->vx[s->q[3 * (size_t)d + k]].inid;
        if (id != CO_NONE && id < m)
            m = id;
    }
    return m;
}

/* Mode 1's list: the unplaced cells among the first CO_SCAN incidence entries of
 * vertex tv (traversal order) whose smallest coded corner is s0. */
static uint32_t co_seen_list(co_state *s, uint32_t tv, uint32_t s0, uint32_t *lst)
{
    uint32_t lo = s->istart[tv], hi = s->istart[tv + 1], i, n = 0, left;
    if (hi - lo > CO_SCAN)
        hi = lo + CO_SCAN;
    s->stampv++;
    /* (tv has unpl[tv] entries of unplaced cells in all: none after them) */
    for (i = lo, left = s->vx[tv].unpl; i < hi && left; i++) {
        const uint32_t d = s->icell[i], sd = s->stamp[d];
        if (sd == CO_PLACED)
            continue;
        left--;
        if (sd == s->stampv) /* listed */
            continue;
        s->stamp[d] = s->stampv;
        if (co_min_seen(s, d) == s0)
            lst[n++] = d;
    }
    return n;
}

/* Which traversal cell comes next, when the candidates missed it.  *t is given when
 * encoding.  0 when corrupt. */
static int co_missed(co_state *s, co_io *io, uint32_t *t)
{
    uint32_t bases[CO_NBASE], nb = 0, j, lst[CO_SCAN];
    if (s->mode == 1) {
        uint32_t s0 = CO_NONE, n = 0, k = 0, tv = CO_NONE;
        int no_seen = 1;
        if (io->enc) {
            s0 = co_min_seen(s, *t);
            if (s0 != CO_NONE) {
                n = co_seen_list(s, s->inv[s0], s0, lst);
                for (k = 0; k < n && lst[k] != *t; k++) {
                }
                no_seen = k == n;
            }
        }
        no_seen = co_bit(io, &s->seen[s->prevt < 9 ? 0 : s->prevt < 12 ? 1 : s->prevt - 10],
                         no_seen);
        if (!no_seen) {
            for (j = 0; j < s->nrecent && j < 4; j++)
                co_add_base(bases, &nb, co_min_seen(s, s->recent[j]));
            if (!nb)
                bases[nb++] = 0;
            co_based(io, &s->cellm, bases, nb, s->limit, &s0);
            if (!io->enc) {
                tv = s->inv[s0];
                if (tv == CO_NONE)
                    return 0;
                n = co_seen_list(s, tv, s0, lst);
                if (!n)
                    return 0;
            }
            k = co_unary(io, s->cidx, CO_SCAN - 1, k, n);
            *t = lst[k];
            return 1;
        }
    }
    for (j = 0; j < s->nrecent && j < 4; j++)
        co_add_base(bases, &nb, s->recent[j]);
    if (!nb)
        bases[nb++] = 0;
    return co_ranked(io, &s->cellx, &s->ft, bases, nb, t);
}

/* The bases of vertex v's input id: the previous id, the largest so far, then the ids
 * of v's coded neighbours (among its first CO_SCAN incidence entries), most recently
 * coded first. */
static uint32_t co_vertex_bases(co_state *s, uint32_t v, uint32_t *bases)
{
    /* The neighbours' (lastc, inid) are collected in scan order without a branch on
     * each corner (met or not, coded or not: a misprediction in three), then sorted by
     * lastc, most recent first: the lastc are distinct (one per coded vertex), so this
     * is the order of the insertion as each was met.  Marking a corner not coded yet
     * as met changes nothing: it stays uncoded through this scan, and the next one
     * has a new vstampv. */
    uint32_t nlc[CO_NNB], nid[CO_NNB], nn = 0, nb = 0, lo = s->istart[v],
                                       hi = s->istart[v + 1], i, k, m;
    if (s->step) {
        co_add_base(bases, &nb, s->prev_id);
        co_add_base(bases, &nb, s->max_id);
    }
    if (hi - lo > CO_SCAN)
        hi = lo + CO_SCAN;
    s->vstampv++;
    s->vx[v].vstamp = s->vstampv;
    for (i = lo; i < hi && nn < CO_NNB; i++) {
        const uint32_t *p = s->q + 3 * (size_t)s->icell[i];
        for (k = 0; k < 3 && nn < CO_NNB; k++) {
            co_vert *w = &s->vx[p[k]];
            const uint32_t take = (w->vstamp != s->vstampv) & (w->inid != CO_NONE);
            w->vstamp = s->vstampv;
            nlc[nn] = w->lastc; /* (nn < CO_NNB here) */
            nid[nn] = w->inid;
            nn += take;
        }
    }
    for (i = 1; i < nn; i++) {
        const uint32_t lc = nlc[i], id = nid[i];
        for (m = i; m > 0 && nlc[m - 1] < lc; m--) {
            nlc[m] = nlc[m - 1];
            nid[m] = nid[m - 1];
        }
        nlc[m] = lc;
        nid[m] = id;
    }
    for (i = 0; i < nn && nb < CO_NBASE; i++)
        co_add_base(bases, &nb, nid[i]);
    if (!nb)
        bases[nb++] = 0;
    return nb;
}

/* The input id of vertex v, met for the first time (*id given when encoding): a ranked
 * value of Sv with the bit "not the smallest unused id" first; the bases, which take a
 * scan, only when that bit is 1.  0 when corrupt (no id left). */
static int co_vertex_id(co_state *s, co_io *io, uint32_t v, uint32_t *id)
{
    uint32_t bases[CO_NBASE], nb;
    if (s->fv.left == 0)
        return 0;
    /* The smallest unused id (co_fen_select(&s->fv, 0)): ids are only ever used, so it
     * only moves up; one is left below L. */
    while (s->min_id < s->limit && s->inv[s->min_id] != CO_NONE)
        s->min_id++;
    if (!co_bit(io, &s->vid.succ, io->enc ? *id != s->min_id : 0)) {
        *id = s->min_id;
        return 1;
    }
    nb = co_vertex_bases(s, v, bases);
    return co_ranked(io, &s->vid, &s->fv, bases, nb, id);
}

/* Cell t (placed, its rotation known) becomes recent[0], with its edges. */
static void co_push_recent(co_state *s, uint32_t t)
{
    const uint32_t *p = s->q + 3 * (size_t)t;
    const unsigned r = s->rot[t];
    unsigned e, j, live = 0;
    if (s->nrecent < CO_RECENT)
        s->nrecent++;
    /* All of them, used or not (those past nrecent are never read): a move of a fixed
     * size is inlined, where memmove of nrecent - 1 entries was a call, for which the
     * decoder had to store its state (co_run_dec). */
    for (j = CO_RECENT - 1; j > 0; j--)
        s->recent[j] = s->recent[j - 1];
    s->recent[0] = t;
    s->rhead = (s->rhead + CO_RECENT - 1) % CO_RECENT;
    for (e = 0; e < 3; e++) {
        const unsigned qe = co_mod3[e + r];
        const uint32_t u = p[qe], v = p[co_mod3[qe + 1]], d = s->epart[3 * (size_t)t + qe];
        s->redge[s->rhead][e].d = d;
        s->redge[s->rhead][e].u = u;
        s->redge[s->rhead][e].v = v;
        if (d != CO_NONE && (d == CO_MULTI || s->stamp[d] != CO_PLACED))
            live |= 1u << e;
    }
    s->rlive = ((s->rlive << 3) | live) & ((1u << (3 * CO_RECENT)) - 1);
}

/* Codes (or decodes) every input cell in input order.  Encoding: tpos[c] and rin[c] are
 * input cell c's traversal position and rotation, vid[v] the input id of traversal
 * vertex v.  Decoding: out receives the cells with their input ids.  0 when corrupt. */
static int co_run(co_state *s, co_io *io, const uint32_t *tpos, const uint8_t *rin,
                  const uint32_t *vid, uint32_t *out)
{
    size_t c;
    for (c = 0; c < s->nc; c++) {
        co_hit h;
        uint32_t t = io->enc ? tpos[c] : 0, i, x[3], f = 0, nnew = 0, sym = 0, r;
        unsigned ctx, hit_typ = CO_NTYP;
        const uint32_t *p;
        if (co_find(s, io, t, &h)) {
            t = h.cell;
            hit_typ = h.typ;
        } else if (!co_missed(s, io, &t) || t >= s->nc || s->stamp[t] == CO_PLACED) {
            return 0;
        }
        s->stamp[t] = CO_PLACED;
        co_fen_remove(&s->ft, t);
        p = s->q + 3 * (size_t)t;
        for (i = 0; i < 3; i++)
            s->vx[p[i]].unpl--;
        /* The rotation: the position in the input cell of an anchor corner f of p. */
        for (i = 0; i < 3; i++)
            if (s->vx[p[i]].inid == CO_NONE && (i == 0 || p[i] != p[0]) && (i < 2 || p[2] != p[1]))
                nnew++;
        ctx = nnew;
        if (nnew == 1 || nnew == 2) {
            for (f = 0; f < 2 && (s->vx[p[f]].inid == CO_NONE) != (nnew == 1); f++) {
            }
        } else if (nnew == 0) {
            for (i = 1; i < 3; i++)
                if (s->vx[p[i]].inid < s->vx[p[f]].inid)
                    f = i;
        }
        if (hit_typ < 9) {
            for (i = 0; i < 3 && !(p[i] == h.v && p[(i + 1) % 3] == h.u); i++) {
            }
            if (i < 3) {
                f = i;
                ctx = 4 + 4 * (hit_typ % 3) + nnew;
            }
        }
        if (io->enc)
            sym = (f + 3 - rin[c]) % 3;
        if (co_bit(io, &s->rot_nz[ctx], sym != 0))
            sym = 1 + (uint32_t)co_bit(io, &s->rot_two[ctx], sym == 2);
        else
            sym = 0;
        r = (f + 3 - sym) % 3;
        s->rot[t] = (uint8_t)r;
        /* The input ids of the corners met for the first time. */
        for (i = 0; i < 3; i++) {
            uint32_t v = p[(i + r) % 3], id;
            x[i] = v;
            if (s->vx[v].inid != CO_NONE)
                continue;
            id = io->enc ? vid[v] : 0;
            if (!co_vertex_id(s, io, v, &id))
                return 0;
            co_fen_remove(&s->fv, id);
            s->vx[v].inid = id;
            s->inv[id] = v;
            s->vx[v].lastc = s->step++;
            s->prev_id = id;
            if (s->step == 1 || id > s->max_id)
                s->max_id = id;
        }
        if (out)
            for (i = 0; i < 3; i++)
                out[3 * c + i] = s->vx[x[i]].inid;
        co_push_recent(s, t);
        s->prevt = hit_typ;
        if (!io->enc && stm__rc_dec_overrun_fast(&io->d))
            return 0;
    }
    return 1;
}

/* co_run for each side.  The decoder's is co_run with everything it calls inlined
 * (flatten): io.enc is known to be 0 there and the range decoder's state, a local, stays
 * in registers (co_io); the connectivity decoded 1.01-1.09x faster. */
static int co_run_enc(co_state *s, stm__rc_enc *e, const uint32_t *tpos, const uint8_t *rin,
                      const uint32_t *vid)
{
    co_io io;
    io.enc = 1;
    io.e = e;
    memset(&io.d, 0, sizeof(io.d));
    return co_run(s, &io, tpos, rin, vid, NULL);
}

#if defined(__GNUC__) || defined(__clang__)
__attribute__((flatten))
#endif
static int co_run_dec(co_state *s, stm__rc_dec *d, uint32_t *out)
{
    co_io io;
    int ok;
    io.enc = 0;
    io.e = NULL;
    io.d = *d;
    ok = co_run(s, &io, NULL, NULL, NULL, out);
    *d = io.d;
    return ok;
}

/* ---- Encoder -------------------------------------------------------------------- */

int stm__conn_order_applicable(const stm__cells *cells)
{
    return stm__conn_trav_applicable(cells);
}

static uint32_t co_limit(uint32_t num_vertices, size_t num_cells)
{
    uint64_t limit = 3 * (uint64_t)num_cells;
    return limit < num_vertices ? (uint32_t)limit : num_vertices;
}

stm_status stm__conn_order_encode(const stm__mem *mem, const stm__cells *cells, stm__buf *out,
                                  char *detail)
{
    size_t nc = cells->num_cells, c;
    uint32_t limit, *vorder = NULL, *corder = NULL, *tpos = NULL, *vid = NULL;
    uint8_t *rin = NULL, head[CO_HEADER];
    stm__cells tc;
    stm__buf e3, perm[2];
    co_state s;
    stm_status st = STM_OK;
    int mode, best = 0;
    if (!stm__conn_order_applicable(cells))
        return STM_ERROR_NUMERIC;
    limit = co_limit(cells->num_vertices, nc);
    memset(&s, 0, sizeof(s));
    stm__buf_init(&e3, mem);
    stm__buf_init(&perm[0], mem);
    stm__buf_init(&perm[1], mem);
    st = stm__conn_trav_order(mem, cells, &tc, &vorder, &corder, detail);
    if (st != STM_OK)
        goto done;
    st = stm__conn_trav_encode(mem, &tc, &e3, detail);
    if (st != STM_OK) {
        if (st == STM_ERROR_NUMERIC) /* cannot happen: the traversal numbering is within L */
            st = stm__fail(detail, STM_ERROR_NUMERIC, "encoding 3 refused the traversal");
        goto cleanup;
    }
    tpos = (uint32_t *)stm__alloc_array(mem, nc + 1, sizeof(uint32_t));
    rin = (uint8_t *)stm__alloc_array(mem, nc + 1, 1);
    vid = (uint32_t *)stm__alloc_array(mem, (size_t)limit + 1, sizeof(uint32_t));
    if (!tpos || !rin || !vid) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (connectivity)");
        goto cleanup;
    }
    for (c = 0; c < limit; c++)
        vid[c] = vorder[c];
    for (c = 0; c < nc; c++) {
        const uint32_t *in = cells->points + 3 * (size_t)corder[c], *q = tc.points + 3 * c;
        unsigned r;
        tpos[corder[c]] = (uint32_t)c;
        /* input corner j is q[(j + r) % 3]: the traversal only rotates */
        for (r = 0; r < 2; r++)
            if (vorder[q[r]] == in[0] && vorder[q[(r + 1) % 3]] == in[1] &&
                vorder[q[(r + 2) % 3]] == in[2])
                break;
        rin[corder[c]] = (uint8_t)r;
    }
    for (mode = 0; mode < 2; mode++) {
        stm__rc_enc e;
        if (!co_init(mem, &s, tc.points, nc, limit, mode)) {
            st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (connectivity)");
            goto cleanup;
        }
        stm__rc_enc_init(&e, &perm[mode]);
        co_run_enc(&s, &e, tpos, rin, vid);
        co_free(mem, &s);
        st = stm__rc_enc_finish(&e);
        if (st != STM_OK) {
            st = stm__fail(detail, st, "out of memory (connectivity)");
            goto cleanup;
        }
    }
    best = perm[1].size < perm[0].size;
    head[0] = (uint8_t)best;
    stm__put_u32(head + 1, (uint32_t)e3.size);
    if (e3.size > UINT32_MAX || !stm__buf_append(out, head, CO_HEADER) ||
        (e3.size && !stm__buf_append(out, e3.data, e3.size)) ||
        (perm[best].size && !stm__buf_append(out, perm[best].data, perm[best].size)))
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (connectivity)");
cleanup:
    stm__cells_free(mem, &tc);
done:
    co_free(mem, &s);
    stm__free(mem, vorder);
    stm__free(mem, corder);
    stm__free(mem, tpos);
    stm__free(mem, rin);
    stm__free(mem, vid);
    stm__buf_free(&e3);
    stm__buf_free(&perm[0]);
    stm__buf_free(&perm[1]);
    return st;
}

/* ---- Decoder ------------------------------------------------------------------ */

stm_status stm__conn_order_decode(const stm__mem *mem, const uint8_t *data, size_t size,
                                  uint32_t num_vertices, size_t num_cells, size_t total_points,
                                  stm__cells *out, char *detail)
{
    stm__cells tc;
    co_state s;
    stm__rc_dec d;
    uint32_t limit;
    size_t len, k;
    stm_status st;
    memset(out, 0, sizeof(*out));
    memset(&s, 0, sizeof(s));
    if (num_vertices == 0)
        return stm__fail(detail, STM_ERROR_CORRUPT, "the mesh has no vertices");
    if (num_cells >= (1u << 30) || total_points != 3 * num_cells)
        return stm__fail(detail, STM_ERROR_CORRUPT,
                         "encoding 4 holds triangles only (%zu cells, %zu points)", num_cells,
                         total_points);
    if (size < CO_HEADER || data[0] > 1 || stm__get_u32(data + 1) > size - CO_HEADER)
        return stm__fail(detail, STM_ERROR_CORRUPT, "the connectivity stream is corrupt");
    len = stm__get_u32(data + 1);
    limit = co_limit(num_vertices, num_cells);
    st = stm__conn_trav_decode(mem, data + CO_HEADER, len, num_vertices, num_cells,
                               total_points, &tc, detail);
    if (st != STM_OK)
        return st;
    for (k = 0; k < total_points; k++)
        if (tc.points[k] >= limit) { /* encoding 3 keeps ids below L: cannot happen */
            stm__cells_free(mem, &tc);
            return stm__fail(detail, STM_ERROR_CORRUPT, "the connectivity stream is corrupt");
        }
    out->num_vertices = num_vertices;
    out->num_cells = num_cells;
    out->types = (uint8_t *)stm__alloc_array(mem, num_cells + 1, 1);
    out->offsets = (uint32_t *)stm__alloc_array(mem, num_cells + 1, sizeof(uint32_t));
    out->points = (uint32_t *)stm__alloc_array(mem, total_points + 1, sizeof(uint32_t));
    if (!out->types || !out->offsets || !out->points ||
        !co_init(mem, &s, tc.points, num_cells, limit, data[0])) {
        co_free(mem, &s);
        stm__cells_free(mem, &tc);
        stm__cells_free(mem, out);
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (connectivity)");
    }
    stm__rc_dec_init(&d, data + CO_HEADER + len, size - CO_HEADER - len);
    if (!co_run_dec(&s, &d, out->points) || stm__rc_dec_overrun(&d)) {
        co_free(mem, &s);
        stm__cells_free(mem, &tc);
        stm__cells_free(mem, out);
        return stm__fail(detail, STM_ERROR_CORRUPT, "the connectivity stream is corrupt");
    }
    co_free(mem, &s);
    stm__cells_free(mem, &tc);
    out->offsets[0] = 0;
    for (k = 0; k < num_cells; k++) {
        out->types[k] = STM_CELL_TRIANGLE;
        out->offsets[k + 1] = (uint32_t)(3 * (k + 1));
    }
    return STM_OK;
}
