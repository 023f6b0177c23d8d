/*
 * traj.h - payload codec 3, the trajectory codec (docs/codec.md, docs/format.md).
 *
 * Each vertex group of a segment is coded in trajectory space (the layout of Vasa
 * and Skala's Coddyac): the trajectory of a vertex, its 3 tau coordinates over the
 * segment's frames, is one sample; the mean trajectory is removed; the basis is
 * temporal (3 tau x k) and the coefficients are per vertex (V_g x k).  One step D
 * quantizes every coefficient; basis vector j is quantized with step D / S_j (S_j its
 * singular value) and the mean with D / sqrt(V_g), so that every part adds about the
 * same noise; the coefficients are fitted to the decoded basis and mean.  The
 * integer coefficients are predicted from already decoded neighbours on the mesh
 * (parallelogram or neighbour average, traj_predict.c) and the residuals are coded
 * with an adaptive range coder (range_coder.c).  Optionally a sparse residual
 * correction bounds the error of every coordinate (the error-bounded mode).
 *
 * The files:
 *   traj.h             this interface
 *   traj_reconstruct.c the one reconstruction loop used by the decoder and by the
 *                      encoder's error-bounded mode (so both see the same floats)
 *   traj_predict.c     the traversal of a group and the integer prediction
 *   traj_fit.c, traj_quantize.c, traj_rate.c
 *                      the encoder (traj_encode.h): PCA in trajectory space,
 *                      quantization, rate control
 *   payload_traj.c     the byte layout: writing and parsing the payload
 */
#ifndef STM_TRAJ_H
#define STM_TRAJ_H

#include "internal.h"
#include "mesh.h"
#include "params.h"

/* The decoded form of one group.  Position of group vertex v (in increasing id
 * order), segment frame t, axis a:
 *     mean[3t + a] + sum_j c_j[v] * basis[(3t + a) * k + j]
 * summed in increasing j, in float32, where column j of the coefficients, c_j, is
 * held in one of two ways:
 *   - col_width NULL: the floats coeff[j * V_g + v] (stm__traj_group_alloc);
 *   - col_width[j] 1 or 2: the int8 or int16 integers q at col_data + col_offset[j],
 *     c_j[v] = (float)q[v] * col_step, computed where it is used (the float product
 *     of an exact conversion: the same float as dequantized ahead); col_width[j] 4:
 *     floats there.  stm__traj_codes_dequantize gives each column of a large
 *     group (STM__TRAJ_COMPACT_BYTES) the narrowest form that holds its integers,
 *     so that a frame reads 1 or 2 bytes per coefficient instead of 4: a large
 *     mesh's frame is bound by that traffic (issue 18). */
typedef struct stm__traj_group {
    uint32_t num_vertices; /* V_g */
    uint32_t tau;
    uint32_t k;
    float *mean;           /* 3 tau */
    float *basis;          /* 3 tau * k */
    float *coeff;          /* k * V_g, or NULL with col_width */
    unsigned char *col_data;
    uint8_t *col_width;    /* k, or NULL */
    size_t *col_offset;    /* k: byte offsets into col_data */
    float col_step;
} stm__traj_group;

/* The float coefficients' bytes (k x V_g x 4) from which stm__traj_codes_dequantize
 * keeps a group's columns compact (traj.h above). */
#define STM__TRAJ_COMPACT_BYTES ((size_t)256 * 1024)

/* Float columns (coeff). */
stm_status stm__traj_group_alloc(const stm__mem *mem, stm__traj_group *g, uint32_t nv,
                                 uint32_t tau, uint32_t k);
/* Columns of the widths width[0..k-1] (1, 2 or 4 bytes per value), with col_step. */
stm_status stm__traj_group_alloc_cols(const stm__mem *mem, stm__traj_group *g, uint32_t nv,
                                      uint32_t tau, uint32_t k, const uint8_t *width,
                                      float step);
void stm__traj_group_free(const stm__mem *mem, stm__traj_group *g);

/* Writes frame t of the group: vertex v's xyz to frame + 3 * verts[v], or, with
 * verts NULL, to frame + 3 v (vertex-major xyz).  Every caller uses this function, so a
 * frame decoded alone, in a batch, on another thread or by the encoder is bitwise the
 * same: each coordinate is the sum above in its stated order, whatever the vector
 * width. */
