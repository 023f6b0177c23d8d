/*
 * encoder.c - the streaming encoder (Section 4.5, "Sequential Processing").
 *
 * Frames are copied into a buffer of at most the segmenter's window; whenever it
 * fills, the segmenter (segmenter.h) plans the segment at its front, the payload codec
 * (codec.h) encodes it, and it is written as one SEGM chunk (format/container_write.c)
 * before the buffer moves on.  Memory is therefore bounded by the window, not by the
 * length of the sequence; only the index (32 bytes per segment, 8 per frame) grows
 * with it.
 *
 * Placement and promises (format 1.2, issue 14): frames are buffered relative to an
 * origin chosen per axis from the first frame (the value of a coordinate far from 0
 * would otherwise lose its precision in float32: KG 187 % at 4e6), computed in double
 * whether they come as float32 or float64.  Every segment is decoded again by its
 * codec's decoder and measured against what was buffered; a segment that misses its
 * KG or motion target is encoded again with a tighter target, and what it finally
 * achieved is recorded in its chunk.  A miss that remains makes finish return
 * STM_WARNING_TARGET_MISSED: never a silent success.
 */
#include "codec.h"
#include "coding/conn_traversal.h"
#include "fields/arrays.h"
#include "format/container.h"
#include "metrics.h"
#include "segmenter.h"

#include <float.h>
#include <stdarg.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

enum encoder_state { ENC_NEW, ENC_MESH, ENC_OPEN, ENC_FINISHED, ENC_FAILED };

struct stm_encoder {
    stm__mem mem;
    stm__params params;
    enum encoder_state state;
    char detail[STM__DETAIL_SIZE];

    uint32_t num_vertices;
    stm__cells cells;
    stm__graph graph;
    uint32_t *all_vertices;        /* 0..V-1, the lists of the one-group case */

    stm__sink sink;
    stm__segmenter *segmenter;
    const stm__codec_ops *codec;   /* the payload codec of every segment */
    stm__encoder_env env;          /* what the codec sees of the stream */
    stm__payload_encoder *payload;

    float *buffer;                 /* allocated frames of 3V floats, grown by doubling */
    double *buffer_times;
    uint32_t capacity, allocated, buffered; /* the segmenter's window, the room, frames */

    uint8_t *buffer_f64;           /* per buffered frame: pushed as float64 */
    double *buffer_conv;           /* per buffered frame: largest |float(x - o) - (x - o)| */
    float *buffer_lo;              /* per buffered coordinate: (x - o) - (double)float(x - o),
                                    * allocated when a coordinate first needs it */

    stm__index_entry *index;
    uint32_t num_segments, index_capacity;
    double *times;                 /* every frame's time, for the index */
    uint64_t frames_pushed, times_capacity;

    /* Placement: every buffered coordinate is x - origin (format 1.2). */
    int origin_set;
    double origin[3];
    double bound;                  /* the absolute error bound, 0 without one */
    int bound_from_segment;        /* relative to the first segment's first frame */
    /* Measuring what was written: the file's first frame (relative) and its decoding,
     * the codec's decoder, one decoded frame, the labels as a parsed segment has them. */
    float *ref, *ref_decoded, *check_frame;
    uint16_t *check_labels;
    stm__decoder_env check_env;
    stm__payload_decoder *check;
    stm_error_stats stats;         /* every written segment's figures, combined */
    /* Displacement coding (format 1.2's REFS): chosen with the first segment for a
     * series that barely moves; frames are then buffered as x - x0. */
    int placement_decided, displacement;
    double *ref_abs;               /* x0 - origin, in double (3V) */
    double *ref_err;               /* decoded reference - reference (3V) */
    double ref_sse;                /* sum of ref_err^2 */
    float *ref_dhat0;              /* the decoded displacement of frame 0 (3V) */
    /* STED of every segment (its record), where the mesh has edges: the neighbourhoods
     * are built with the first segment; sted_offset is ref_abs + ref_err (3V), the
     * decoded reference, for displacement segments. */
    int sted_state;                /* 0 not yet, 1 measuring, -1 no edges */
    stm__sted sted;
    double *sted_offset;
    /* The vertex-normal error of every segment, where the mesh has faces (the visual
     * default and STM_PARAM_TARGET_NORMAL[_P95] check it): its measure, built with
     * the first segment, and the figures of the segments written so far. */
    int normal_state;              /* 0 not yet, 1 measuring, -1 no faces */
    stm__normal normal;
    double normal_sum, normal_p95, normal_max;
    uint64_t normal_counted, normal_degenerate;
    /* The visual default: the ratio of the last segment's final KG target to its
     * first, where the next segment's search starts. */
    double visual_scale;
    /* Point and cell arrays (format 1.3): declared before open, their values pushed
     * ahead of the positions and written with the segments that hold their frames. */
    stm__array_set arrays;
    /* STM_PARAM_REORDER (coding/conn_traversal.h), set when the output opens:
     * vorder[file vertex] = input vertex, corder[file cell] = input cell; NULL keeps the
     * input order.  Every frame and array pushed is permuted through them.  With
     * reorder 2, the arrays holding them (UINT32_MAX: none). */
    uint32_t *vorder, *corder;
    uint32_t original_point_ids, original_cell_ids;
};

stm_status stm_encoder_create(stm_encoder **out, const stm_allocator *allocator)
{
    stm__mem mem;
    stm_encoder *enc;
    if (!out)
        return STM_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    stm__mem_init(&mem, allocator);
    enc = (stm_encoder *)stm__alloc(&mem, sizeof(*enc));
    if (!enc)
        return STM_ERROR_OUT_OF_MEMORY;
    memset(enc, 0, sizeof(*enc));
    enc->mem = mem;
    stm__params_defaults(&enc->params);
    stm__sink_init(&enc->sink, &enc->mem);
    stm__stats_start(&enc->stats);
    stm__arrays_init(&enc->arrays, &enc->mem);
    enc->state = ENC_NEW;
    enc->original_point_ids = enc->original_cell_ids = UINT32_MAX;
    enc->visual_scale = 1;
    *out = enc;
    return STM_OK;
}

void stm_encoder_free(stm_encoder *enc)
{
    stm__mem mem;
    if (!enc)
        return;
    mem = enc->mem;
    stm__sink_abort(&enc->sink);
    if (enc->segmenter)
        enc->segmenter->ops->destroy(enc->segmenter);
    if (enc->payload)
        enc->codec->encoder_free(enc->payload);
    stm__cells_free(&mem, &enc->cells);
    stm__graph_free(&mem, &enc->graph);
    stm__free(&mem, enc->all_vertices);
    stm__free(&mem, enc->buffer);
    stm__free(&mem, enc->buffer_times);
    stm__free(&mem, enc->buffer_f64);
    stm__free(&mem, enc->buffer_conv);
    stm__free(&mem, enc->buffer_lo);
    stm__free(&mem, enc->ref_abs);
    stm__free(&mem, enc->ref_err);
    stm__free(&mem, enc->ref_dhat0);
    stm__free(&mem, enc->sted_offset);
    stm__arrays_free(&enc->arrays);
    if (enc->sted_state == 1)
        stm__sted_free(&enc->sted);
    if (enc->normal_state == 1)
        stm__normal_free(&enc->normal);
    stm__free(&mem, enc->index);
    stm__free(&mem, enc->times);
    stm__free(&mem, enc->ref);
    stm__free(&mem, enc->ref_decoded);
    stm__free(&mem, enc->check_frame);
    stm__free(&mem, enc->check_labels);
    stm__free(&mem, enc->vorder);
    stm__free(&mem, enc->corder);
    if (enc->check)
        enc->codec->decoder_free(enc->check);
    stm__free(&mem, enc);
}

const char *stm_encoder_error_detail(const stm_encoder *enc)
{
    return enc ? enc->detail : "";
}

uint64_t stm_encoder_bytes_written(const stm_encoder *enc)
{
    return enc ? enc->sink.written : 0;
}

uint64_t stm_encoder_frames_pushed(const stm_encoder *enc)
{
    return enc ? enc->frames_pushed : 0;
}

const char *stm_encoder_temporary_path(const stm_encoder *enc)
{
    return enc && enc->sink.file ? enc->sink.partial_path : NULL;
}

/* Puts the encoder in the failed state: the partial output is removed. */
static stm_status fail(stm_encoder *enc, stm_status st)
{
    enc->state = ENC_FAILED;
    stm__sink_abort(&enc->sink);
    return st;
}

static stm_status check_usable(stm_encoder *enc)
{
    if (enc->state == ENC_FAILED)
        return STM_ERROR_BAD_STATE; /* keep the detail of the original failure */
    if (enc->state == ENC_FINISHED)
        return stm__fail(enc->detail, STM_ERROR_BAD_STATE, "the encoder is finished");
    return STM_OK;
}

stm_status stm_encoder_set_param(stm_encoder *enc, stm_param param, double value)
{
    const stm__param_info *info;
    stm_status st;
    if (!enc)
        return STM_ERROR_INVALID_ARGUMENT;
    if ((st = check_usable(enc)) != STM_OK)
        return st;
    if (enc->frames_pushed > 0 || enc->state == ENC_OPEN)
        return stm__fail(enc->detail, STM_ERROR_BAD_STATE,
                         "parameters cannot change once the output is open");
    info = stm__param_lookup(param);
    if (!info)
        return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT, "unknown parameter %d",
                         (int)param);
    if (!(value >= info->min_value && value <= info->max_value) ||
        (info->integral && value != floor(value)))
        return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                         "%s = %g is invalid: it must be %s in [%g, %g]", info->name, value,
                         info->integral ? "an integer" : "a number", info->min_value,
                         info->max_value);
    if (param == STM_PARAM_QUANT_BITS && value != 0 && value < 8)
        return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                         "quant_bits = %g is invalid: 0 (float32) or 8..24", value);
    enc->params.value[stm__param_index(param)] = value;
    return STM_OK;
}

stm_status stm_encoder_get_param(const stm_encoder *enc, stm_param param, double *value)
{
    int i;
    if (!enc || !value || (i = stm__param_index(param)) < 0)
        return STM_ERROR_INVALID_ARGUMENT;
    *value = enc->params.value[i];
    return STM_OK;
}

stm_status stm_encoder_set_mesh(stm_encoder *enc, uint32_t num_vertices, size_t num_cells,
                                const uint8_t *cell_types, const uint32_t *cell_offsets,
                                const uint32_t *connectivity)
{
    stm_status st;
    uint32_t v;
    if (!enc)
        return STM_ERROR_INVALID_ARGUMENT;
    if ((st = check_usable(enc)) != STM_OK)
        return st;
    if (enc->state != ENC_NEW)
        return stm__fail(enc->detail, STM_ERROR_BAD_STATE, "the mesh is already set");
    if (num_vertices > (1u << 30))
        return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                         "%u vertices: at most 2^30 are supported", (unsigned)num_vertices);
    st = stm__cells_copy(&enc->mem, &enc->cells, num_vertices, num_cells, cell_types,
                         cell_offsets, connectivity, enc->detail);
    if (st != STM_OK)
        return st;
    st = stm__graph_build(&enc->mem, &enc->graph, num_vertices, enc->cells.num_cells,
                          enc->cells.types, enc->cells.offsets, enc->cells.points);
    enc->all_vertices = (uint32_t *)stm__alloc_array(&enc->mem, num_vertices,
                                                     sizeof(uint32_t));
    if (st != STM_OK || !enc->all_vertices) {
        stm__cells_free(&enc->mem, &enc->cells);
        stm__graph_free(&enc->mem, &enc->graph);
        stm__free(&enc->mem, enc->all_vertices);
        enc->all_vertices = NULL;
        return stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (mesh)");
    }
    for (v = 0; v < num_vertices; v++)
        enc->all_vertices[v] = v;
    enc->num_vertices = num_vertices;
    enc->state = ENC_MESH;
    return STM_OK;
}

