/*
 * codec.h - the interface between the encoder and decoder and a payload codec.
 *
 * A SEGM chunk (docs/format.md) carries a payload codec id and the payload bytes; the
 * container never looks inside them.  Each codec is one table of operations, indexed
 * by its id (codec.c), as segmenter.h does for segmentations:
 *
 *   id 1  paper       the paper's PCA storage, float32 + zlib (Section 4.4)    paper/pca_codec.c
 *   id 2  quantized   the same PCA, uniformly quantized + zlib                  paper/pca_codec.c
 *   id 3  trajectory  the trajectory codec, libstm's default (docs/codec.md)   traj/traj_codec.c
 *
 * The encoder (encoder.c) buffers frames, asks its segmenter for a plan and hands each
 * planned segment to its codec's encoder, then writes what comes back as one SEGM
 * chunk.  The decoder (decoder.c) reads and parses a segment's chunk (the container's
 * job) and hands the parsed segment to the codec's decoder, which keeps it decoded for
 * any number of frame reads.  A new payload kind is one more table here.
 */
#ifndef STM_CODEC_H
#define STM_CODEC_H

#include "format/container.h"
#include "internal.h"
#include "mesh.h"
#include "params.h"
#include "segmenter.h"

typedef struct stm__codec_ops stm__codec_ops;

/* ---- encoding ---- */

/* What a codec's encoder sees of the stream, valid for the encoder's whole life. */
typedef struct stm__encoder_env {
    const stm__mem *mem;
    const stm__params *params;     /* the encoder's parameters (fixed once opened) */
    uint32_t num_vertices;
    const stm__cells *cells;
    const stm__graph *graph;       /* the edge graph of the cells */
    const uint32_t *all_vertices;  /* 0 .. V-1: the vertex list of a one-group segment */
    uint32_t threads;              /* STM_PARAM_THREADS */
} stm__encoder_env;

/* One encoded segment, as the container writes it (everything owned by the codec's
 * encoder, valid until its next encode or free). */
typedef struct stm__encoded_segment {
    const uint8_t *payload;
    size_t payload_size;
    uint64_t payload_raw_size;     /* its inflated size; = payload_size when stored */
    uint32_t num_groups;
    const uint32_t *labels;        /* the group of every vertex; NULL for one group */
    const stm__group_desc *groups; /* vertices and components of every group */
    uint32_t quant_bits;           /* the SEGM field (0 unless codec 2) */
} stm__encoded_segment;

/* Every codec's encoder starts with this.  The encoder (encoder.c) sets the targets
 * before each encode_segment: it resolves the bound once, tightens the KG target for
 * the motion target and after a miss, and takes the rounding of the placement from
 * the bound (issue 14). */
typedef struct stm__payload_encoder {
    const stm__codec_ops *ops;
    const stm__encoder_env *env;
    double target_kg;      /* percent; replaces STM_PARAM_TARGET_KG (0: the parameter) */
    double target_sted;    /* replaces STM_PARAM_TARGET_STED when > 0 (after a miss) */
    double keep_factor;    /* the trajectory codec's keep factor when > 0 (the visual
                            * default's); 0: the codec's own choice */
    int sted_decides;      /* the visual default or a STED target (not a bound): STED
                            * and the normals decide the rate, in every attempt of a
                            * segment (the trajectory codec's basis step, traj_encode.h) */
    double bound;          /* absolute error bound, STM_PARAM_MAX_ERROR[_REL] resolved; 0 */
    double bound_margin;   /* what the codec keeps in reserve of the bound */
    /* The visual default's estimate (NULL: none): given the decoded segment (tau x 3V
     * floats, frame-major; only frames t with t % probe_stride == 0 and the frames
     * before them are filled), *excess is the worst of measured / target of the
     * criteria the encoder will check (at most 1: all met).  With it, the trajectory
     * codec's KG search goes on to the coarsest step whose estimate is just below 1,
     * on the grouping it chose at the KG target. */
    stm_status (*probe)(void *ctx, const float *decoded, uint32_t stride, double *excess);
    void *probe_ctx;
    uint32_t probe_stride;
} stm__payload_encoder;

/* ---- decoding ---- */