void stm__traj_reconstruct(const stm__traj_group *g, uint32_t t, const uint32_t *verts,
                           float *frame);
/* The same for the group's vertices begin .. end-1 only (the others are not touched),
 * so that one frame can be shared between threads: each vertex's sum is that of
 * stm__traj_reconstruct, whatever the range. */
void stm__traj_reconstruct_range(const stm__traj_group *g, uint32_t t, uint32_t begin,
                                 uint32_t end, const uint32_t *verts, float *frame);

/* ---- the traversal and prediction (traj_predict.c) ---- */

/* Triangles of the cells (triangles, quads and polygons fan-split; other cells have
 * none) with a vertex -> triangle incidence list. */
typedef struct stm__tri_mesh {
    uint32_t num_vertices;
    size_t num_tris;
    uint32_t *tris;        /* 3 per triangle */
    size_t *start;         /* num_vertices + 1 */
    uint32_t *inc;         /* triangles of each vertex */
} stm__tri_mesh;

stm_status stm__tri_mesh_build(const stm__mem *mem, const stm__cells *cells,
                               uint32_t num_vertices, stm__tri_mesh *out);
void stm__tri_mesh_free(const stm__mem *mem, stm__tri_mesh *m);

/* The coding order of one group and, per position in that order, what its prediction
 * reads: the already decoded neighbours, and the triangles whose parallelograms it
 * averages.  Everything is indexed by position in the order.
 *
 * Parallelograms (docs/codec.md): for the vertex at position i, every triangle
 * (i, a, b) with a and b decoded, and every other triangle (a, b, d) on the edge ab
 * with d decoded, predicts a + b - d.  Their number can grow with the square of the
 * mesh (a fan, a repeated triangle, a dense mesh on few vertices), so they are never
 * listed: each edge keeps the count and the sum of its decoded opposite vertices
 * (stm__pg_state), updated as the values are decoded, and position i reads, per
 * triangle (i, a, b), count x (a + b) - sum.  Work and memory are O(triangles +
 * edges) per column, whatever the mesh. */
typedef struct stm__traversal {
    uint32_t n;            /* vertices of the group */
    uint32_t *order;       /* local vertex index (position in the sorted group) */
    size_t *nb_start;      /* n + 1 */
    uint32_t *nb;          /* earlier neighbours, as positions */
    size_t *pg_start;      /* n + 1 */
    uint32_t *pg;          /* 3 per triangle (i, a, b) with a, b earlier: edge ab, a, b */
    size_t *up_start;      /* n + 1 */
    uint32_t *up;          /* per position p: the edges opposite p in its triangles */
    uint32_t num_edges;    /* edges of the group's triangles, numbered locally */
} stm__traversal;

/* Builds the traversal of the group `verts` (sorted global ids, n of them) over the
 * edge graph and the triangles (those with all three vertices in the group). */
stm_status stm__traversal_build(const stm__mem *mem, const stm__graph *graph,
                                const stm__tri_mesh *tri, const uint32_t *verts, uint32_t n,
                                stm__traversal *out);
void stm__traversal_free(const stm__mem *mem, stm__traversal *t);

/* The per-vertex and per-triangle scratch of stm__traversal_build, allocated and set
 * once for a mesh and handed from group to group: each build leaves it as it found it
 * (resetting only its own vertices), so the groups of a segment cost the size of the
 * groups, not G times the mesh (issue 18: on a 1M-vertex sheet of 16 groups every
 * group paid 4 fresh V-sized arrays).  One workspace per thread. */
typedef struct stm__traversal_ws {
    uint32_t num_vertices;
    uint32_t *local, *pos_of, *mark, *idof; /* V + 1 each; local, pos_of, mark: NONE */
    uint32_t *edge;                         /* 3 per triangle, written before read */
    uint8_t *corner; /* per incidence (tri->inc): the vertex's corner, 3 for a triangle
                      * outside the group; written before read */
} stm__traversal_ws;

stm_status stm__traversal_ws_init(const stm__mem *mem, stm__traversal_ws *ws,
                                  uint32_t num_vertices, size_t num_tris);