stm_status stm_encoder_set_triangles(stm_encoder *enc, uint32_t num_vertices,
                                     size_t num_triangles, const uint32_t *triangles)
{
    uint8_t *types;
    uint32_t *offsets;
    size_t t;
    stm_status st;
    if (!enc)
        return STM_ERROR_INVALID_ARGUMENT;
    if (num_triangles > 0 && !triangles)
        return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT, "triangles is NULL");
    if (num_triangles >= UINT32_MAX / 3)
        return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT, "too many triangles");
    types = (uint8_t *)stm__alloc(&enc->mem, num_triangles + 1);
    offsets = (uint32_t *)stm__alloc_array(&enc->mem, num_triangles + 1, sizeof(uint32_t));
    if (!types || !offsets) {
        stm__free(&enc->mem, types);
        stm__free(&enc->mem, offsets);
        return stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (mesh)");
    }
    for (t = 0; t <= num_triangles; t++) {
        types[t] = STM_CELL_TRIANGLE;
        offsets[t] = (uint32_t)(3 * t);
    }
    st = stm_encoder_set_mesh(enc, num_vertices, num_triangles, types, offsets, triangles);
    stm__free(&enc->mem, types);
    stm__free(&enc->mem, offsets);
    return st;
}

/* The segmenter of STM_PARAM_MODE. */
static stm_status create_segmenter(stm_encoder *enc)
{
    switch (stm__param_u32(&enc->params, STM_PARAM_MODE)) {
    case STM_MODE_ADAPTIVE:
        return stm__segmenter_adaptive_create(&enc->mem, &enc->params, &enc->graph,
                                              &enc->segmenter);
    case STM_MODE_LONG:
        return stm__segmenter_long_create(&enc->mem, &enc->params, &enc->graph,
                                          stm__arrays_frame_bytes(&enc->arrays),
                                          &enc->segmenter);
    default:
        return stm__segmenter_fixed_create(&enc->mem, &enc->params, &enc->graph,
                                           &enc->segmenter);
    }
}

/* The rate controls the paper's codecs would not honour.  Their rate is set by omega
 * (and quant_bits); a KG, STED or motion target, a step or a bound asked of them was
 * ignored without a word before 0.4.0 (issue 14's audit: --codec paper --target-kg 0.1
 * gave KG 9.7 % and exit status 0), so any of them away from its default is refused.
 * Returns the name of the first one, or NULL. */
static const char *unhonoured_control(const stm_encoder *enc)
{
    static const stm_param controls[] = {STM_PARAM_TARGET_KG, STM_PARAM_TARGET_STED,
                                         STM_PARAM_STEP, STM_PARAM_MAX_ERROR,
                                         STM_PARAM_MAX_ERROR_REL, STM_PARAM_TARGET_MOTION,
                                         STM_PARAM_TARGET_NORMAL,
                                         STM_PARAM_TARGET_NORMAL_P95};
    size_t i;
    if (enc->codec->id == STM_CODEC_TRAJECTORY)
        return NULL;
    for (i = 0; i < sizeof controls / sizeof controls[0]; i++) {
        const stm__param_info *info = stm__param_lookup(controls[i]);
        if (stm__param_get(&enc->params, controls[i]) != info->default_value)
            return info->name;
    }
    return NULL;
}

/* Common part of the two open calls, after the sink is set up. */
/* STM_PARAM_REORDER: the cells and the numbering of the traversal (conn_traversal.h)
 * replace the input's, the edge graph is built again, and with reorder 2 the arrays of
 * the original ids are declared (after the caller's).  Before the codec sees the mesh. */
static stm_status apply_reorder(stm_encoder *enc)
{
    unsigned mode = stm__param_u32(&enc->params, STM_PARAM_REORDER);
    stm__cells cells;
    stm_status st;
    if (mode == 0)
        return STM_OK;
    st = stm__conn_trav_order(&enc->mem, &enc->cells, &cells, &enc->vorder, &enc->corder,
                              enc->detail);
    if (st != STM_OK)
        return st;
    stm__cells_free(&enc->mem, &enc->cells);
    enc->cells = cells;
    stm__graph_free(&enc->mem, &enc->graph);
    st = stm__graph_build(&enc->mem, &enc->graph, enc->num_vertices, cells.num_cells,
                          cells.types, cells.offsets, cells.points);
    if (st != STM_OK)
        return stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (mesh)");
    if (mode == 2) {
        st = stm__arrays_add(&enc->arrays, "stm_original_point_ids", STM_POINT_DATA,
                             STM_DTYPE_UINT32, 1, STM_ARRAY_STATIC, enc->num_vertices,
                             &enc->original_point_ids, enc->detail);
        if (st == STM_OK && cells.num_cells)
            st = stm__arrays_add(&enc->arrays, "stm_original_cell_ids", STM_CELL_DATA,
                                 STM_DTYPE_UINT32, 1, STM_ARRAY_STATIC,
                                 (uint64_t)cells.num_cells, &enc->original_cell_ids,
                                 enc->detail);
    }
    return st;
}

static stm_status start_output(stm_encoder *enc)
{
    stm__conn_plan conn;
    unsigned minor;
    stm_status st;
    size_t frame_floats = 3 * (size_t)enc->num_vertices;
    const char *unhonoured;
    enc->codec = stm__codec_for_params(&enc->params);
    unhonoured = unhonoured_control(enc);
    if (unhonoured)
        return fail(enc, stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                                   "%s applies to the trajectory codec only: the %s codec's "
                                   "rate is set by omega%s, and its figures are recorded "
                                   "but promise nothing",
                                   unhonoured, stm_codec_name((stm_codec)enc->codec->id),
                                   enc->codec->id == STM_CODEC_QUANTIZED ? " and quant_bits"
                                                                         : ""));
    if ((stm__param_get(&enc->params, STM_PARAM_TARGET_NORMAL) > 0 ||
         stm__param_get(&enc->params, STM_PARAM_TARGET_NORMAL_P95) > 0) &&
        (stm__param_get(&enc->params, STM_PARAM_STEP) > 0 ||
         stm__param_get(&enc->params, STM_PARAM_MAX_ERROR) > 0 ||
         stm__param_get(&enc->params, STM_PARAM_MAX_ERROR_REL) > 0))
        return fail(enc, stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                                   "target_normal%s works with the KG or STED target or the "
                                   "visual default; a fixed step or an error bound sets the "
                                   "step itself",
                                   stm__param_get(&enc->params, STM_PARAM_TARGET_NORMAL) > 0
                                       ? ""
                                       : "_p95"));
    st = apply_reorder(enc);
    if (st != STM_OK)
        return fail(enc, st);
    enc->env.mem = &enc->mem;
    enc->env.params = &enc->params;
    enc->env.num_vertices = enc->num_vertices;
    enc->env.cells = &enc->cells;
    enc->env.graph = &enc->graph;
    enc->env.all_vertices = enc->all_vertices;
    enc->env.threads = stm__param_u32(&enc->params, STM_PARAM_THREADS);
    st = enc->codec->encoder_create(enc->codec, &enc->env, &enc->payload, enc->detail);
    if (st != STM_OK)
        return fail(enc, st);
    st = create_segmenter(enc);
    if (st != STM_OK)
        return fail(enc, stm__fail(enc->detail, st, "out of memory (segmenter)"));
    enc->capacity = enc->segmenter->ops->max_buffered(enc->segmenter);
    /* The buffer grows to the window as frames come: a short sequence never holds
     * the room of a long block (512 frames). */
    enc->allocated = enc->capacity < 8 ? enc->capacity : 8;
    enc->buffer = (float *)stm__alloc_array(&enc->mem, frame_floats,
                                            (size_t)enc->allocated * sizeof(float));
    enc->buffer_times = (double *)stm__alloc_array(&enc->mem, enc->allocated, sizeof(double));
    enc->buffer_f64 = (uint8_t *)stm__alloc(&enc->mem, enc->allocated);
    enc->buffer_conv = (double *)stm__alloc_array(&enc->mem, enc->allocated, sizeof(double));
    enc->ref = (float *)stm__alloc_array(&enc->mem, frame_floats, sizeof(float));
    enc->ref_decoded = (float *)stm__alloc_array(&enc->mem, frame_floats, sizeof(float));
    enc->check_frame = (float *)stm__alloc_array(&enc->mem, frame_floats, sizeof(float));
    enc->check_labels = (uint16_t *)stm__alloc_array(&enc->mem, enc->num_vertices,
                                                     sizeof(uint16_t));
    if (!enc->buffer || !enc->buffer_times || !enc->buffer_f64 || !enc->buffer_conv ||
        !enc->ref || !enc->ref_decoded || !enc->check_frame || !enc->check_labels)
        return fail(enc, stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY,
                                   "out of memory: a block of %u frames of %u vertices",
                                   enc->allocated, enc->num_vertices));
    enc->check_env.mem = &enc->mem;
    enc->check_env.num_vertices = enc->num_vertices;
    enc->check_env.cells = &enc->cells;
    st = enc->codec->decoder_create(enc->codec, &enc->check_env, &enc->check, enc->detail);
    if (st != STM_OK)
        return fail(enc, st);
    enc->state = ENC_OPEN;
    /* The CONN encoding (stm__conn_plan_make): 3 for a reordered mesh of triangles,
     * else the shorter of 4 and 2 with codec 3.  Coded first, since the header's
     * version depends on it and on the codec: format 1.8 for codec 3 (its entropy
     * model 1, library 0.12.0), else 1.7 for encoding 4 (library 0.11.0), else 1.6
     * (library 0.9.0), whose SEGM, REFS and INDX chunks say how their times are stored,
     * a progression when they are one.  What 1.2 to 1.5 added (segment records,
     * arrays, encoding 3, quadratic cells) is all allowed in 1.6. */
    st = stm__conn_plan_make(&enc->mem, &enc->cells, enc->vorder != NULL,
                             enc->codec->coded_connectivity, &conn, enc->detail);
    if (st != STM_OK)
        return fail(enc, st);
    /* The least minor version of what the file holds: the CONN encoding's, the
     * codec's (1.8 for codec 3's model 1), and 1.8 for a bounded (or RMS-targeted)
     * float array, whose blocks may use residual model 1 (stm__arrays_format_minor;
     * issue 15). */
    minor = stm__conn_plan_minor(&conn);
    if (enc->codec->format_minor > minor)
        minor = enc->codec->format_minor;
    if (stm__arrays_format_minor(&enc->arrays) > minor)
        minor = stm__arrays_format_minor(&enc->arrays);
    enc->check_env.format_minor = minor;
    st = stm__write_header(&enc->sink, enc->num_vertices, &enc->cells, &enc->params, minor,
                           enc->detail);
    if (st == STM_OK)
        st = stm__write_conn_plan(&enc->sink, &enc->mem, &enc->cells, &conn,
                                  (int)stm__param_u32(&enc->params, STM_PARAM_ZLIB_LEVEL),
                                  enc->detail);
    stm__conn_plan_free(&conn);
    if (st == STM_OK && enc->arrays.count)
        st = stm__arrays_use_graph(&enc->arrays, &enc->graph, &enc->cells, enc->detail);
    if (st == STM_OK && enc->arrays.count)
        st = stm__arrays_write_directory(&enc->arrays, &enc->sink, enc->detail);
    if (st == STM_OK && enc->original_point_ids != UINT32_MAX)
        st = stm__arrays_push(&enc->arrays, enc->original_point_ids, enc->vorder, 1, 0,
                              enc->detail);
    if (st == STM_OK && enc->original_cell_ids != UINT32_MAX)
        st = stm__arrays_push(&enc->arrays, enc->original_cell_ids, enc->corder, 1, 0,
                              enc->detail);
    return st == STM_OK ? STM_OK : fail(enc, st);
}

