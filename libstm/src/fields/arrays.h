/*
 * arrays.h - point and cell arrays beside the positions (format 1.3, docs/format.md
 * "Arrays"; docs/fields.md says what users get).
 *
 * The container side: the array directory (ARRD chunk, written at open right after
 * CONN), the static values (one ASTA chunk per static array, before the first
 * segment) and the time-varying values of a segment (one AVAR chunk right after its
 * SEGM).  Each stored block of values carries its record: the absolute bound it was
 * coded with and what the encoder measured when it decoded the block again.
 *
 * The encoder side (stm__array_set): declarations, the values pushed and not yet
 * written (frames beyond the positions' buffer never stay: a segment takes its frames
 * of every array with it), the figures of everything written.  The coding of one
 * block is fields/array_codec.c.
 */
#ifndef STM_ARRAYS_H
#define STM_ARRAYS_H

#include "internal.h"
#include "fields/array_codec.h"
#include "format/io_stream.h"

#define STM__TAG_ARRD 0x44525241u   /* "ARRD": the array directory (format 1.3) */
#define STM__TAG_ASTA 0x41545341u   /* "ASTA": a static array's values */
#define STM__TAG_AVAR 0x52415641u   /* "AVAR": a segment's time-varying values */

#define STM__ARRAY_RECORD_SIZE 48   /* a block's record before its bytes */

typedef struct stm__array_decl {
    char name[STM_ARRAY_MAX_NAME + 1];
    stm_association association;
    stm_dtype dtype;
    uint32_t components, flags;
    double max_error, max_error_rel, reference_range; /* as declared */
    uint64_t num_tuples;
} stm__array_decl;

/* A stored block and its record (pointers into a chunk body). */
typedef struct stm__array_record {
    uint32_t array;
    double bound, max_error, sse;
    uint64_t exact_values;
    uint32_t missed;
    const uint8_t *block;
    uint64_t block_size;
} stm__array_record;

/* ---- the chunks ---- */

/* Parses an ARRD body against the header's counts into `decls` (allocated, *count
 * entries).  STM_ERROR_CORRUPT for anything invalid (a name empty, too long, with a
 * zero byte or repeated in its association, an unknown dtype, association or flag,
 * 0 or more than 9 components, cell data without cells, more arrays than the body
 * can hold); STM_ERROR_OUT_OF_MEMORY. */
stm_status stm__arrays_parse_directory(const stm__mem *mem, const uint8_t *body, size_t size,
                                       uint32_t num_vertices, uint64_t num_cells,
                                       stm__array_decl **decls, uint32_t *count, char *detail);

/* Parses the next record of an ASTA or AVAR body at *c. */
stm_status stm__arrays_take_record(stm__cursor *c, stm__array_record *r, char *detail);

/* ---- the encoder's set ---- */

typedef struct stm__array_state {
    stm__array_decl decl;
    double bound;            /* resolved with the first values pushed; -1 before */
    /* The RMS target as declared (stm_encoder_set_array_target_rms; all 0: none; not
     * in the file, whose records carry what each block was coded with and met) and
     * resolved with the first values (the absolute RMS error allowed per block; -1
     * before). */
    double rms_error, rms_error_rel, rms_range;
    double rms_target;
    uint8_t *values;         /* buffered frames not yet written (time-varying) or the
                              * static values until written */
    uint64_t frame_bytes;    /* N C element bytes */
    uint64_t buffered, capacity; /* frames in values, room */
    uint64_t pushed;         /* frames pushed in all */
    int written;             /* static: its ASTA chunk is out */
    stm_array_stats stats;
    double sse;
} stm__array_state;

typedef struct stm__array_set {
    const stm__mem *mem;
    stm__array_state *arrays;
    uint32_t count, capacity;
    stm__buf scratch;        /* one chunk body */
    stm__buf best;           /* the best block of an RMS search (code_block) */
    stm__array_mesh mesh;    /* the mesh order of point data (mesh.n = 0 without edges) */
} stm__array_set;

void stm__arrays_init(stm__array_set *set, const stm__mem *mem);
void stm__arrays_free(stm__array_set *set);

/* Builds the mesh order of point data from the edge graph (when it has edges and a
 * point array is declared), for the mesh predictors. */
stm_status stm__arrays_use_graph(stm__array_set *set, const stm__graph *graph,
                                 const stm__cells *cells, char *detail);

/* Declares an array (its checks are stm_encoder_add_array's).  num_tuples is V or the
 * cell count. */
stm_status stm__arrays_add(stm__array_set *set, const char *name, stm_association assoc,
                           stm_dtype dtype, uint32_t components, uint32_t flags,
                           uint64_t num_tuples, uint32_t *index, char *detail);
stm_status stm__arrays_set_bound(stm__array_set *set, uint32_t index, double max_error,
                                 double max_error_rel, double reference_range, char *detail);

/* A target RMS error per block (its checks are stm_encoder_set_array_target_rms's). */
stm_status stm__arrays_set_target_rms(stm__array_set *set, uint32_t index, double rms_error,
                                      double rms_error_rel, double reference_range,
                                      char *detail);

/* Copies `num_frames` frames of values; `positions_pushed` is the frames of positions
 * pushed so far (a time-varying array may run ahead of them, never behind). */
stm_status stm__arrays_push(stm__array_set *set, uint32_t index, const void *values,
                            size_t num_frames, uint64_t positions_pushed, char *detail);

/* STM_ERROR_BAD_STATE unless every static array is pushed and every time-varying one
 * holds frames [first, first + num_frames), naming the first that does not. */
stm_status stm__arrays_check_frames(const stm__array_set *set, uint64_t first,
                                    size_t num_frames, char *detail);

/* Bytes buffered per frame by the time-varying arrays (for the frame budget). */
double stm__arrays_frame_bytes(const stm__array_set *set);

/* Writes the ARRD chunk. */
stm_status stm__arrays_write_directory(const stm__array_set *set, stm__sink *sink,
                                       char *detail);
/* Writes an ASTA chunk per static array not yet written (their values are then
 * freed). */
stm_status stm__arrays_write_static(stm__array_set *set, stm__sink *sink, char *detail);
/* Codes the first `num_frames` buffered frames of every time-varying array into the
 * AVAR chunk of segment `segment`, writes it and drops those frames.  Nothing is
 * written when no array is time-varying. */
stm_status stm__arrays_write_segment(stm__array_set *set, stm__sink *sink, uint32_t segment,
                                     uint32_t num_frames, char *detail);
/* The format minor version the arrays need: 8 (format 1.8, array blocks that may use
 * residual model 1, array_codec.h) when a float array has a bound or an RMS target
 * declared, the only arrays coded on a grid, else 0 (no requirement).  The header is
 * written before any block is coded, so this is decided by the declarations, not by
 * the model each block ends up with. */
unsigned stm__arrays_format_minor(const stm__array_set *set);

/* 1 if an array is time-varying. */
int stm__arrays_any_varying(const stm__array_decl *decls, uint32_t count);

/* Adds a record to an array's figures. */
void stm__array_stats_add(stm_array_stats *stats, double *sse, const stm__array_record *r,
                          uint64_t num_values);
void stm__array_stats_finish(stm_array_stats *stats, double sse);

#endif /* STM_ARRAYS_H */
