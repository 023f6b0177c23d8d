/*
 * container.h - the .stm container of docs/format.md: header, chunks, index, trailer.
 *
 * The container knows nothing of PCA: a SEGM chunk carries a payload codec id and an
 * opaque payload, so that new codecs need no new container (codec.h has the codecs).
 */
#ifndef STM_CONTAINER_H
#define STM_CONTAINER_H

#include "internal.h"
#include "format/io_stream.h"
#include "mesh.h"
#include "params.h"

#define STM__MAGIC "\x89STM\r\n\x1a\n"
#define STM__MAGIC_SIZE 8
#define STM__HEADER_FIXED 48          /* header bytes without the parameters */
#define STM__HEADER_MAX 65536
#define STM__CHUNK_HEADER 24
#define STM__TRAILER_SIZE 16
#define STM__TRAILER_MAGIC "STME"
#define STM__INDEX_ENTRY 32
#define STM__MAX_VERTICES (1u << 30) /* the encoder's limit (stm_encoder_set_mesh) */

#define STM__TAG_CONN 0x4E4E4F43u   /* "CONN" read as a little-endian u32 */
#define STM__TAG_SEGM 0x4D474553u   /* "SEGM" */
#define STM__TAG_INDX 0x58444E49u   /* "INDX" */
#define STM__TAG_REFS 0x53464552u   /* "REFS": the reference frame (format 1.2) */

/* Fixed part of a SEGM body, before the times. */
#define STM__SEGM_FIXED 32

typedef struct stm__group_desc {
    uint32_t num_vertices;
    uint32_t components;
} stm__group_desc;

/* The segment record of format 1.2 (docs/format.md): where the coded positions sit
 * and what the encoder achieved.  Decoded coordinates are origin + coded values. */
#define STM__SEGM_RECORD_SIZE 84       /* bytes after its size field, format 1.2 */
#define STM__PLACE_FLOAT64 1u          /* placement flag: the input was float64 */
#define STM__PLACE_DISPLACEMENT 2u     /* coded values are displacements from the
                                        * reference frame of the REFS chunk */
typedef struct stm__segment_record {
    int present;                   /* 0: a segment before format 1.2 (origin 0) */
    uint32_t placement;            /* STM__PLACE_* */
    double origin[3];
    uint32_t missed;               /* STM_MISSED_* */
    double kg_num, kg_den, max_error, motion_num, motion_den, sted; /* NaN: unknown */
} stm__segment_record;

/* A parsed SEGM body.  Pointers point into the body buffer, except labels, which are
 * inflated into memory owned by the structure (NULL when there is one group). */
typedef struct stm__segment {
    uint32_t index, codec, num_frames, seg_case, num_groups, quant_bits;
    stm__segment_record record;
    uint64_t first_frame;
    /* The frames' times (stm__segment_time): a list (times_list, num_frames
     * little-endian f64) or, from format 1.6, a progression (times_list NULL): time i
     * is times_first + i * times_step. */
    const uint8_t *times_list;
    double times_first, times_step;
    stm__group_desc *groups;       /* owned */
    uint16_t *labels;              /* owned; NULL when num_groups == 1 */
    const uint8_t *payload;
    uint64_t payload_size, payload_raw_size;
} stm__segment;

/* ---- writing ---- */

/* The header: format version 1.`format_minor` (the codec's, codec.h), the vertex
 * and cell counts and the parameters (docs/format.md says which are recorded). */
stm_status stm__write_header(stm__sink *sink, uint32_t num_vertices,
                             const stm__cells *cells, const stm__params *params,
                             unsigned format_minor, char *detail);

/* Writes one chunk whose body is the concatenation of `num_parts` pieces. */
stm_status stm__write_chunk(stm__sink *sink, uint32_t tag, const void *const *parts,
                            const size_t *sizes, size_t num_parts, char *detail);

/* The CONN chunk a writer chose (stm__conn_plan_make): its encoding and, for the
 * range-coded encodings 2 to 4, their stream. */