static stm_status check_can_open(stm_encoder *enc)
{
    stm_status st = check_usable(enc);
    if (st != STM_OK)
        return st;
    if (enc->state == ENC_NEW)
        return stm__fail(enc->detail, STM_ERROR_BAD_STATE,
                         "set the mesh before opening the output");
    if (enc->state != ENC_MESH)
        return stm__fail(enc->detail, STM_ERROR_BAD_STATE, "an output is already open");
    return STM_OK;
}

stm_status stm_encoder_open_file(stm_encoder *enc, const char *path)
{
    stm_status st;
    if (!enc || !path)
        return enc ? stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT, "path is NULL")
                   : STM_ERROR_INVALID_ARGUMENT;
    if ((st = check_can_open(enc)) != STM_OK)
        return st;
    st = stm__sink_open_file(&enc->sink, path, enc->detail);
    if (st != STM_OK)
        return st;
    return start_output(enc);
}

stm_status stm_encoder_open_callback(stm_encoder *enc, stm_write_fn write, void *opaque)
{
    stm_status st;
    if (!enc || !write)
        return enc ? stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT, "write is NULL")
                   : STM_ERROR_INVALID_ARGUMENT;
    if ((st = check_can_open(enc)) != STM_OK)
        return st;
    stm__sink_open_callback(&enc->sink, write, opaque);
    return start_output(enc);
}

/* Appends an index entry (the index grows by doubling). */
static stm_status add_index_entry(stm_encoder *enc, const stm__index_entry *e)
{
    if (enc->num_segments == enc->index_capacity) {
        uint32_t cap = enc->index_capacity ? 2 * enc->index_capacity : 64;
        stm__index_entry *grown =
            (stm__index_entry *)stm__alloc_array(&enc->mem, cap, sizeof(*grown));
        if (!grown)
            return stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (index)");
        if (enc->num_segments)
            memcpy(grown, enc->index, enc->num_segments * sizeof(*grown));
        stm__free(&enc->mem, enc->index);
        enc->index = grown;
        enc->index_capacity = cap;
    }
    enc->index[enc->num_segments++] = *e;
    return STM_OK;
}

/* The spacing of float32 at magnitude m (m > 0). */
static double f32_spacing(double m)
{
    int e;
    if (!(m > FLT_MIN))
        return FLT_MIN * FLT_EPSILON;
    frexp(m, &e);
    return ldexp(1.0, e - 24);
}

/* 1 if the stream's rate control is the KG target (the trajectory codec with no STED
 * target, no step and no bound): the one the motion target tightens. */
static int kg_mode(const stm_encoder *enc)
{
    return enc->codec->id == STM_CODEC_TRAJECTORY &&
           stm__param_get(&enc->params, STM_PARAM_STEP) == 0 &&
           stm__param_get(&enc->params, STM_PARAM_TARGET_STED) == 0 && enc->bound == 0;
}

/* 1 if the stream's rate control is the STED target (the trajectory codec with a STED
 * target and no step or bound). */
static int sted_mode(const stm_encoder *enc)
{
    return enc->codec->id == STM_CODEC_TRAJECTORY &&
           stm__param_get(&enc->params, STM_PARAM_STEP) == 0 &&
           stm__param_get(&enc->params, STM_PARAM_TARGET_STED) > 0 && enc->bound == 0;
}

/* The KG target of the KG rate control: the caller's, or, with the visual default,
 * STM_VISUAL_KG, where its search starts and which it keeps too. */
static double kg_target(const stm_encoder *enc)
{
    double t = stm__param_get(&enc->params, STM_PARAM_TARGET_KG);
    return t > 0 ? t : STM_VISUAL_KG;
}

/* 1 with the visual default: the trajectory codec with no rate control set (stm.h). */
static int visual_mode(const stm_encoder *enc)
{
    return kg_mode(enc) && stm__param_get(&enc->params, STM_PARAM_TARGET_KG) == 0 &&
           stm__param_get(&enc->params, STM_PARAM_MAX_ERROR) == 0 &&
           stm__param_get(&enc->params, STM_PARAM_MAX_ERROR_REL) == 0;
}

/* The vertex-normal targets a segment is checked against (0: none): the caller's, or
 * the visual default's. */
static void normal_targets(const stm_encoder *enc, double *mean, double *p95)
{
    int visual = visual_mode(enc);
    *mean = stm__param_get(&enc->params, STM_PARAM_TARGET_NORMAL);
    *p95 = stm__param_get(&enc->params, STM_PARAM_TARGET_NORMAL_P95);
    if (visual && *mean == 0)
        *mean = STM_VISUAL_NORMAL_MEAN;
    if (visual && *p95 == 0)
        *p95 = STM_VISUAL_NORMAL_P95;
    if (!kg_mode(enc) && !sted_mode(enc))
        *mean = *p95 = 0; /* refused at open */
}

/* Starts the normal error of a segment: builds the faces with the first segment
 * (*with_normal = 0 where the mesh has none, or nothing asks for it). */
static stm_status start_normal(stm_encoder *enc, int *with_normal)
{
    double mean, p95;
    stm_status st;
    *with_normal = 0;
    normal_targets(enc, &mean, &p95);
    if (mean == 0 && p95 == 0)
        return STM_OK;
    if (enc->normal_state == 0) {
        enc->normal_state = -1;
        st = stm__normal_init(&enc->normal, &enc->mem, enc->num_vertices, &enc->cells);
        if (st != STM_OK)
            return stm__fail(enc->detail, st, "out of memory: the faces of %u vertices",
                             enc->num_vertices);
        if (enc->normal.faceless == enc->num_vertices)
            stm__normal_free(&enc->normal);
        else
            enc->normal_state = 1;
    }
    if (enc->normal_state != 1)
        return STM_OK;
    stm__normal_reset(&enc->normal);
    *with_normal = 1;
    return STM_OK;
}

/* Builds the STED neighbourhoods once, with the first segment (or the reference
 * frame): sted_state 1, or -1 where the mesh has no edges or they would not fit. */
static stm_status ensure_sted(stm_encoder *enc)
{
    stm_status st;
    if (enc->sted_state == 0) {
        enc->sted_state = -1;
        if (enc->graph.num_edges == 0)
            return STM_OK;
        /* A regular triangle mesh lists about 10 edge ids per edge, a tetrahedral one
         * about 30; high valence (a fan) grows them with its square: STED is then not
         * recorded (NaN) rather than the encode failing for want of memory, unless
         * STED is the target (the codec's search needs them anyway). */
        st = stm__sted_init(&enc->sted, &enc->mem, &enc->graph,
                            sted_mode(enc) ? 0 : 64 * enc->graph.num_edges + 4096);
        if (st == STM_ERROR_UNSUPPORTED)
            return STM_OK;
        if (st != STM_OK)
            return stm__fail(enc->detail, st, "out of memory: the STED neighbourhoods of "
                             "%u vertices", enc->num_vertices);
        enc->sted_state = 1;
    }
    return STM_OK;
}

/* Starts the STED of a segment (*with_sted = 1) where the mesh has edges and frame 0
 * of the segment has an extent.  Positions of a displacement segment are the
 * reference plus the buffered displacement, decoded: the decoded reference plus the
 * decoded displacement. */
static stm_status start_sted(stm_encoder *enc, const stm__segment_plan *plan, int displaced,
                             int *with_sted)
{
    stm_status st = ensure_sted(enc);
    *with_sted = 0;
    if (st != STM_OK || enc->sted_state != 1)
        return st;
    st = stm__sted_begin(&enc->sted, plan->num_frames, enc->buffer,
                         displaced ? enc->ref_abs : NULL, displaced ? enc->sted_offset : NULL);
    if (st == STM_ERROR_INVALID_ARGUMENT)
        return STM_OK; /* frame 0 is one point: STED has no length scale, NaN stays */
    if (st != STM_OK)
        return stm__fail(enc->detail, st, "out of memory (STED)");
    *with_sted = 1;
    return STM_OK;
}

/* Decodes the encoded segment with the codec's own decoder and measures it against
 * the buffered frames (and, from the file's first frame, the motion). */
static stm_status measure_segment(stm_encoder *enc, const stm__segment_plan *plan,
                                  const stm__encoded_segment *out, int displaced,
                                  stm__error_sums *sums, double *sted,
                                  stm_normal_error *normal)
{
    int with_sted, with_normal;
    stm__segment seg;
    size_t frame_floats = 3 * (size_t)enc->num_vertices;
    uint32_t t, v;
    stm_status st;
    memset(&seg, 0, sizeof(seg));
    seg.index = enc->num_segments;
    seg.codec = enc->codec->id;
    seg.num_frames = plan->num_frames;
    seg.seg_case = plan->seg_case;
    seg.num_groups = out->num_groups;
    seg.quant_bits = out->quant_bits;
    seg.groups = (stm__group_desc *)out->groups;
    if (out->num_groups > 1) {
        for (v = 0; v < enc->num_vertices; v++)
            enc->check_labels[v] = (uint16_t)out->labels[v];
        seg.labels = enc->check_labels;
    }
    seg.payload = out->payload;
    seg.payload_size = out->payload_size;
    seg.payload_raw_size = out->payload_raw_size;
    st = enc->check->ops->decode_segment(enc->check, &seg, enc->detail);
    if (st != STM_OK)
        return st;
    *sted = NAN;
    st = start_sted(enc, plan, displaced, &with_sted);
    if (st == STM_OK)
        st = start_normal(enc, &with_normal);
    if (st != STM_OK)
        return st;
    memset(normal, 0, sizeof(*normal));
    normal->mean_deg = normal->p95_deg = normal->max_deg = NAN;
    memset(sums, 0, sizeof(*sums));
    for (t = 0; t < plan->num_frames; t++) {
        const float *orig = enc->buffer + t * frame_floats;
        st = enc->check->ops->read_frames(enc->check, t, 1, enc->check_frame, enc->detail);
        if (st != STM_OK)
            return st;
        if (enc->num_segments == 0 && t == 0) {
            if (displaced) {
                /* The file's first frame as decoded: reference plus displacement. */
                size_t i;
                memcpy(enc->ref_dhat0, enc->check_frame, frame_floats * sizeof(float));
                for (i = 0; i < frame_floats; i++)
                    enc->ref_decoded[i] = (float)(enc->ref_abs[i] + enc->ref_err[i] +
                                                  (double)enc->check_frame[i]);
            } else {
                memcpy(enc->ref_decoded, enc->check_frame, frame_floats * sizeof(float));
                if (enc->displacement) {
                    /* Later displacement segments measure their motion from it. */
                    size_t i;
                    for (i = 0; i < frame_floats; i++)
                        enc->ref_dhat0[i] = (float)((double)enc->ref_decoded[i] -
                                                    enc->ref_abs[i] - enc->ref_err[i]);
                }
            }
        }
        if (displaced)
            stm__error_sums_add_displaced(sums, enc->num_vertices, orig, enc->check_frame,
                                          enc->ref_abs, enc->ref_err, enc->ref_dhat0);
        else
            stm__error_sums_add(sums, enc->num_vertices, orig, enc->check_frame, enc->ref,
                                enc->ref_decoded);
        if (with_sted)
            stm__sted_add(&enc->sted, enc->check_frame);
        if (with_normal)
            stm__normal_add(&enc->normal, orig, displaced ? enc->ref_abs : NULL,
                            enc->check_frame, displaced ? enc->sted_offset : NULL);
    }
    if (with_sted)
        *sted = stm__sted_value(&enc->sted, NULL, NULL);
    if (with_normal)
        stm__normal_value(&enc->normal, normal);
    return STM_OK;
}