void stm__traversal_ws_free(const stm__mem *mem, stm__traversal_ws *ws);
stm_status stm__traversal_build_ws(const stm__mem *mem, stm__traversal_ws *ws,
                                   const stm__graph *graph, const stm__tri_mesh *tri,
                                   const uint32_t *verts, uint32_t n, stm__traversal *out);

/* Predictors of a coefficient column. */
#define STM__PRED_NONE 0
#define STM__PRED_NEIGHBOURS 1     /* average of the earlier neighbours */
#define STM__PRED_PARALLELOGRAM 2  /* average of the parallelograms, else neighbours */
#define STM__PRED_COUNT 3

/* The running parallelogram sums of one column: per edge, the count and the sum of
 * its decoded opposite vertices' values (sums modulo 2^64, so that even a crafted mesh
 * gives every decoder the same numbers). */
typedef struct stm__pg_state {
    uint32_t num_edges;
    uint32_t *count;
    uint64_t *sum;
} stm__pg_state;

stm_status stm__pg_state_alloc(const stm__mem *mem, const stm__traversal *t,
                               stm__pg_state *s);
/* Forgets every value: call before each column. */
void stm__pg_state_reset(stm__pg_state *s);
void stm__pg_state_free(const stm__mem *mem, stm__pg_state *s);

/* The integer prediction of the value at position i from the values at earlier
 * positions (vals indexed by position).  Exact integer arithmetic; the average is
 * rounded half away from zero.  PARALLELOGRAM reads `pg` (NULL for the others), which
 * must hold positions 0 .. i-1: call stm__predict_decoded(i) once vals[i] is known. */
int64_t stm__predict(const stm__traversal *t, uint32_t pred, const int32_t *vals, uint32_t i,
                     const stm__pg_state *pg);

/* Records vals[i] in the running sums of the edges opposite position i. */
void stm__predict_decoded(const stm__traversal *t, const int32_t *vals, uint32_t i,
                          stm__pg_state *pg);

/* The context (0..2) of the residual at position i from the earlier residuals of its
 * neighbours (indexed by position). */
unsigned stm__predict_ctx(const stm__traversal *t, const int32_t *resid, uint32_t i);
/* Model 1's context of vertex i (0..4) from the same residuals: 1 without earlier
 * neighbours, 0 when they are all 0, else by 4 x their mean magnitude: at most 2, 4,
 * 10, or more; *sign_ctx gets the sign context of their sum (stm__cint_sign_ctx). */
unsigned stm__predict_ctx5(const stm__traversal *t, const int32_t *resid, uint32_t i,
                           unsigned *sign_ctx);
/* The level (0..4) of stm__predict_ctx5 from the magnitudes' sum s of count >= 1
 * neighbours: floor(4 s / count) compared without a division. */
static inline unsigned stm__predict_level5(uint64_t s, uint64_t count)
{
    if (s == 0)
        return 0;
    return 4 * s < 3 * count ? 1 : 4 * s < 5 * count ? 2 : 4 * s < 11 * count ? 3 : 4;
}


/* ---- the payload (payload_traj.c) ---- */

/* Bound of every quantized integer (so that predictions and residuals fit in 32
 * bits) and of every step (so that a dequantized value is a finite float). */
#define STM__TRAJ_QMAX (1 << 28)
#define STM__TRAJ_STEP_MAX 1e29f
/* The most frames per correction chunk a reader accepts (the encoder writes 16), so
 * that a chunk's decoded integers take at most this many frames of memory. */
#define STM__TRAJ_CORR_CHUNK_MAX 64
/* The most coded integers (and vertices) a reader believes per byte of a coded
 * stream.  The coder itself could reach ~700 (a decision costs at least 0.011 bit);
 * the writer pads a stream with zero bytes, which the decoder never reads, so that
 * no valid file exceeds this, and every allocation stays within about 1024 bytes
 * per byte of the file, like zlib's 1032:1 (docs/format.md). */
#define STM__TRAJ_INTS_PER_BYTE 128

/* stm__predict, stm__predict_decoded and stm__predict_ctx as inline functions (they are these), for the decoder's
 * loop over a coefficient column (payload_traj.c), which then keeps its state in
 * registers; stm__predict_decoded_inline takes the value vals[i] itself. */