typedef struct stm__conn_plan {
    uint32_t encoding; /* 1 zlib, 2 range coded, 3 traversal order, 4 order-keeping */
    stm__buf stream;   /* encodings 2-4: the stream after the chunk's 16 bytes */
} stm__conn_plan;

/* Chooses the CONN encoding of the cells (docs/format.md, "CONN"):
 * - `traversal` (the cells and numbering of stm__conn_trav_order, STM_PARAM_REORDER):
 *   encoding 3 when it applies (triangles only);
 * - else with `coded` (codec 3): the shorter of encoding 4 (format 1.7, triangles only)
 *   and encoding 2;
 * - encoding 1 (zlib) when none of these applies or each stream is denser than a
 *   reader believes (1024 raw bytes per coded byte plus 4096).
 * The header's minor version depends on the choice (stm__conn_plan_minor), so the
 * plan is made before the header is written. */
stm_status stm__conn_plan_make(const stm__mem *mem, const stm__cells *cells, int traversal,
                               int coded, stm__conn_plan *plan, char *detail);
/* The format minor version a file with this CONN chunk is written in: 7 for encoding 4,
 * else 6. */
unsigned stm__conn_plan_minor(const stm__conn_plan *plan);
/* Writes the CONN chunk of the plan (encoding 1 deflates the cells at `level`). */
stm_status stm__write_conn_plan(stm__sink *sink, const stm__mem *mem, const stm__cells *cells,
                                const stm__conn_plan *plan, int level, char *detail);
void stm__conn_plan_free(stm__conn_plan *plan);

/* The CONN chunk: encoding 1 (zlib, level) or, with `coded`, encoding 2 (range
 * coded, format 1.1: written with codec 3).  (stm__conn_plan_make and
 * stm__write_conn_plan are the writer's; this stays for tests of encodings 1 and 2.) */
stm_status stm__write_conn(stm__sink *sink, const stm__mem *mem, const stm__cells *cells,
                           int level, int coded, char *detail);

/* Writes a SEGM chunk in the layout of format 1.6 (the header must say 1.6): its
 * times as a progression when they are one (stm__times_progression), else the list.
 * `labels` (num_vertices entries) may be NULL when num_groups == 1.  `payload` is the
 * zlib stream of payload_raw_size bytes.  The segment's record is written when
 * seg->record.present (format 1.2). */
stm_status stm__write_segment(stm__sink *sink, const stm__mem *mem, const stm__segment *seg,
                              const double *times, uint32_t num_vertices,
                              const uint32_t *labels, int level, const uint8_t *payload,
                              size_t payload_size, char *detail);

/* Writes the REFS chunk: the file's reference frame as the body of a one-frame SEGM
 * (index 0xFFFFFFFF), which displacement segments add to their own (format 1.2). */
stm_status stm__write_reference(stm__sink *sink, const stm__mem *mem, const stm__segment *seg,
                                const double *times, uint32_t num_vertices,
                                const uint32_t *labels, int level, const uint8_t *payload,
                                size_t payload_size, char *detail);

/* One index entry, kept by the encoder for every segment it wrote. */
typedef struct stm__index_entry {
    uint64_t offset, size, first_frame;
    uint32_t num_frames;
} stm__index_entry;

/* Writes the INDX chunk (format 1.6 layout: the times as a progression when they are
 * one, else the list) and the trailer. */
stm_status stm__write_index(stm__sink *sink, const stm__mem *mem,
                            const stm__index_entry *entries, uint32_t num_segments,
                            const double *times, uint64_t num_frames, char *detail);

/* ---- reading ---- */

typedef struct stm__header {
    uint16_t major, minor;
    uint32_t header_size;
    uint32_t num_vertices;
    uint64_t num_cells, connectivity_size;
    stm__params params;
    unsigned char has_param[STM__NUM_PARAMS];
} stm__header;

stm_status stm__read_header(const stm__source *src, const stm__mem *mem, stm__header *hdr,
                            char *detail);