/* The visual default's estimate during the codec's search (codec.h,
 * stm__payload_encoder.probe): STED (stm__sted_estimate) and the vertex normals of
 * every stride-th frame of the decoded segment, against the targets measure_segment
 * checks on every frame afterwards. */
typedef struct visual_probe_ctx {
    stm_encoder *enc;
    const stm__segment_plan *plan;
    int displaced, with_sted, with_normal;
    double normal_mean, normal_p95;
    double bias; /* the estimate is multiplied by it (1; more after a miss) */
} visual_probe_ctx;

/* The frames of a segment the estimate takes: every stride-th, so that about
 * VISUAL_PROBE_WORK vertex-frames (and at least VISUAL_PROBE_FRAMES frames) are
 * measured.  (chicken, 3030 vertices: every 10th of 400 frames put the normals' 95th
 * percentile 4 % below what every frame gave and missed, every 8th did not; bone, 754
 * vertices and 400 frames, took 0.63 s with every frame, 0.51 with every 2nd, where the
 * encodes before the search took 0.56.) */
#define VISUAL_PROBE_FRAMES 40
#define VISUAL_PROBE_WORK 150000.0

static uint32_t probe_stride(const stm_encoder *enc, uint32_t num_frames)
{
    double frames = VISUAL_PROBE_WORK / (enc->num_vertices > 0 ? enc->num_vertices : 1);
    uint32_t stride;
    if (frames < VISUAL_PROBE_FRAMES)
        frames = VISUAL_PROBE_FRAMES;
    stride = (uint32_t)((double)num_frames / frames);
    return stride > 1 ? stride : 1;
}

static stm_status visual_probe(void *ctx, const float *decoded, uint32_t stride,
                               double *excess)
{
    visual_probe_ctx *p = (visual_probe_ctx *)ctx;
    stm_encoder *enc = p->enc;
    double worst = 0;
    if (p->with_sted) {
        double sted = 0;
        stm_status st = stm__sted_estimate(&enc->sted, decoded, stride, &sted);
        if (st != STM_OK)
            return stm__fail(enc->detail, st, "out of memory (STED)");
        if (sted / STM_VISUAL_STED > worst)
            worst = sted / STM_VISUAL_STED;
    }
    if (p->with_normal) {
        stm_normal_error ne;
        stm_status st = stm__normal_estimate(&enc->normal, enc->buffer,
                                             p->displaced ? enc->ref_abs : NULL, decoded,
                                             p->displaced ? enc->sted_offset : NULL,
                                             p->plan->num_frames, stride, &ne);
        if (st != STM_OK)
            return stm__fail(enc->detail, st, "out of memory (vertex normals)");
        if (ne.counted && p->normal_mean > 0 && ne.mean_deg / p->normal_mean > worst)
            worst = ne.mean_deg / p->normal_mean;
        if (ne.counted && p->normal_p95 > 0 && ne.p95_deg / p->normal_p95 > worst)
            worst = ne.p95_deg / p->normal_p95;
    }
    *excess = worst * p->bias;
    return STM_OK;
}

/* The keep factor of the visual default (traj_rate.c's KEEP_FACTOR is 4): at STED
 * 0.01 with the KG search, 64 took 1.239 bpvf on samba against 1.334 with 4, 1.991
 * against 2.315 on vellum-cloth, 1.972 against 2.085 on horse-gallop (16: 1.270, 2.313,
 * 1.989). */
#define VISUAL_KEEP_FACTOR 64
/* What the visual default's search asks below a target it missed. */
#define VISUAL_MARGIN 0.95

/* The most a segment is encoded again after a miss. */
#define MAX_RETRIES 3

/* Displacement coding: below this ratio of the RMS motion (from frame 0) to the RMS
 * spread of the shape, and with the share of the squared KG budget the reference
 * frame gets (docs/codec.md; measured in numpy on series with their motion scaled by
 * 1e-4 at the 5 % motion target: 0.13, 0.08 and 0.08 bpvf for the beam, samba and a
 * rigid body against 0.89, 0.25 and 0.21 for one stream with a tightened target; at
 * 1e-6 the only way that kept the motion). */
#define DISPLACEMENT_RHO 0.1
#define REFERENCE_SHARE 0.8

/* The sums of the buffered frames of a plan as they are (no decoding). */
static void plan_sums(const stm_encoder *enc, const stm__segment_plan *plan, int displaced,
                      stm__error_sums *pre)
{
    size_t frame_floats = 3 * (size_t)enc->num_vertices;
    uint32_t t;
    memset(pre, 0, sizeof(*pre));
    for (t = 0; t < plan->num_frames; t++) {
        const float *y = enc->buffer + t * frame_floats;
        if (displaced)
            stm__error_sums_add_displaced(pre, enc->num_vertices, y, y, enc->ref_abs,
                                          enc->ref_err, NULL);
        else
            stm__error_sums_add(pre, enc->num_vertices, y, y, enc->ref, enc->ref);
    }
}

/* 1 if the segment moves less than DISPLACEMENT_RHO of its spread from frame 0 (its
 * buffered frames as they are: positions before displacement coding starts,
 * displacements after), and, once the reference is coded, if its error leaves the
 * displacement a tenth of the KG budget at least (a shape whose spread shrinks later
 * could not keep its KG target on the reference's error). */
static int wants_displacement(const stm_encoder *enc, const stm__segment_plan *plan)
{
    stm__error_sums pre;
    double t = kg_target(enc) / 100.0;
    plan_sums(enc, plan, enc->displacement, &pre);
    if (!(pre.kg_den > 0 && pre.motion_den > 0 &&
          pre.motion_den < DISPLACEMENT_RHO * DISPLACEMENT_RHO * pre.kg_den))
        return 0;
    return !enc->displacement ||
           (double)plan->num_frames * enc->ref_sse <= 0.9 * t * t * pre.kg_den;
}

/* The KG target of the codec for a segment: the KG target, tightened to keep the
 * motion error within its target; for displacement segments the target on the
 * displacement's own spread that leaves the reference frame its share. */
static double initial_target(const stm_encoder *enc, const stm__segment_plan *plan,
                             int displaced, double target_kg, double target_motion)
{
    stm__error_sums pre;
    double kg = target_kg, budget;
    plan_sums(enc, plan, displaced, &pre);
    if (!displaced) {
        /* sse <= (m/100)^2 motion_den, and KG = 100 sqrt(sse / kg_den). */
        if (target_motion > 0 && pre.motion_den > 0 && pre.kg_den > 0) {
            double kg_motion = target_motion * sqrt(pre.motion_den / pre.kg_den);
            if (kg_motion < kg)
                kg = kg_motion;
        }
        return kg;
    }
    /* The squared error of the positions is the reference's (every frame) plus the
     * displacement's: the budget of the displacement is what the reference leaves, and
     * at most what the motion target allows. */
    budget = target_kg * target_kg / 1e4 * pre.kg_den - (double)plan->num_frames * enc->ref_sse;
    if (target_motion > 0 && target_motion * target_motion / 1e4 * pre.motion_den < budget)
        budget = target_motion * target_motion / 1e4 * pre.motion_den;
    {
        /* As a KG target on the displacement's own spread (the codec's view). */
        stm__error_sums own;
        size_t frame_floats = 3 * (size_t)enc->num_vertices;
        uint32_t t;
        memset(&own, 0, sizeof(own));
        for (t = 0; t < plan->num_frames; t++)
            stm__error_sums_add(&own, enc->num_vertices, enc->buffer + t * frame_floats,
                                enc->buffer + t * frame_floats, NULL, NULL);
        if (!(budget > 0) || !(own.kg_den > 0))
            return 1e-6;
        return 100.0 * sqrt(budget / own.kg_den);
    }
}

/* Chooses displacement coding with the first segment: codes frame 0 as the reference
 * (one frame, REFERENCE_SHARE of the squared KG budget), writes it as the REFS chunk,
 * and turns the buffered frames into displacements from it. */
static stm_status start_displacement(stm_encoder *enc)
{
    size_t frame_floats = 3 * (size_t)enc->num_vertices, i;
    stm__segment_plan one;
    stm__frames_view view;
    stm__encoded_segment out;
    stm__segment seg;
    stm__error_sums sums;
    double time0 = enc->buffer_times[0], mean_target, p95_target;
    uint32_t t;
    int attempt;
    stm_status st;
    enc->ref_abs = (double *)stm__alloc_array(&enc->mem, frame_floats, sizeof(double));
    enc->ref_err = (double *)stm__alloc_array(&enc->mem, frame_floats, sizeof(double));
    enc->ref_dhat0 = (float *)stm__alloc_array(&enc->mem, frame_floats, sizeof(float));
    if (!enc->ref_abs || !enc->ref_err || !enc->ref_dhat0)
        return stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (reference)");
    for (i = 0; i < frame_floats; i++)
        enc->ref_abs[i] = (double)enc->buffer[i] + (enc->buffer_lo ? enc->buffer_lo[i] : 0.0);
    memset(&one, 0, sizeof(one));
    one.num_frames = 1;
    one.num_groups = 1;
    view.frames = enc->buffer;
    view.stride = frame_floats;
    view.tau = 1;
    view.num_vertices = enc->num_vertices;
    enc->payload->target_kg = sqrt(REFERENCE_SHARE) * kg_target(enc);
    for (attempt = 0;; attempt++) {
        stm_normal_error ne;
        double ratio = 1;
        int with_normal;
        memset(&out, 0, sizeof(out));
        st = enc->codec->encode_segment(enc->payload, &one, &view, &out, enc->detail);
        if (st != STM_OK)
            return st;
        /* Its decoding, as a reader gets it. */
        memset(&seg, 0, sizeof(seg));
        seg.index = UINT32_MAX;
        seg.codec = enc->codec->id;
        seg.num_frames = 1;
        seg.num_groups = out.num_groups;
        seg.quant_bits = out.quant_bits;
        seg.groups = (stm__group_desc *)out.groups;
        if (out.num_groups > 1) {
            for (i = 0; i < enc->num_vertices; i++)
                enc->check_labels[i] = (uint16_t)out.labels[i];
            seg.labels = enc->check_labels;
        }
        seg.payload = out.payload;
        seg.payload_size = out.payload_size;
        seg.payload_raw_size = out.payload_raw_size;
        st = enc->check->ops->decode_segment(enc->check, &seg, enc->detail);
        if (st == STM_OK)
            st = enc->check->ops->read_frames(enc->check, 0, 1, enc->check_frame,
                                              enc->detail);
        if (st == STM_OK)
            st = start_normal(enc, &with_normal);
        if (st == STM_OK && visual_mode(enc))
            st = ensure_sted(enc);
        if (st != STM_OK)
            return st;
        if (attempt == MAX_RETRIES)
            break;
        /* Every frame's error is the reference's plus the displacement's: the
         * reference gets half of the visual default's STED and of each normal target
         * (the figures are checked on every segment afterwards). */
        if (visual_mode(enc) && enc->sted_state == 1 &&
            stm__sted_begin(&enc->sted, 1, enc->buffer, NULL, NULL) == STM_OK) {
            double sted_ref;
            stm__sted_add(&enc->sted, enc->check_frame);
            sted_ref = stm__sted_value(&enc->sted, NULL, NULL);
            if (sted_ref > 0.5 * STM_VISUAL_STED)
                ratio = 0.5 * STM_VISUAL_STED / sted_ref;
        }
        if (with_normal) {
            stm__normal_add(&enc->normal, enc->buffer, NULL, enc->check_frame, NULL);
            stm__normal_value(&enc->normal, &ne);
        } else {
            memset(&ne, 0, sizeof(ne));
        }
        normal_targets(enc, &mean_target, &p95_target);
        if (mean_target > 0 && ne.counted && ne.mean_deg > 0.5 * mean_target &&
            0.5 * mean_target / ne.mean_deg < ratio)
            ratio = 0.5 * mean_target / ne.mean_deg;
        if (p95_target > 0 && ne.counted && ne.p95_deg > 0.5 * p95_target &&
            0.5 * p95_target / ne.p95_deg < ratio)
            ratio = 0.5 * p95_target / ne.p95_deg;
        if (ratio >= 1 || enc->payload->target_kg <= 1e-6)
            break;
        enc->payload->target_kg *= ratio * 0.9;
    }
    enc->ref_sse = 0;
    for (i = 0; i < frame_floats; i++) {
        enc->ref_err[i] = (double)enc->check_frame[i] - enc->ref_abs[i];
        enc->ref_sse += enc->ref_err[i] * enc->ref_err[i];
    }
    /* The decoded reference, where STED and the normals measure displacement
     * segments from. */
    enc->sted_offset = (double *)stm__alloc_array(&enc->mem, frame_floats, sizeof(double));
    if (!enc->sted_offset)
        return stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (reference)");
    for (i = 0; i < frame_floats; i++)
        enc->sted_offset[i] = enc->ref_abs[i] + enc->ref_err[i];
    memset(&sums, 0, sizeof(sums));
    stm__error_sums_add(&sums, enc->num_vertices, enc->buffer, enc->check_frame, NULL, NULL);
    seg.labels = NULL;
    seg.first_frame = 0;
    seg.record.present = 1;
    seg.record.placement = enc->buffer_f64[0] ? STM__PLACE_FLOAT64 : 0;
    memcpy(seg.record.origin, enc->origin, sizeof(enc->origin));
    seg.record.kg_num = enc->ref_sse;
    seg.record.kg_den = sums.kg_den;
    seg.record.max_error = sums.max_error + enc->buffer_conv[0];
    seg.record.motion_num = seg.record.motion_den = 0;
    seg.record.sted = NAN;
    st = stm__write_reference(&enc->sink, &enc->mem, &seg, &time0, enc->num_vertices,
                              out.labels,
                              (int)stm__param_u32(&enc->params, STM_PARAM_ZLIB_LEVEL),
                              out.payload, out.payload_size, enc->detail);
    if (st != STM_OK)
        return st;
    /* From here on every frame is x - x0, in double before float32. */
    for (t = 0; t < enc->buffered; t++) {
        float *y = enc->buffer + t * frame_floats;
        const float *lo = enc->buffer_lo ? enc->buffer_lo + t * frame_floats : NULL;
        double conv = 0;
        for (i = 0; i < frame_floats; i++) {
            double d = (double)y[i] + (lo ? (double)lo[i] : 0.0) - enc->ref_abs[i];
            y[i] = (float)d;
            if (fabs((double)y[i] - d) > conv)
                conv = fabs((double)y[i] - d);
        }
        enc->buffer_conv[t] = conv;
    }
    enc->displacement = 1;
    return STM_OK;
}

