/*
 * array_codec.h - the coding of one block of array values (docs/fields.md, "Coding").
 *
 * A block is the values of one array over the frames of one segment (or its one set
 * of values for a static array): F frames of N tuples of C components, in the array's
 * dtype.  Every value becomes a 64-bit symbol:
 *
 *   exact, integers   the value, sign- or zero-extended;
 *   exact, floats     the bit pattern mapped to an ordered integer (negative floats
 *                     reversed), so that near values have near symbols;
 *   bounded floats    the index g = llround(x / step) on a grid of spacing step (just
 *                     under twice the bound), |g| <= 2^50; the decoder gives g * step
 *                     in the array's dtype.  A value the grid cannot hold within the
 *                     bound (not finite, too large, or moved out of the bound by the
 *                     dtype's rounding) is an escape: its bits are stored as they are.
 *
 * Symbols are predicted from symbols already coded: none, the previous tuple, the same
 * tuple in the previous frame, both as a Lorenzo predictor, or, for point data, along
 * the mesh (tuples visited breadth first: the average of the decoded neighbours, or
 * the previous frame plus the neighbours' average change, a Lorenzo predictor on the
 * mesh).  The encoder chooses the predictor of least estimated cost per block, and
 * the residuals (wrapping 64-bit differences) are range coded with an adaptive model
 * per component.  Everything is
 * integer arithmetic but g * step, one correctly rounded product: the decoder's values
 * are the encoder's on every machine.
 *
 * Exact blocks may instead be the values' little-endian bytes deflated, when that is
 * smaller (solver output printed with a few digits repeats byte patterns that no
 * predictor sees).
 *
 * The decoder is a cursor that decodes frame after frame and keeps one frame of
 * symbols (8 N C bytes; two with a mesh predictor), so that a reader stepping forward
 * never decodes a frame twice and never holds a block (a deflated block's frames are
 * deflated one by one, and inflated so).
 */
#ifndef STM_ARRAY_CODEC_H
#define STM_ARRAY_CODEC_H

#include "internal.h"
#include "coding/range_coder.h"
#include "mesh.h"

/* Bytes of a block's header: u8 predictor, u8 mode, u16 chunk frames (0 for a deflated
 * block), u8 residual model (format 1.8: 0 or, for a grid block, 1; 0 before), u8[3]
 * 0, f64 step. */
#define STM__ARRAY_BLOCK_HEADER 16
/* Frames per chunk of a range-coded block: each chunk is its own stream, predicted
 * without the frames before it, so that a frame is reached by decoding at most this
 * many (random access per frame, as for positions). */
#define STM__ARRAY_CHUNK_FRAMES 16

/* The order in which the mesh predictors visit the tuples of point data: breadth
 * first over the edge graph.  Per position, its earlier neighbours (at most
 * STM__ARRAY_MESH_NEIGHBOURS, the first in position order) and its parallelograms (at
 * most STM__ARRAY_MESH_PARALLELOGRAMS): a quad face (p, a, b, c) of a cell with a, b, c
 * earlier, or a triangle face (p, a, c) with a, c earlier and, across its edge ac, a
 * triangle (a, b, c) with b earlier, each predicting a + c - b (exact for a field
 * linear over the face); and its solid: the first hexahedron of which it is the last
 * corner in the order, predicting the signed sum of the other 7 (exact for a trilinear
 * field).  Positions everywhere. */
#define STM__ARRAY_MESH_NEIGHBOURS 4
#define STM__ARRAY_MESH_PARALLELOGRAMS 4
typedef struct stm__array_mesh {
    uint32_t n;
    uint32_t *order;       /* position -> vertex */
    uint32_t *nb_start;    /* n + 1 */
    uint32_t *nb;
    uint32_t *pg_start;    /* n + 1 */
    uint32_t *pg;          /* 3 per parallelogram: a, b, c */
    /* Per position, the hexahedron that predicts it (UINT32_MAX: none): its other 7
     * corners, as positions, all earlier: 3 one edge away, 3 two, 1 three. */
    uint32_t *solid;
    uint32_t *solid_corners;
} stm__array_mesh;

/* Builds the order from the edge graph and the faces of the cells (validated). */
stm_status stm__array_mesh_build(const stm__mem *mem, const stm__graph *graph,
                                 const stm__cells *cells, stm__array_mesh *out);
void stm__array_mesh_free(const stm__mem *mem, stm__array_mesh *m);

typedef struct stm__array_shape {
    stm_dtype dtype;
    uint32_t components;   /* 1 .. STM_ARRAY_MAX_COMPONENTS */
    uint64_t num_tuples;   /* N */
    uint32_t num_frames;   /* F, at least 1 */
    /* Point data: the mesh order (n == N), which the mesh predictors need; NULL for
     * cell data and meshes without edges. */
    const stm__array_mesh *mesh;
} stm__array_shape;

/* 1 if a mesh-predicted block of `size` bytes may hold `row` values per frame (at most
 * MESH_DENSITY per byte of the block, plus 4096; the encoder keeps its mesh blocks
 * within that): the decoder asks before it builds the mesh order such a block needs,
 * which takes O(vertices) memory, so that a header's vertex count is never believed
 * beyond the block's bytes. */