/* Reads and checks a chunk header at `offset`: its CRC, and that the body fits. */
stm_status stm__read_chunk_header(const stm__source *src, uint64_t offset, uint32_t *tag,
                                  uint64_t *body_size, uint32_t *body_crc, char *detail);

/* Reads a whole chunk body into `body` (resized) and checks its CRC. */
stm_status stm__read_chunk_body(const stm__source *src, uint64_t offset,
                                uint64_t body_size, uint32_t body_crc, stm__buf *body,
                                char *detail);

/* Reads the CONN chunk at `offset` into `body` and checks its CRC, its encoding and
 * its sizes against the header; *chunk_end receives the offset after it.  Decoding
 * (stm__decode_conn) can wait until the cells are needed. */
stm_status stm__read_conn_chunk(const stm__source *src, uint64_t offset,
                                const stm__header *hdr, stm__buf *body, uint64_t *chunk_end,
                                char *detail);

/* Decodes a CONN body checked by stm__read_conn_chunk into `cells` (validated;
 * STM_ERROR_CORRUPT when they do not decode or do not fit the header). */
stm_status stm__decode_conn(const stm__mem *mem, const stm__header *hdr, const stm__buf *body,
                            stm__cells *cells, char *detail);

/* The rank rule of a payload codec: 1 if a group of nv vertices in a segment of tau
 * frames may have k components (stm__codec_group_fits in codec.h). */
typedef int (*stm__group_rule)(uint32_t codec, uint32_t nv, uint32_t tau, uint32_t k);

/* Parses a SEGM body of a file of format 1.`minor` (checked structure, sizes, labels
 * and, with `rule`, the groups' ranks). */
stm_status stm__parse_segment(const stm__mem *mem, const uint8_t *body, size_t size,
                              unsigned minor, uint32_t num_vertices, stm__group_rule rule,
                              stm__segment *seg, char *detail);
/* The time of frame i of a parsed segment. */
double stm__segment_time(const stm__segment *seg, uint32_t i);

/* Format 1.6's times: 1 with *first and *step when every t[i] is exactly first + i *
 * step in double (no fused multiply-add), step > 0 (0 when n == 1); else 0 (a list).
 * A segment's progression also needs at most STM__TIMES_PER_BYTE frames per byte of
 * its payload (plus STM__TIMES_SLACK), so that a reader's work stays bounded by the
 * bytes that carry it. */
int stm__times_progression(const double *t, uint64_t n, double *first, double *step);
#define STM__TIMES_PER_BYTE 64
#define STM__TIMES_SLACK 4096
void stm__segment_free(const stm__mem *mem, stm__segment *seg);

/* The segments of a stream and the time of every frame. */
typedef struct stm__stream_index {
    stm__index_entry *segments;  /* num_segments, in file order */
    uint32_t num_segments;
    double *times;               /* num_frames */
    uint64_t num_frames;
    int truncated;               /* 1: found by scanning a stream without its index */
} stm__stream_index;

/* Reads the index of a stream whose data (the SEGM chunks) start at data_start, through
 * its trailer; when there is no trailer (a file cut short), scans the chunks from
 * data_start and keeps every complete segment (idx->truncated = 1, and `detail` says
 * how many were recovered, with status STM_OK).  A trailer that is present but fails,
 * or an index that disagrees with itself, is STM_ERROR_CORRUPT.  `body` is a scratch
 * buffer. */
stm_status stm__read_stream_index(const stm__source *src, const stm__mem *mem,
                                  unsigned minor, uint64_t data_start, uint32_t num_vertices,
                                  stm__group_rule rule, stm__buf *body,
                                  stm__stream_index *idx, char *detail);
void stm__stream_index_free(const stm__mem *mem, stm__stream_index *idx);

/* 1 if the stream ends in a trailer whose CRC checks (it was written to its end). */
int stm__has_valid_trailer(const stm__source *src);

#endif