/* An array block whose decoding missed its promise (never expected: every value is
 * checked as it is coded) marks the stream's figures. */
static void note_array_misses(stm_encoder *enc)
{
    uint32_t i;
    for (i = 0; i < enc->arrays.count; i++)
        if (enc->arrays.arrays[i].stats.missed)
            enc->stats.missed |= STM_MISSED_ARRAY;
}

/* Encodes the segment a plan describes with the stream's codec, measures it, encodes it
 * again with a tighter target while it misses one (KG rate control), and writes it as
 * one SEGM chunk with its record (Section 4.5: each segment as soon as it is
 * complete). */
static stm_status encode_segment(stm_encoder *enc, const stm__segment_plan *plan)
{
    stm__frames_view view;
    stm__encoded_segment out;
    stm__segment seg;
    stm__index_entry entry;
    stm__error_sums sums;
    uint64_t offset;
    size_t frame_floats = 3 * (size_t)enc->num_vertices, i;
    double conv = 0, target_kg = kg_target(enc), normal_mean, normal_p95;
    double target_motion = stm__param_get(&enc->params, STM_PARAM_TARGET_MOTION);
    double target_sted = sted_mode(enc) ? stm__param_get(&enc->params, STM_PARAM_TARGET_STED)
                                        : 0.0;
    double kg = target_kg, margin, largest = 0, kg_got = 0, motion_got = 0, sted_got = NAN;
    double sted = target_sted, visual_sted = visual_mode(enc) ? STM_VISUAL_STED : 0.0, kg0;
    stm_normal_error normal_got;
    visual_probe_ctx probe;
    double last_sted = NAN, last_normal = NAN;
    int any_f64 = 0, any_f32 = 0, far = 0, attempt, displaced, use_probe, probed = 0;
    int probe_retries = 0;
    uint32_t t, missed = 0;
    stm_status st;

    for (t = 0; t < plan->num_frames; t++) {
        const float *y = enc->buffer + t * frame_floats;
        if (enc->buffer_conv[t] > conv)
            conv = enc->buffer_conv[t];
        if (enc->buffer_f64[t])
            any_f64 = 1;
        else
            any_f32 = 1;
        for (i = 0; i < frame_floats; i++) {
            double a = fabs((double)y[i] + enc->origin[i % 3]);
            if (a > largest)
                largest = a;
        }
    }
    far = enc->origin[0] != 0 || enc->origin[1] != 0 || enc->origin[2] != 0;
    /* The bound holds on what a reader gets: the float32 rounding of x - origin, and
     * for float32 input read as float32 away from the origin the rounding of the sum,
     * are taken from it. */
    /* ... and, away from the origin, the double rounding of origin + value (a float64
     * body 2e-6 across at 1e7 has 1.9e-9 between its doubles). */
    margin = conv + (any_f32 && far ? 0.5 * f32_spacing(largest) : 0.0) +
             (far ? largest * DBL_EPSILON : 0.0);

    view.frames = enc->buffer;
    view.stride = frame_floats;
    view.tau = plan->num_frames;
    view.num_vertices = enc->num_vertices;
    if (enc->bound_from_segment && enc->num_segments == 0) {
        double box[6] = {HUGE_VAL, HUGE_VAL, HUGE_VAL, -HUGE_VAL, -HUGE_VAL, -HUGE_VAL}, d = 0;
        stm_metric_bbox(enc->num_vertices, 1, enc->buffer, box, &d);
        enc->bound = stm__param_get(&enc->params, STM_PARAM_MAX_ERROR_REL) * d;
    }
    enc->payload->bound = enc->bound;
    enc->payload->bound_margin = margin;
    if (!enc->placement_decided) {
        /* With the first segment: a series that barely moves is coded as x0 plus the
         * displacement from it (issue 14: motion 1e-6 of the size was lost in the
         * float32 rounding of x itself). */
        enc->placement_decided = 1;
        if (kg_mode(enc) && target_motion > 0 && wants_displacement(enc, plan)) {
            st = start_displacement(enc);
            if (st != STM_OK)
                return st;
        }
        stm__free(&enc->mem, enc->buffer_lo); /* needed no more, either way */
        enc->buffer_lo = NULL;
    }
    displaced = enc->displacement && wants_displacement(enc, plan);
    if (enc->displacement && !displaced) {
        /* A segment that moves too much for displacement coding: positions again. */
        for (t = 0; t < plan->num_frames; t++) {
            float *y = enc->buffer + t * frame_floats;
            double c = 0;
            for (i = 0; i < frame_floats; i++) {
                double r = (double)y[i] + enc->ref_abs[i];
                y[i] = (float)r;
                if (fabs((double)y[i] - r) > c)
                    c = fabs((double)y[i] - r);
            }
            enc->buffer_conv[t] = c;
        }
    }
    if (kg_mode(enc))
        kg = initial_target(enc, plan, displaced, target_kg, target_motion);
    /* The visual default starts where the last segment ended (its STED and shading
     * asked for a finer step than the KG target alone). */
    if (visual_mode(enc))
        kg *= enc->visual_scale;
    kg0 = kg;
    normal_targets(enc, &normal_mean, &normal_p95);
    /* Fewer components at a finer step: the coefficients' white quantization noise is
     * what STED and shading see (docs/codec.md, "The visual default"). */
    enc->payload->keep_factor = visual_mode(enc) ? VISUAL_KEEP_FACTOR : 0;
    enc->payload->sted_decides = visual_mode(enc) || sted_mode(enc);
    /* The visual default's first try searches its step on an estimate of STED and the
     * normals (probe_stride) inside the codec, rather than being coded at the KG
     * target, measured, and coded again. */
    probe.enc = enc;
    probe.plan = plan;
    probe.displaced = displaced;
    probe.with_sted = probe.with_normal = 0;
    probe.normal_mean = normal_mean;
    probe.normal_p95 = normal_p95;
    probe.bias = 1;
    if (visual_mode(enc)) {
        st = start_sted(enc, plan, displaced, &probe.with_sted);
        if (st == STM_OK)
            st = start_normal(enc, &probe.with_normal);
        if (st != STM_OK)
            return st;
    }
    use_probe = probe.with_sted || probe.with_normal;
    if (probe.with_normal)
        stm__normal_forget_estimate(&enc->normal); /* a new segment */
    for (attempt = 0;; attempt++) {
        double ratio = 1;
        enc->payload->target_kg = kg > 1e-6 ? kg : 1e-6;
        enc->payload->target_sted = sted;
        enc->payload->probe = NULL;
        probed = use_probe;
        use_probe = 0;
        if (probed) {
            enc->payload->probe = visual_probe;
            enc->payload->probe_ctx = &probe;
            enc->payload->probe_stride = probe_stride(enc, plan->num_frames);
        }
        memset(&out, 0, sizeof(out));
        st = enc->codec->encode_segment(enc->payload, plan, &view, &out, enc->detail);
        if (st != STM_OK)
            return st;
        st = measure_segment(enc, plan, &out, displaced, &sums, &sted_got, &normal_got);
        if (st != STM_OK)
            return st;
        missed = 0;
        kg_got = stm__percent(sums.kg_num, sums.kg_den);
        motion_got = stm__percent(sums.motion_num, sums.motion_den);
        if (kg_mode(enc)) {
            if (kg_got > target_kg * (1 + 1e-9)) {
                missed |= STM_MISSED_KG;
                ratio = target_kg / kg_got;
            }
            if (target_motion > 0 && motion_got > target_motion * (1 + 1e-9)) {
                missed |= STM_MISSED_MOTION;
                if (target_motion / motion_got < ratio)
                    ratio = target_motion / motion_got;
            }
        }
        /* The STED target (checked where STED could be measured: a mesh with edges;
         * without one the codec could not search for it either), and the visual
         * default's. */
        if (target_sted > 0 && !(sted_got <= target_sted * (1 + 1e-9)) && !isnan(sted_got)) {
            missed |= STM_MISSED_STED;
            ratio = target_sted / sted_got;
        }
        if (visual_sted > 0 && !(sted_got <= visual_sted * (1 + 1e-9)) && !isnan(sted_got)) {
            missed |= STM_MISSED_STED;
            if (visual_sted / sted_got < ratio)
                ratio = visual_sted / sted_got;
        }
        /* The vertex-normal targets (where the mesh has faces). */
        if (normal_mean > 0 && normal_got.counted &&
            !(normal_got.mean_deg <= normal_mean * (1 + 1e-9))) {
            missed |= STM_MISSED_NORMAL;
            if (normal_mean / normal_got.mean_deg < ratio)
                ratio = normal_mean / normal_got.mean_deg;
        }
        if (normal_p95 > 0 && normal_got.counted &&
            !(normal_got.p95_deg <= normal_p95 * (1 + 1e-9))) {
            missed |= STM_MISSED_NORMAL;
            if (normal_p95 / normal_got.p95_deg < ratio)
                ratio = normal_p95 / normal_got.p95_deg;
        }
        if (enc->bound > 0 && sums.max_error + conv + (far ? largest * DBL_EPSILON : 0.0) >
                                  enc->bound)
            missed |= STM_MISSED_BOUND; /* the codec's guarantee failed: no retry helps */
        if (attempt == MAX_RETRIES || !(missed & ~STM_MISSED_BOUND))
            break;
        if (sted_mode(enc)) {
            /* STED (and the normals' angles) grow about linearly with the step
             * (traj_rate.c). */
            if (!(sted > 1e-9))
                break;
            sted = sted * ratio * 0.9;
            continue;
        }
        if (!kg_mode(enc) || enc->payload->target_kg <= 1e-6)
            break;
        /* STED and the normals' angles follow the step closely near the target: a
         * smaller margin than KG's (at the visual default 0.95 took 1-4 % fewer bits
         * than 0.9 on chicken, cow, horse-gallop and samba, 4 % more on bone, which
         * needed one more try). */
        if (probed && probe_retries == 0 &&
            !(missed & ~(STM_MISSED_STED | STM_MISSED_NORMAL | STM_MISSED_BOUND))) {
            /* The estimate was short of what every frame gave: the same search once
             * more, the estimate scaled by the shortfall (its step met the estimate
             * within 0.955-0.985). */
            probe.bias *= 1.0 / (ratio * 0.97);
            probe_retries++;
            use_probe = 1;
            continue;
        }
        if (missed & (STM_MISSED_STED | STM_MISSED_NORMAL)) {
            /* From what the target gave, where the codec came in below it (its step
             * is the coarsest that meets the target, and the PCA's truncation moves
             * in steps); a try that changed nothing (the figures are the last try's)
             * halves it once more. */
            double base = enc->payload->target_kg;
            if (!displaced && kg_got > 0 && kg_got < base)
                base = kg_got;
            if (attempt > 0 && sted_got == last_sted && normal_got.mean_deg == last_normal)
                base *= 0.5;
            last_sted = sted_got;
            last_normal = normal_got.mean_deg;
            kg = base * ratio * VISUAL_MARGIN;
        } else {
            kg = enc->payload->target_kg * ratio * 0.9;
        }
    }
    enc->payload->probe = NULL;
    if (visual_mode(enc) && kg0 > 0) {
        /* The final target against the segment's own start, unscaled. */
        double r = enc->payload->target_kg / (kg0 / enc->visual_scale);
        enc->visual_scale = r < 1 ? r : 1;
    }
    enc->payload->target_sted = 0;
    memset(&seg, 0, sizeof(seg));
    seg.index = enc->num_segments;
    seg.codec = enc->codec->id;
    seg.first_frame = enc->frames_pushed - enc->buffered;
    seg.num_frames = plan->num_frames;
    seg.seg_case = plan->seg_case;
    seg.num_groups = out.num_groups;
    seg.quant_bits = out.quant_bits;
    seg.groups = (stm__group_desc *)out.groups;
    seg.payload_raw_size = out.payload_raw_size;
    seg.record.present = 1;
    seg.record.placement = (any_f64 ? STM__PLACE_FLOAT64 : 0) |
                           (displaced ? STM__PLACE_DISPLACEMENT : 0);
    memcpy(seg.record.origin, enc->origin, sizeof(enc->origin));
    /* The record's field knows bits 0-3 (format 1.2: a reader refuses others); a
     * normal miss is the encoder's warning and stats (stm_encoder_normal_error). */
    seg.record.missed = missed & (STM_MISSED_KG | STM_MISSED_MOTION | STM_MISSED_BOUND |
                                  STM_MISSED_STED);
    seg.record.kg_num = sums.kg_num;
    seg.record.kg_den = sums.kg_den;
    seg.record.max_error = sums.max_error + conv + (far ? largest * DBL_EPSILON : 0.0);
    seg.record.motion_num = sums.motion_num;
    seg.record.motion_den = sums.motion_den;
    seg.record.sted = sted_got; /* NaN where the mesh has no edges */
    offset = enc->sink.written; /* after the REFS chunk, when this wrote it */
    st = stm__write_segment(&enc->sink, &enc->mem, &seg, enc->buffer_times, enc->num_vertices,
                            out.labels,
                            (int)stm__param_u32(&enc->params, STM_PARAM_ZLIB_LEVEL),
                            out.payload, out.payload_size, enc->detail);
    if (st != STM_OK)
        return st;
    stm__stats_add(&enc->stats, seg.record.kg_num, seg.record.kg_den, seg.record.max_error,
                   seg.record.motion_num, seg.record.motion_den, seg.record.sted,
                   seg.num_frames, missed);
    if (normal_got.counted) {
        enc->normal_sum += normal_got.mean_deg * (double)normal_got.counted;
        enc->normal_counted += normal_got.counted;
        enc->normal_degenerate += normal_got.degenerate;
        if (normal_got.p95_deg > enc->normal_p95)
            enc->normal_p95 = normal_got.p95_deg;
        if (normal_got.max_deg > enc->normal_max)
            enc->normal_max = normal_got.max_deg;
    }
    entry.offset = offset;
    entry.size = enc->sink.written - offset;
    entry.first_frame = seg.first_frame;
    entry.num_frames = seg.num_frames;
    st = add_index_entry(enc, &entry);
    if (st == STM_OK && enc->arrays.count) {
        /* The segment's frames of every time-varying array: its AVAR chunk, right
         * after its SEGM (the index points at the SEGM; a reader finds the AVAR at its
         * end). */
        st = stm__arrays_write_segment(&enc->arrays, &enc->sink, seg.index, seg.num_frames,
                                       enc->detail);
        note_array_misses(enc);
    }
    return st;
}