/* floor(x / d) for every 32-bit x by a multiplication: with M = floor((2^64 - 1) / d) + 1,
 * the high 64 bits of M x (Lemire, Kaser and Kurz, "Faster remainder by direct
 * computation", 2019: exact for x, d < 2^32, d >= 2).  The divisors of the predictions
 * are neighbour and parallelogram counts, nearly always below STM__DIV_TABLE; a
 * hardware division costs 20-40 cycles in the decoder's chain of every value. */
#define STM__DIV_TABLE 64
#if defined(__SIZEOF_INT128__)
#define STM__DIV_M(d) (UINT64_MAX / (d) + 1)
#define STM__DIV_M4(d) STM__DIV_M(d), STM__DIV_M(d + 1), STM__DIV_M(d + 2), STM__DIV_M(d + 3)
#define STM__DIV_M16(d) STM__DIV_M4(d), STM__DIV_M4(d + 4), STM__DIV_M4(d + 8), STM__DIV_M4(d + 12)
static const uint64_t stm__div_magic[STM__DIV_TABLE] = {
    0, 0, STM__DIV_M(2), STM__DIV_M(3), STM__DIV_M4(4), STM__DIV_M4(8), STM__DIV_M4(12),
    STM__DIV_M16(16), STM__DIV_M16(32), STM__DIV_M16(48)};
#undef STM__DIV_M16
#undef STM__DIV_M4
#undef STM__DIV_M
__extension__ typedef unsigned __int128 stm__u128; /* (-pedantic: a GNU extension) */
#endif

static inline uint32_t stm__div_u32(uint32_t x, uint32_t d)
{
#if defined(__SIZEOF_INT128__)
    if (d >= 2 && d < STM__DIV_TABLE)
        return (uint32_t)(((stm__u128)stm__div_magic[d] * x) >> 64);
#endif
    return x / d;
}

/* s / n rounded to nearest, halves away from zero (n > 0).  When |s| and n fit 31
 * bits (every real mesh) the quotient is taken in 32 bits, the same integer as the
 * 64-bit division's (which a crafted mesh's wrapped sums still take); the sign is
 * applied without a branch (it follows the data). */
static inline int64_t stm__round_div(int64_t s, int64_t n)
{
    if (s > -((int64_t)1 << 31) && s < ((int64_t)1 << 31) && n < ((int64_t)1 << 31)) {
        const int64_t neg = -(int64_t)(s < 0); /* 0 or -1 */
        const uint32_t m = (uint32_t)((s ^ neg) - neg), h = (uint32_t)n / 2u;
        const int64_t q = (int64_t)stm__div_u32(m + h, (uint32_t)n);
        return (q ^ neg) - neg;
    }
    return s >= 0 ? (s + n / 2) / n : -((-s + n / 2) / n);
}

/* Predictions are averages of values within +-STM__TRAJ_QMAX (parallelograms of
 * three), so within this bound; a crafted mesh whose sums wrapped modulo 2^64 is held
 * to it too, so that a residual always fits 32 bits. */
#define STM__PRED_LIMIT (3 * (int64_t)STM__TRAJ_QMAX)

static inline int64_t stm__predict_inline(const stm__traversal *t, uint32_t pred,
                                          const int32_t *vals, uint32_t i,
                                          const stm__pg_state *pg)
{
    size_t x, b, e;
    int64_t sum = 0;
    if (pred == STM__PRED_PARALLELOGRAM) {
        /* Per triangle (i, a, b): every decoded d across ab gives a + b - d, so the
         * triangle adds count x (a + b) - sum(d); modulo 2^64, exact for any real mesh
         * (docs/format.md gives the rule as the average over the listed
         * parallelograms). */
        uint64_t total = 0, count = 0;
        b = t->pg_start[i];
        e = t->pg_start[i + 1];
        for (x = b; x < e; x++) {
            const uint32_t *r = t->pg + 3 * x;
            const uint64_t c = pg->count[r[0]];
            total += c * (uint64_t)((int64_t)vals[r[1]] + vals[r[2]]) - pg->sum[r[0]];
            count += c;
        }
        if (count > 0) {
            int64_t p = stm__round_div((int64_t)total, (int64_t)count);
            return p > STM__PRED_LIMIT ? STM__PRED_LIMIT : p < -STM__PRED_LIMIT ? -STM__PRED_LIMIT : p;
        }
        pred = STM__PRED_NEIGHBOURS;
    }
    if (pred == STM__PRED_NEIGHBOURS) {
        b = t->nb_start[i];
        e = t->nb_start[i + 1];
        if (e > b) {
            for (x = b; x < e; x++)
                sum += vals[t->nb[x]];
            return stm__round_div(sum, (int64_t)(e - b));
        }
    }
    return 0;
}