int stm__array_mesh_row_fits(size_t size, double row);

/* 1 if a block needs the mesh order (its predictor is a mesh predictor): the decoder
 * builds the order only then.  The block must be at least STM__ARRAY_BLOCK_HEADER
 * bytes (0 otherwise). */
int stm__array_block_uses_mesh(const uint8_t *block, size_t size);

/* What the encoder measured on a block, decoding it as a reader will. */
typedef struct stm__array_figures {
    double max_error, sse;   /* over the finite values; exact storage: 0, 0 */
    uint64_t exact_values;   /* escapes of a bounded block */
    int mismatch;            /* 1: a decoded value differs from what was promised */
} stm__array_figures;

/* Codes `values` (F N C elements of the shape's dtype, host order) with the absolute
 * bound `bound` (0: exactly; integer dtypes always exactly), appending the block to
 * `out`, then decodes it again and compares every value: *fig says what was met.
 * STM_ERROR_OUT_OF_MEMORY. */
stm_status stm__array_encode(const stm__mem *mem, const stm__array_shape *shape,
                             const void *values, double bound, stm__buf *out,
                             stm__array_figures *fig, char *detail);

/* The residual models the encoder may choose among, as a mask (bit m: model m): model
 * 0, the 3-context model of format 1.3 on, and model 1, format 1.8's model of contexts
 * from the decoded neighbours, counts and mixing (array_codec.c), for grid blocks
 * only.  stm__array_encode allows both and keeps, per block, the smaller; a file whose
 * blocks may use model 1 must be 1.8 or later (stm__arrays_format_minor). */
#define STM__ARRAY_MODELS_BASIC 1u
#define STM__ARRAY_MODELS_MIXED 2u
#define STM__ARRAY_MODELS_ALL 3u
/* stm__array_encode with the models of the mask `models` only (blocks that are not
 * grid blocks, and an empty mask, take model 0). */
stm_status stm__array_encode_models(const stm__mem *mem, const stm__array_shape *shape,
                                    const void *values, double bound, unsigned models,
                                    stm__buf *out, stm__array_figures *fig, char *detail);

/* ---- decoding ---- */

typedef struct stm__array_cursor {
    const stm__mem *mem;
    stm__array_shape shape;
    unsigned predictor, mode;
    unsigned model;          /* the residual model: 0, or 1 (format 1.8) */
    double step;
    stm__rc_dec rc;
    void *pass;              /* the decoding pass: models and symbols (array_codec.c) */
    uint8_t *inflated;       /* a deflated block: one frame's bytes */
    stm__cursor deflated;    /* its frames still to inflate */
    stm__cursor deflated_start;
    uint32_t chunk_frames;   /* range-coded blocks: frames per independent chunk */
    const uint8_t *table, *streams; /* their sizes (u64 each) and streams */
    uint32_t next_frame;     /* frames decoded so far */
} stm__array_cursor;

/* Starts decoding a block of `size` bytes at `block` (borrowed: it must stay valid
 * while the cursor is used).  STM_ERROR_CORRUPT for a header that is not valid, or
 * for more values than 1024 per byte of the block (the densest a valid block can be
 * is 728 with residual model 0, whose every value costs at least 0.011 bits, and 985
 * with model 1, at least 0.0081 bits; 128 per frame for a mesh predictor, whose
 * blocks the encoder keeps at most that dense); STM_ERROR_OUT_OF_MEMORY. */
stm_status stm__array_cursor_start(stm__array_cursor *c, const stm__mem *mem,
                                   const stm__array_shape *shape, const uint8_t *block,
                                   size_t size, char *detail);

/* stm__array_cursor_start for a block of a file of format minor version
 * `format_minor`: a block using residual model 1 in a file older than 1.8 is corrupt
 * (as is an unknown model, or model 1 on a block that is not a grid block, whatever
 * the version).  stm__array_cursor_start takes the newest version this library reads
 * (STM_FORMAT_VERSION_MINOR); a reader of files passes the header's (decoder.c's
 * start_cursor does). */
stm_status stm__array_cursor_open(stm__array_cursor *c, const stm__mem *mem,
                                  const stm__array_shape *shape, const uint8_t *block,
                                  size_t size, unsigned format_minor, char *detail);

/* Decodes the next frame into `out` (N C elements of the dtype; NULL to skip it).
 * STM_ERROR_CORRUPT when the stream runs out (checked after the last frame) or when
 * called past the last frame. */
stm_status stm__array_cursor_next(stm__array_cursor *c, void *out, char *detail);

/* Positions the cursor so that the next stm__array_cursor_next() gives `frame`: from
 * the start of its chunk when it lies behind the cursor or in another chunk (at most
 * STM__ARRAY_CHUNK_FRAMES - 1 frames decoded and dropped), else forward.  Deflated
 * blocks skip frames without inflating them.  STM_ERROR_CORRUPT as next. */
stm_status stm__array_cursor_seek(stm__array_cursor *c, uint32_t frame, char *detail);

void stm__array_cursor_free(stm__array_cursor *c);

#endif /* STM_ARRAY_CODEC_H */