/* Plans and writes segments from the front of the buffer while the segmenter can. */
static stm_status drain(stm_encoder *enc, int final)
{
    while (enc->buffered > 0) {
        stm__segment_plan plan;
        stm__frames_view view;
        stm_status st;
        size_t frame_floats = 3 * (size_t)enc->num_vertices;
        view.frames = enc->buffer;
        view.stride = frame_floats;
        view.tau = enc->buffered;
        view.num_vertices = enc->num_vertices;
        st = enc->segmenter->ops->plan(enc->segmenter, &view, final, &plan, enc->detail);
        if (st != STM_OK)
            return st;
        if (plan.num_frames == 0)
            break;
        if (plan.num_frames > enc->buffered)
            return stm__fail(enc->detail, STM_ERROR_NUMERIC,
                             "internal error: the segmenter planned %u of %u frames",
                             plan.num_frames, enc->buffered);
        st = encode_segment(enc, &plan);
        if (st != STM_OK)
            return st;
        enc->buffered -= plan.num_frames;
        if (enc->buffered) {
            memmove(enc->buffer, enc->buffer + plan.num_frames * frame_floats,
                    enc->buffered * frame_floats * sizeof(float));
            memmove(enc->buffer_times, enc->buffer_times + plan.num_frames,
                    enc->buffered * sizeof(double));
            memmove(enc->buffer_f64, enc->buffer_f64 + plan.num_frames, enc->buffered);
            memmove(enc->buffer_conv, enc->buffer_conv + plan.num_frames,
                    enc->buffered * sizeof(double));
            if (enc->buffer_lo)
                memmove(enc->buffer_lo, enc->buffer_lo + plan.num_frames * frame_floats,
                        enc->buffered * frame_floats * sizeof(float));
        }
    }
    return STM_OK;
}

/* Growing by copying costs a second buffer for a moment: beyond this many bytes the
 * buffer goes to the whole window at once, so that a large window costs at most this
 * much more than itself. */
#define GROW_BYTES_MAX ((size_t)64 << 20)

/* Room for one more buffered frame: the buffer doubles, up to the window. */
static stm_status grow_buffer(stm_encoder *enc)
{
    size_t frame_floats = 3 * (size_t)enc->num_vertices;
    uint32_t room = enc->allocated * 2 < enc->capacity ? enc->allocated * 2 : enc->capacity;
    if ((double)room * (double)frame_floats * sizeof(float) > (double)GROW_BYTES_MAX)
        room = enc->capacity;
    float *frames, *lo = NULL;
    double *times, *conv;
    uint8_t *f64;
    if (enc->buffered < enc->allocated)
        return STM_OK;
    if (enc->buffer_lo) {
        lo = (float *)stm__alloc_array(&enc->mem, frame_floats, (size_t)room * sizeof(float));
        if (!lo)
            return stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY,
                             "out of memory: a block of %u frames of %u vertices", room,
                             enc->num_vertices);
        memcpy(lo, enc->buffer_lo, (size_t)enc->buffered * frame_floats * sizeof(float));
        stm__free(&enc->mem, enc->buffer_lo);
        enc->buffer_lo = lo;
    }
    frames = (float *)stm__alloc_array(&enc->mem, frame_floats, (size_t)room * sizeof(float));
    times = (double *)stm__alloc_array(&enc->mem, room, sizeof(double));
    conv = (double *)stm__alloc_array(&enc->mem, room, sizeof(double));
    f64 = (uint8_t *)stm__alloc(&enc->mem, room);
    if (!frames || !times || !conv || !f64) {
        stm__free(&enc->mem, frames);
        stm__free(&enc->mem, times);
        stm__free(&enc->mem, conv);
        stm__free(&enc->mem, f64);
        return stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY,
                         "out of memory: a block of %u frames of %u vertices", room,
                         enc->num_vertices);
    }
    memcpy(frames, enc->buffer, (size_t)enc->buffered * frame_floats * sizeof(float));
    memcpy(times, enc->buffer_times, (size_t)enc->buffered * sizeof(double));
    memcpy(conv, enc->buffer_conv, (size_t)enc->buffered * sizeof(double));
    memcpy(f64, enc->buffer_f64, enc->buffered);
    stm__free(&enc->mem, enc->buffer);
    stm__free(&enc->mem, enc->buffer_times);
    stm__free(&enc->mem, enc->buffer_conv);
    stm__free(&enc->mem, enc->buffer_f64);
    enc->buffer = frames;
    enc->buffer_times = times;
    enc->buffer_conv = conv;
    enc->buffer_f64 = f64;
    enc->allocated = room;
    return STM_OK;
}

static stm_status remember_time(stm_encoder *enc, double t)
{
    if (enc->frames_pushed == enc->times_capacity) {
        uint64_t cap = enc->times_capacity ? 2 * enc->times_capacity : 1024;
        double *grown = (double *)stm__alloc_array(&enc->mem, (size_t)cap, sizeof(double));
        if (!grown)
            return STM_ERROR_OUT_OF_MEMORY;
        if (enc->frames_pushed)
            memcpy(grown, enc->times, (size_t)enc->frames_pushed * sizeof(double));
        stm__free(&enc->mem, enc->times);
        enc->times = grown;
        enc->times_capacity = cap;
    }
    enc->times[enc->frames_pushed] = t;
    return STM_OK;
}

/* Coordinate i of frame f of a batch, as pushed. */
static double coord(const float *x32, const double *x64, size_t k)
{
    return x32 ? (double)x32[k] : x64[k];
}

/* The origin of one axis, from the first frame's range [lo, hi]: 0 when the range
 * holds 0 or lies within its own extent of it (coding relative to the centre would
 * gain nothing); else the centre: for float32 input rounded to a multiple of the
 * float32 spacing at the smallest magnitude of the range, so that the input stays
 * exact relative to it; for float64 input as it is (rounded to float32's spacing there,
 * a body 5e-6 across at 1e7 would sit up to 0.5 from its origin, where float32 holds
 * 300 steps across it) (docs/format.md, "Placement"). */