static inline void stm__predict_decoded_inline(const stm__traversal *t, int32_t value,
                                               uint32_t i, stm__pg_state *pg)
{
    size_t x;
    const uint64_t v = (uint64_t)(int64_t)value;
    for (x = t->up_start[i]; x < t->up_start[i + 1]; x++) {
        pg->count[t->up[x]]++;
        pg->sum[t->up[x]] += v;
    }
}

static inline unsigned stm__predict_ctx_inline(const stm__traversal *t, const int32_t *resid,
                                               uint32_t i)
{
    size_t x, b = t->nb_start[i], e = t->nb_start[i + 1];
    uint64_t s = 0;
    if (e == b)
        return 1;
    for (x = b; x < e; x++) {
        int32_t r = resid[t->nb[x]];
        s += (uint64_t)(r < 0 ? -(int64_t)r : r);
    }
    if (s == 0)
        return 0;
    return s <= (uint64_t)(e - b) ? 1 : 2;
}

/* One group ready to be written: the integers and the steps. */
typedef struct stm__traj_codes {
    uint32_t nv, tau, k;
    float step;            /* D */
    float mean_step;
    float *basis_step;     /* k */
    int32_t *mean_q;       /* 3 tau, [3t + a] */
    int32_t *basis_q;      /* k * 3 tau: column j is basis_q[j * 3 tau + 3t + a] */
    int32_t *coeff_q;      /* k * V_g: column j, vertex v (sorted order) */
} stm__traj_codes;

stm_status stm__traj_codes_alloc(const stm__mem *mem, stm__traj_codes *c, uint32_t nv,
                                 uint32_t tau, uint32_t k);
void stm__traj_codes_free(const stm__mem *mem, stm__traj_codes *c);

/* The decoded values of the codes. */
stm_status stm__traj_codes_dequantize(const stm__mem *mem, const stm__traj_codes *c,
                                      stm__traj_group *out);

/* Codec 3's entropy models (the fourth byte of a group's mean orders): model 0 of
 * formats 1.0-1.7, model 1 (counted_model.h) of 1.8, which the encoder writes. */
#define STM__TRAJ_MODEL_WRITTEN 1
#define STM__TRAJ_MODEL1_MINOR 8 /* the least format minor version with model 1 */

/* Appends one group's codes (range coded with `model`, 0 or 1) to out; the coded stream
 * is padded to at least `min_stream` bytes (and to what STM__TRAJ_INTS_PER_BYTE
 * requires). */
stm_status stm__traj_write_group(const stm__mem *mem, const stm__traj_codes *c,
                                 const stm__traversal *trav, unsigned model, size_t min_stream,
                                 stm__buf *out, char *detail);

/* Appends the correction block: corrections for tau frames of V vertices. */
stm_status stm__traj_write_corr(const stm__mem *mem, float step, uint32_t chunk_frames,
                                uint32_t tau, uint32_t num_vertices, const int32_t *corr,
                                stm__buf *out, char *detail);

/* Parses one group at the cursor into codes (allocated here) using its traversal;
 * format_minor is the file's (model 1 is CORRUPT below STM__TRAJ_MODEL1_MINOR). */
stm_status stm__traj_read_group(const stm__mem *mem, stm__cursor *c, uint32_t nv,
                                uint32_t tau, uint32_t k, const stm__traversal *trav,
                                unsigned format_minor, stm__traj_codes *out, char *detail);

/* The parsed correction block: chunk offsets into the payload, decoded on demand. */
typedef struct stm__traj_corr_index {
    int present;
    float step;
    uint32_t chunk_frames, num_chunks;
    const uint8_t **chunk;  /* num_chunks pointers into the payload */
    size_t *chunk_size;
} stm__traj_corr_index;

stm_status stm__traj_read_corr_index(const stm__mem *mem, stm__cursor *c, uint32_t tau,
                                     stm__traj_corr_index *out, char *detail);
