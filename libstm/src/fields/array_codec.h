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
 * Symbols are predicted from symbols already coded (none, the previous tuple, the same
 * tuple in the previous frame, or both as a Lorenzo predictor), the encoder choosing
 * the predictor of least estimated cost per block, and the residuals (wrapping 64-bit
 * differences) are range coded with an adaptive model per component.  Everything is
 * integer arithmetic but g * step, one correctly rounded product: the decoder's values
 * are the encoder's on every machine.
 *
 * The decoder is a cursor that decodes frame after frame and keeps one frame of
 * symbols (8 N C bytes), so that a reader stepping forward never decodes a frame
 * twice and never holds a block.
 */
#ifndef STM_ARRAY_CODEC_H
#define STM_ARRAY_CODEC_H

#include "internal.h"
#include "coding/range_coder.h"

/* Bytes of a block's header: u8 predictor, u8 mode, u16 0, u32 0, f64 step. */
#define STM__ARRAY_BLOCK_HEADER 16

typedef struct stm__array_shape {
    stm_dtype dtype;
    uint32_t components;   /* 1 .. STM_ARRAY_MAX_COMPONENTS */
    uint64_t num_tuples;   /* N */
    uint32_t num_frames;   /* F, at least 1 */
} stm__array_shape;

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

/* ---- decoding ---- */

/* One residual model: zero flag, sign, the bit-length class 0..63 as a 6-level
 * binary tree, the two bits below the leading one. */
typedef struct stm__array_model {
    stm__rc_prob zero[3];
    stm__rc_prob sign;
    stm__rc_prob cls[3][64];
    stm__rc_prob mant[64][3];
} stm__array_model;

typedef struct stm__array_cursor {
    const stm__mem *mem;
    stm__array_shape shape;
    unsigned predictor, mode;
    double step;
    stm__rc_dec rc;
    stm__array_model model[STM_ARRAY_MAX_COMPONENTS];
    unsigned ctx[STM_ARRAY_MAX_COMPONENTS];
    uint64_t *prev;          /* N C symbols of the frame before next_frame */
    uint32_t next_frame;     /* frames decoded so far */
} stm__array_cursor;

/* Starts decoding a block of `size` bytes at `block` (borrowed: it must stay valid
 * while the cursor is used).  STM_ERROR_CORRUPT for a header that is not valid, or
 * for more values than 1024 per byte of the block (the densest a valid block can be
 * is 728: every value costs at least 0.011 bits); STM_ERROR_OUT_OF_MEMORY. */
stm_status stm__array_cursor_start(stm__array_cursor *c, const stm__mem *mem,
                                   const stm__array_shape *shape, const uint8_t *block,
                                   size_t size, char *detail);

/* Decodes the next frame into `out` (N C elements of the dtype; NULL to skip it).
 * STM_ERROR_CORRUPT when the stream runs out (checked after the last frame) or when
 * called past the last frame. */
stm_status stm__array_cursor_next(stm__array_cursor *c, void *out, char *detail);

void stm__array_cursor_free(stm__array_cursor *c);

#endif /* STM_ARRAY_CODEC_H */