static double axis_origin(double lo, double hi, int float64)
{
    double centre = 0.5 * (lo + hi), extent = hi - lo, q;
    if (lo <= 0 && hi >= 0)
        return 0;
    if (fabs(centre) <= extent)
        return 0;
    if (float64)
        return centre;
    q = f32_spacing(fabs(lo) < fabs(hi) ? fabs(lo) : fabs(hi));
    return q * floor(centre / q + 0.5);
}

/* At the first frame: the origin, the absolute error bound, and the promises that
 * cannot be kept refused now, with the finest value achievable (issue 14). */
static stm_status start_placement(stm_encoder *enc, const float *x32, const double *x64)
{
    size_t n = 3 * (size_t)enc->num_vertices, k;
    double lo[3], hi[3], largest_rel = 0, largest = 0, diag = 0, spread = 0, c[3] = {0, 0, 0};
    double max_error = stm__param_get(&enc->params, STM_PARAM_MAX_ERROR);
    double rel = stm__param_get(&enc->params, STM_PARAM_MAX_ERROR_REL);
    double extent = stm__param_get(&enc->params, STM_PARAM_REFERENCE_EXTENT);
    double target_kg = kg_target(enc);
    int a;
    for (a = 0; a < 3; a++) {
        lo[a] = HUGE_VAL;
        hi[a] = -HUGE_VAL;
    }
    for (k = 0; k < n; k++) {
        double v = coord(x32, x64, k);
        if (v < lo[k % 3])
            lo[k % 3] = v;
        if (v > hi[k % 3])
            hi[k % 3] = v;
        c[k % 3] += v;
    }
    for (a = 0; a < 3; a++) {
        enc->origin[a] = axis_origin(lo[a], hi[a], x64 != NULL);
        diag += (hi[a] - lo[a]) * (hi[a] - lo[a]);
        c[a] /= (double)enc->num_vertices;
    }
    diag = sqrt(diag);
    for (k = 0; k < n; k++) {
        double v = coord(x32, x64, k), r = fabs(v - enc->origin[k % 3]);
        if (r > largest_rel)
            largest_rel = r;
        if (fabs(v) > largest)
            largest = fabs(v);
        spread += (v - c[k % 3]) * (v - c[k % 3]);
    }
    enc->origin_set = 1;
    enc->bound = max_error > 0 ? max_error : rel > 0 ? rel * (extent > 0 ? extent : diag) : 0;
    /* Relative to the first frame's diagonal, the bound is resolved again from the
     * first segment's frames as the codec sees them (encode_segment): the same value
     * up to rounding, the same bytes as before placements. */
    enc->bound_from_segment = max_error == 0 && rel > 0 && extent == 0;
    if (rel > 0 && max_error == 0 && !(enc->bound > 0))
        return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                         "max_error_rel: the first frame's bounding box is a point, so a "
                         "relative bound is 0; give max_error or reference_extent");
    if (enc->bound > 0 && enc->codec->id == STM_CODEC_TRAJECTORY) {
        /* Coded values are float32 relative to the origin (float64 input rounded to
         * them: half a spacing), and float32 input read back as float32 away from the
         * origin is also rounded at its own magnitude; what is left must exceed the
         * codec's own floor, 8 float32 epsilons of the coordinates (traj_rate.c,
         * corrections).  A later frame farther from the origin than the first can still
         * be refused when its segment is encoded. */
        double floor_rel = 8.0 * largest_rel * FLT_EPSILON / (1.0 - 8.0 * FLT_EPSILON);
        double finest;
        int far = enc->origin[0] != 0 || enc->origin[1] != 0 || enc->origin[2] != 0;
        finest = 1.01 * floor_rel + (x64 ? 0.5 * f32_spacing(largest_rel) : 0.0) +
                 (x32 && far ? 0.5 * f32_spacing(largest) : 0.0) +
                 (far ? 2.0 * largest * DBL_EPSILON : 0.0);
        if (enc->bound < finest)
            return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                             "the error bound %g is finer than float32 can hold here: the "
                             "coordinates reach %g from the origin (%g, %g, %g)%s; the finest "
                             "bound achievable is %.3g",
                             enc->bound, largest_rel, enc->origin[0], enc->origin[1],
                             enc->origin[2],
                             x32 && far ? " and are read back as float32 at their own "
                                          "magnitude"
                                        : "",
                             finest);
    }
    if (kg_mode(enc) && spread > 0) {
        /* The KG floor: float32 rounding of every coordinate (uniform, spacing^2 / 12). */
        double s = f32_spacing(largest_rel);
        double floor_kg = 100.0 * sqrt((double)n * s * s / 12.0 / spread);
        if (target_kg < 2 * floor_kg)
            return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                             "target_kg %g %% is finer than float32 can hold for this shape "
                             "(coordinates reach %g from the origin, spacing %g); the finest "
                             "target achievable is about %.3g %%",
                             target_kg, largest_rel, s, 2 * floor_kg);
    }
    return STM_OK;
}

/* A push needs a usable encoder with its output open; `what` names what is pushed. */
static stm_status check_pushing(stm_encoder *enc, const char *what)
{
    stm_status st;
    if (!enc)
        return STM_ERROR_INVALID_ARGUMENT;
    if ((st = check_usable(enc)) != STM_OK)
        return st;
    if (enc->state != ENC_OPEN)
        return stm__fail(enc->detail, STM_ERROR_BAD_STATE, "open the output before pushing %s",
                         what);
    return STM_OK;
}

/* The caller's number of file vertex v (STM_PARAM_REORDER), for messages. */
static size_t input_vertex(const stm_encoder *enc, size_t v)
{
    return enc->vorder ? (size_t)enc->vorder[v] : v;
}

/* The two pushes: float32 (x32) or float64 (x64) frames. */
static stm_status push_frames(stm_encoder *enc, const float *x32, const double *x64,
                              size_t num_frames, const double *times)
{
    size_t f, i, frame_floats;
    stm_status st;
    double last;
    int placing;
    if ((st = check_pushing(enc, "frames")) != STM_OK)
        return st;
    if (num_frames == 0)
        return STM_OK;
    if (!x32 && !x64)
        return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT, "xyz is NULL");
    frame_floats = 3 * (size_t)enc->num_vertices;
    /* Validate the whole batch first, so that a bad batch leaves nothing behind. */
    for (f = 0; f < num_frames; f++)
        for (i = 0; i < frame_floats; i++) {
            double v = coord(x32, x64, f * frame_floats + i);
            if (!isfinite(v))
                return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                                 "frame %llu, vertex %zu: coordinate %c is not finite",
                                 (unsigned long long)(enc->frames_pushed + f),
                                 input_vertex(enc, i / 3),
                                 "xyz"[i % 3]);
            if (fabs(v) > 1e300)
                return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                                 "frame %llu, vertex %zu: coordinate %c = %g is beyond the "
                                 "1e300 this library stores",
                                 (unsigned long long)(enc->frames_pushed + f),
                                 input_vertex(enc, i / 3),
                                 "xyz"[i % 3], v);
        }
    last = enc->frames_pushed ? enc->times[enc->frames_pushed - 1] : -HUGE_VAL;
    if (times)
        for (f = 0; f < num_frames; f++) {
            if (!isfinite(times[f]) || !(times[f] > last))
                return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                                 "frame %llu: time %g is not finite or not after the "
                                 "previous frame's",
                                 (unsigned long long)(enc->frames_pushed + f), times[f]);
            last = times[f];
        }
    /* Default times are the frame numbers; after explicit times they may not
     * increase. */
    if (!times && enc->frames_pushed && !((double)enc->frames_pushed > last))
        return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                         "frame %llu: no times given, and the default time %llu is not after "
                         "the previous frame's time %g",
                         (unsigned long long)enc->frames_pushed,
                         (unsigned long long)enc->frames_pushed, last);
    /* Every array must hold these frames (pushed ahead of the positions). */
    if (enc->arrays.count &&
        (st = stm__arrays_check_frames(&enc->arrays, enc->frames_pushed, num_frames,
                                       enc->detail)) != STM_OK)
        return st;
    placing = !enc->origin_set;
    if (placing) {
        st = start_placement(enc, x32, x64);
        if (st != STM_OK) {
            enc->origin_set = 0; /* nothing of the batch kept */
            return st;
        }
    }
    /* Relative to the origin, every coordinate must fit float32 (far beyond the
     * codecs' own limits, which then apply). */
    for (f = 0; f < num_frames; f++)
        for (i = 0; i < frame_floats; i++) {
            double r = coord(x32, x64, f * frame_floats + i) - enc->origin[i % 3];
            if (fabs(r) > 1e38) {
                if (placing)
                    enc->origin_set = 0; /* nor the origin it gave: the next batch chooses */
                return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                                 "frame %llu, vertex %zu: coordinate %c is %g from the origin "
                                 "of the first frame, more than float32 holds",
                                 (unsigned long long)(enc->frames_pushed + f),
                                 input_vertex(enc, i / 3),
                                 "xyz"[i % 3], r);
            }
        }
    /* The static arrays go out before the first segment (format 1.3). */
    if (enc->frames_pushed == 0 && enc->arrays.count &&
        (st = stm__arrays_write_static(&enc->arrays, &enc->sink, enc->detail)) != STM_OK)
        return fail(enc, st);
    for (f = 0; f < num_frames; f++) {
        double t = times ? times[f] : (double)enc->frames_pushed, conv = 0;
        float *dst;
        if (remember_time(enc, t) != STM_OK)
            return fail(enc, stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY,
                                       "out of memory (frame times)"));
        if ((st = grow_buffer(enc)) != STM_OK)
            return fail(enc, st);
        dst = enc->buffer + enc->buffered * frame_floats;
        for (i = 0; i < frame_floats; i++) {
            double r = coord(x32, x64, f * frame_floats + i) - enc->origin[i % 3];
            float y;
            double e;
            if (enc->displacement)
                r -= enc->ref_abs[i]; /* buffered as the displacement from x0 */
            y = (float)r;
            e = fabs((double)y - r);
            dst[i] = y;
            if (e > conv)
                conv = e;
        }
        if (conv > 0 && x64 && !enc->placement_decided && !enc->buffer_lo) {
            /* The part float32 drops of float64 input, kept until displacement coding
             * is chosen or not (x - x0 is computed through it).  Float32 input needs
             * none: its rounding relative to the origin, where it is not exact, is far
             * below its own spacing. */
            enc->buffer_lo = (float *)stm__calloc_array(&enc->mem, frame_floats,
                                                        (size_t)enc->allocated *
                                                            sizeof(float));
            if (!enc->buffer_lo)
                return fail(enc, stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY,
                                           "out of memory: a block of %u frames of %u "
                                           "vertices",
                                           enc->allocated, enc->num_vertices));
        }
        if (enc->buffer_lo) {
            float *lo = enc->buffer_lo + enc->buffered * frame_floats;
            for (i = 0; i < frame_floats; i++)
                lo[i] = enc->displacement
                            ? 0.0f
                            : (float)(coord(x32, x64, f * frame_floats + i) -
                                      enc->origin[i % 3] - (double)dst[i]);
        }
        if (enc->frames_pushed == 0)
            memcpy(enc->ref, dst, frame_floats * sizeof(float));
        enc->buffer_times[enc->buffered] = t;
        enc->buffer_conv[enc->buffered] = conv;
        enc->buffer_f64[enc->buffered] = x64 ? 1 : 0;
        enc->buffered++;
        enc->frames_pushed++;
        if (enc->buffered == enc->capacity) {
            st = drain(enc, 0);
            if (st != STM_OK)
                return fail(enc, st);
            if (enc->buffered == enc->capacity)
                return fail(enc, stm__fail(enc->detail, STM_ERROR_NUMERIC,
                                           "internal error: the segmenter planned nothing "
                                           "with a full buffer"));
        }
    }
    return STM_OK;
}