void stm__traj_corr_index_free(const stm__mem *mem, stm__traj_corr_index *ci);

/* The nonzero corrections of one decoded chunk, by frame: the entries of chunk frame
 * f are at [frame_start[f], frame_start[f + 1]), each a coordinate index (3v + a) and
 * its integer. */
typedef struct stm__traj_corr_chunk {
    uint32_t frames;
    uint32_t *frame_start;  /* STM__TRAJ_CORR_CHUNK_MAX + 1 */
    uint32_t *index;
    int32_t *value;
    uint8_t *frame;         /* while decoding only */
    size_t count, capacity;
} stm__traj_corr_chunk;

void stm__traj_corr_chunk_free(const stm__mem *mem, stm__traj_corr_chunk *c);

/* Decodes chunk `ci` (frames [ci * chunk_frames, ...)) into out (reused). */
stm_status stm__traj_decode_corr_chunk(const stm__mem *mem, const stm__traj_corr_index *idx,
                                       uint32_t chunk, uint32_t tau, uint32_t num_vertices,
                                       stm__traj_corr_chunk *out, char *detail);

/* The value of a corrected coordinate, computed the same way everywhere. */
static inline float stm__traj_apply_corr(float model, int32_t q, float step)
{
    return model + (float)q * step;
}

/* ---- vertex groups (traj_groups.c) ---- */

/* k-means of the vertex trajectories into at most G groups: labels[v] in
 * [0, *num_groups), every group non-empty. */
stm_status stm__traj_kmeans(const stm__mem *mem, const stm__frames_view *view, uint32_t G,
                            uint32_t *labels, uint32_t *num_groups);

/* ---- the encoder side (traj_fit.c, traj_quantize.c, traj_rate.c) ---- */

/* What the encoder needs besides the frames. */
typedef struct stm__traj_settings {
    double step;           /* > 0: fixed D */
    double target_kg;      /* percent, when step == 0 and target_sted == 0 */
    double target_sted;    /* fraction, 0 = off */
    double max_error;      /* absolute, 0 = off */
    double keep_factor;    /* components kept while variance > this x noise; 0 = 4 */
    double basis_factor;   /* c of the basis and mean steps (traj_quantize.c); 0 = 1 */
    const stm__cells *cells; /* for STED */
    /* Optional temporal subspace (3 tau x rank, column j at prior[j * 3 tau]) from a
     * one-group encoding of the same frames: the group PCAs are then computed inside
     * it, which makes trying groupings cheap; errors are still measured exactly. */
    const double *prior;
    uint32_t prior_rank;
    /* When not NULL (and one group): receives the first group's basis, rank
     * min(its rank, max(2 k, k + 32)), allocated with mem; the caller frees it. */
    double **export_basis;
    uint32_t *export_rank;
    /* > 1 (with export_basis): the basis exported is of the rank that rule gives at a
     * step export_finer times finer, and *export_rank_coarse receives the rule's rank
     * at the step found (the basis's first columns). */
    double export_finer;
    uint32_t *export_rank_coarse;
    /* With a KG target: the visual estimate (codec.h, stm__payload_encoder.probe);
     * the step is then the coarsest whose estimate is at most 1 and whose error still
     * meets the KG target. */
    stm_status (*probe)(void *ctx, const float *decoded, uint32_t stride, double *excess);
    void *probe_ctx;
    uint32_t probe_stride;
    /* When not NULL, for one group without a prior: the group's PCA is taken from it
     * when it holds one (mean set, the same keep factor) and left in it otherwise, for
     * the next encoding of the same frames; the caller frees it
     * (stm__traj_fit_free). */
    struct stm__traj_group_fit *one_fit;
} stm__traj_settings;

/* Encodes one segment (all its groups, and the correction in the error-bounded mode)
 * as the codec 3 payload appended to `out`; components[g] receives group g's k. */
stm_status stm__traj_encode_segment(const stm__mem *mem, const stm__frames_view *view,
                                    const stm__graph *graph, const stm__tri_mesh *tri,
                                    uint32_t num_groups, const uint32_t *const *own,
                                    const uint32_t *num_own, const stm__traj_settings *set,
                                    uint32_t threads, stm__buf *out, uint32_t *components,
                                    char *detail);

#endif