/* What a codec's decoder sees of the stream, valid for the decoder's whole life. */
typedef struct stm__decoder_env {
    const stm__mem *mem;
    uint32_t num_vertices;
    unsigned format_minor;         /* the file's format minor version */
    const stm__cells *cells;       /* decoded before decode_segment if needs_cells */
    uint32_t threads;              /* stm_decoder_set_threads(); 0 or 1: none */
    const uint8_t *needed;         /* stm_decoder_set_vertex_subset(): 1 per vertex the
                                    * caller reads, NULL for all; a codec may skip
                                    * what no needed vertex depends on */
    uint64_t *group_counts;        /* [2]: groups decoded and skipped, counted by the
                                    * codecs that skip (stm_decoder_group_counts);
                                    * NULL: not counted (the encoder's check) */
} stm__decoder_env;

/* Every codec's decoder starts with this. */
typedef struct stm__payload_decoder {
    const stm__codec_ops *ops;
    const stm__decoder_env *env;
} stm__payload_decoder;

struct stm__codec_ops {
    uint32_t id;                   /* the SEGM codec id */
    const char *name;              /* stm_codec_name() */
    unsigned format_minor;         /* the least format minor version the payload its
                                    * encoder writes needs (the header's is at least this
                                    * and the CONN chunk's; files are at least 1.6) */
    int coded_connectivity;        /* 1: its files carry CONN encoding 2 */
    int needs_cells;               /* 1: its decoder reads the cells (decoder_env) */

    /* The rank bound of the codec: 1 if a group of nv vertices in a segment of tau
     * frames may have k components (checked when a SEGM is parsed). */
    int (*group_fits)(uint32_t nv, uint32_t tau, uint32_t k);
    /* The most vertices a segment chunk of `bytes` bytes can hold in this codec
     * (docs/format.md), so that a header's vertex count is checked against the file
     * when it is opened, before callers size their buffers by it. */
    uint64_t (*max_vertices)(uint64_t bytes);

    /* Creates the codec's encoder for a stream (STM_ERROR_OUT_OF_MEMORY, or
     * STM_ERROR_INVALID_ARGUMENT for parameters it cannot honour). */
    stm_status (*encoder_create)(const stm__codec_ops *ops, const stm__encoder_env *env,
                                 stm__payload_encoder **out, char *detail);
    /* Encodes the segment of `plan` (frames in `view`, frame 0 its first). */
    stm_status (*encode_segment)(stm__payload_encoder *e, const stm__segment_plan *plan,
                                 const stm__frames_view *view, stm__encoded_segment *out,
                                 char *detail);
    void (*encoder_free)(stm__payload_encoder *e);

    stm_status (*decoder_create)(const stm__codec_ops *ops, const stm__decoder_env *env,
                                 stm__payload_decoder **out, char *detail);
    /* Decodes the payload of a parsed segment (its pointers are valid during the call
     * only) and keeps it, replacing the segment kept before.  On failure nothing is
     * kept. */
    stm_status (*decode_segment)(stm__payload_decoder *d, const stm__segment *seg,
                                 char *detail);
    /* Frames t0 .. t0 + count - 1 of the kept segment into xyz (3V floats each).
     * Every frame is computed the same way, alone or in a batch. */
    stm_status (*read_frames)(stm__payload_decoder *d, uint32_t t0, uint32_t count,
                              float *xyz, char *detail);
    void (*decoder_free)(stm__payload_decoder *d);
};

/* The codec of a SEGM codec id, NULL if this library does not know it. */
const stm__codec_ops *stm__codec_find(uint32_t id);

/* The codec an encoder with these parameters writes: STM_PARAM_CODEC, except that
 * codec 1 with STM_PARAM_QUANT_BITS > 0 is codec 2 (as before codec 2 had an id). */
const stm__codec_ops *stm__codec_for_params(const stm__params *params);

/* stm__parse_segment's rank rule: the rule of the segment's codec; 1 (no rule) for
 * an unknown codec, whose segments fail as unsupported when they are decoded. */
int stm__codec_group_fits(uint32_t codec, uint32_t nv, uint32_t tau, uint32_t k);

/* The codecs (defined in their own folders). */
extern const stm__codec_ops stm__codec_paper;       /* id 1, paper/pca_codec.c */
extern const stm__codec_ops stm__codec_quantized;   /* id 2, paper/pca_codec.c */
extern const stm__codec_ops stm__codec_trajectory;  /* id 3, traj/traj_codec.c */

#endif /* STM_CODEC_H */