/* Copies `num_frames` frames of `tuples` tuples of `tuple_bytes` into dst in the
 * file's order: tuple t of a frame is tuple order[t] of the input frame. */
static void permute_frames(void *dst, const void *src, size_t num_frames, size_t tuples,
                           size_t tuple_bytes, const uint32_t *order)
{
    size_t f, t;
    for (f = 0; f < num_frames; f++) {
        uint8_t *d = (uint8_t *)dst + f * tuples * tuple_bytes;
        const uint8_t *s = (const uint8_t *)src + f * tuples * tuple_bytes;
        for (t = 0; t < tuples; t++)
            memcpy(d + t * tuple_bytes, s + (size_t)order[t] * tuple_bytes, tuple_bytes);
    }
}

/* The two pushes in the file's vertex order (STM_PARAM_REORDER): the batch is copied
 * permuted, then pushed as given. */
static stm_status push_frames_reordered(stm_encoder *enc, const float *x32, const double *x64,
                                        size_t num_frames, const double *times)
{
    size_t size = x32 ? sizeof(float) : sizeof(double), frame = 3 * (size_t)enc->num_vertices;
    void *copy;
    stm_status st;
    if (!enc->vorder || num_frames == 0 || (!x32 && !x64) || enc->state != ENC_OPEN)
        return push_frames(enc, x32, x64, num_frames, times);
    if (num_frames > SIZE_MAX / frame / size / 2 ||
        !(copy = stm__alloc_array(&enc->mem, num_frames * frame, size)))
        return stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY,
                         "out of memory: reordering %zu frames", num_frames);
    permute_frames(copy, x32 ? (const void *)x32 : (const void *)x64, num_frames,
                   enc->num_vertices, 3 * size, enc->vorder);
    st = push_frames(enc, x32 ? (const float *)copy : NULL, x32 ? NULL : (const double *)copy,
                     num_frames, times);
    stm__free(&enc->mem, copy);
    return st;
}

stm_status stm_encoder_push_frames(stm_encoder *enc, const float *xyz, size_t num_frames,
                                   const double *times)
{
    return push_frames_reordered(enc, xyz, NULL, num_frames, times);
}

stm_status stm_encoder_push_frames_f64(stm_encoder *enc, const double *xyz, size_t num_frames,
                                       const double *times)
{
    return push_frames_reordered(enc, NULL, xyz, num_frames, times);
}

stm_status stm_encoder_stats(const stm_encoder *enc, stm_error_stats *stats)
{
    if (!enc || !stats)
        return STM_ERROR_INVALID_ARGUMENT;
    *stats = enc->stats;
    stm__stats_finish(stats);
    return STM_OK;
}

stm_status stm_encoder_normal_error(const stm_encoder *enc, stm_normal_error *result)
{
    stm_normal_error r;
    if (!enc || !result)
        return STM_ERROR_INVALID_ARGUMENT;
    memset(&r, 0, sizeof(r));
    r.counted = enc->normal_counted;
    r.degenerate = enc->normal_degenerate;
    r.faceless = enc->normal_state == 1 ? enc->normal.faceless : 0;
    if (r.counted == 0) {
        r.mean_deg = r.p95_deg = r.max_deg = NAN;
    } else {
        r.mean_deg = enc->normal_sum / (double)r.counted;
        r.p95_deg = enc->normal_p95;
        r.max_deg = enc->normal_max;
    }
    *result = r;
    return STM_OK;
}

/* Appends to a message, as far as it fits. */
static void append(char *buf, size_t size, const char *fmt, ...)
{
    size_t used = strlen(buf);
    va_list ap;
    if (used + 1 >= size)
        return;
    va_start(ap, fmt);
    vsnprintf(buf + used, size - used, fmt, ap);
    va_end(ap);
}

/* What was missed, for the detail message of STM_WARNING_TARGET_MISSED: each missed
 * promise with the whole file's figure and its target (a detail message holds 255
 * bytes, so only the missed ones). */
static stm_status report_missed(stm_encoder *enc)
{
    stm_error_stats s;
    stm_normal_error ne;
    double mean_target, p95_target;
    char msg[STM__DETAIL_SIZE];
    memset(&ne, 0, sizeof(ne));
    stm_encoder_stats(enc, &s);
    stm_encoder_normal_error(enc, &ne);
    normal_targets(enc, &mean_target, &p95_target);
    if (!s.missed)
        return STM_OK;
    snprintf(msg, sizeof msg, "the file is complete, but a segment misses");
    if (s.missed & STM_MISSED_KG)
        append(msg, sizeof msg, " the KG target (file %.4g %%, target %g);", s.kg_percent,
               kg_target(enc));
    if (s.missed & STM_MISSED_MOTION)
        append(msg, sizeof msg, " the motion target (file %.4g %%, target %g);",
               s.motion_percent, stm__param_get(&enc->params, STM_PARAM_TARGET_MOTION));
    if (s.missed & STM_MISSED_BOUND)
        append(msg, sizeof msg, " the error bound (largest %.4g, bound %g);", s.max_error,
               enc->bound);
    if (s.missed & STM_MISSED_STED)
        append(msg, sizeof msg, " the STED target (file %.4g, target %g);", s.sted,
               visual_mode(enc) ? STM_VISUAL_STED
                                : stm__param_get(&enc->params, STM_PARAM_TARGET_STED));
    if (s.missed & STM_MISSED_NORMAL)
        append(msg, sizeof msg, " the vertex-normal target (mean %.3g, p95 %.3g deg; "
               "targets %g, %g);", ne.mean_deg, ne.p95_deg, mean_target, p95_target);
    if (s.missed & STM_MISSED_ARRAY)
        append(msg, sizeof msg, " an array's bound or RMS target (stm info lists them);");
    append(msg, sizeof msg, " stm info lists the segments");
    return stm__fail(enc->detail, STM_WARNING_TARGET_MISSED, "%s", msg);
}

stm_status stm_encoder_finish(stm_encoder *enc)
{
    stm_status st;
    uint32_t i;
    if (!enc)
        return STM_ERROR_INVALID_ARGUMENT;
    if ((st = check_usable(enc)) != STM_OK)
        return st;
    if (enc->state != ENC_OPEN || enc->frames_pushed == 0)
        return stm__fail(enc->detail, STM_ERROR_BAD_STATE,
                         enc->state != ENC_OPEN ? "no output is open"
                                                : "no frame was pushed: nothing to finish");
    for (i = 0; i < enc->arrays.count; i++) {
        const stm__array_state *a = &enc->arrays.arrays[i];
        if (!(a->decl.flags & STM_ARRAY_STATIC) && a->pushed != enc->frames_pushed)
            return stm__fail(enc->detail, STM_ERROR_BAD_STATE,
                             "array \"%s\" holds %llu frames, the positions %llu: push the "
                             "positions of its last frames before finishing",
                             a->decl.name, (unsigned long long)a->pushed,
                             (unsigned long long)enc->frames_pushed);
    }
    st = drain(enc, 1);
    if (st == STM_OK)
        st = stm__write_index(&enc->sink, &enc->mem, enc->index, enc->num_segments,
                              enc->times, enc->frames_pushed, enc->detail);
    if (st == STM_OK)
        st = stm__sink_commit(&enc->sink, enc->detail);
    if (st != STM_OK)
        return fail(enc, st);
    enc->state = ENC_FINISHED;
    stm__free(&enc->mem, enc->buffer);
    enc->buffer = NULL;
    return report_missed(enc);
}

/* ---- arrays (format 1.3; fields/arrays.c) ---- */

stm_status stm_encoder_add_array(stm_encoder *enc, const char *name,
                                 stm_association association, stm_dtype dtype,
                                 uint32_t components, uint32_t flags, uint32_t *index)
{
    stm_status st;
    if (!enc)
        return STM_ERROR_INVALID_ARGUMENT;
    if ((st = check_usable(enc)) != STM_OK)
        return st;
    if (enc->state != ENC_MESH)
        return stm__fail(enc->detail, STM_ERROR_BAD_STATE,
                         enc->state == ENC_NEW ? "set the mesh before declaring arrays"
                                               : "declare arrays before opening the output");
    return stm__arrays_add(&enc->arrays, name, association, dtype, components, flags,
                           association == STM_CELL_DATA ? (uint64_t)enc->cells.num_cells
                                                        : (uint64_t)enc->num_vertices,
                           index, enc->detail);
}

/* An array's bound or RMS target is set on a usable encoder before its output is
 * open; `what` names it for the message. */
static stm_status check_before_open(stm_encoder *enc, const char *what)
{
    stm_status st;
    if (!enc)
        return STM_ERROR_INVALID_ARGUMENT;
    if ((st = check_usable(enc)) != STM_OK)
        return st;
    if (enc->state != ENC_MESH && enc->state != ENC_NEW)
        return stm__fail(enc->detail, STM_ERROR_BAD_STATE, "set %s before opening the output",
                         what);
    return STM_OK;
}

stm_status stm_encoder_set_array_bound(stm_encoder *enc, uint32_t index, double max_error,
                                       double max_error_rel, double reference_range)
{
    stm_status st = check_before_open(enc, "array bounds");
    if (st != STM_OK)
        return st;
    return stm__arrays_set_bound(&enc->arrays, index, max_error, max_error_rel,
                                 reference_range, enc->detail);
}

stm_status stm_encoder_set_array_target_rms(stm_encoder *enc, uint32_t index, double rms_error,
                                            double rms_error_rel, double reference_range)
{
    stm_status st = check_before_open(enc, "array RMS targets");
    if (st != STM_OK)
        return st;
    return stm__arrays_set_target_rms(&enc->arrays, index, rms_error, rms_error_rel,
                                      reference_range, enc->detail);
}

stm_status stm_encoder_push_array(stm_encoder *enc, uint32_t index, const void *values,
                                  size_t num_frames)
{
    stm_status st;
    void *copy = NULL;
    if ((st = check_pushing(enc, "array values")) != STM_OK)
        return st;
    if (enc->vorder && values && num_frames > 0 && index < enc->arrays.count) {
        /* The file's order (STM_PARAM_REORDER): a permuted copy is pushed. */
        const stm__array_decl *d = &enc->arrays.arrays[index].decl;
        size_t tuple = (size_t)d->components * stm_dtype_size(d->dtype);
        size_t tuples = (size_t)d->num_tuples;
        if (tuples > 0 && num_frames > SIZE_MAX / tuples / tuple / 2)
            return stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY,
                             "out of memory: reordering %zu frames", num_frames);
        copy = stm__alloc(&enc->mem, num_frames * tuples * tuple + 1);
        if (!copy)
            return stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY,
                             "out of memory: reordering %zu frames", num_frames);
        permute_frames(copy, values, num_frames, tuples, tuple,
                       d->association == STM_CELL_DATA ? enc->corder : enc->vorder);
        values = copy;
    }
    st = stm__arrays_push(&enc->arrays, index, values, num_frames, enc->frames_pushed,
                          enc->detail);
    stm__free(&enc->mem, copy);
    return st == STM_ERROR_OUT_OF_MEMORY ? fail(enc, st) : st;
}

stm_status stm_encoder_array_stats(const stm_encoder *enc, uint32_t index,
                                   stm_array_stats *stats)
{
    if (!enc || !stats || index >= enc->arrays.count)
        return STM_ERROR_INVALID_ARGUMENT;
    *stats = enc->arrays.arrays[index].stats;
    stm__array_stats_finish(stats, enc->arrays.arrays[index].sse);
    return STM_OK;
}
