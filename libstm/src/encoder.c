/*
 * encoder.c - the streaming encoder (Section 4.5, "Sequential Processing").
 *
 * Frames are copied into a buffer of at most the segmenter's window; whenever it
 * fills, the segmenter (segmenter.h) plans the segment at its front, the payload codec
 * (codec.h) encodes it, and it is written as one SEGM chunk (format/container_write.c)
 * before the buffer moves on.  Memory is therefore bounded by the window, not by the
 * length of the sequence; only the index (32 bytes per segment, 8 per frame) grows
 * with it.
 */
#include "codec.h"
#include "format/container.h"
#include "segmenter.h"

#include <math.h>
#include <stdio.h>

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

    stm__index_entry *index;
    uint32_t num_segments, index_capacity;
    double *times;                 /* every frame's time, for the index */
    uint64_t frames_pushed, times_capacity;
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
    enc->state = ENC_NEW;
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
    stm__free(&mem, enc->index);
    stm__free(&mem, enc->times);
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
                                          &enc->segmenter);
    default:
        return stm__segmenter_fixed_create(&enc->mem, &enc->params, &enc->graph,
                                           &enc->segmenter);
    }
}

/* Common part of the two open calls, after the sink is set up. */
static stm_status start_output(stm_encoder *enc)
{
    stm_status st;
    size_t frame_floats = 3 * (size_t)enc->num_vertices;
    enc->codec = stm__codec_for_params(&enc->params);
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
    if (!enc->buffer || !enc->buffer_times)
        return fail(enc, stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY,
                                   "out of memory: a block of %u frames of %u vertices",
                                   enc->allocated, enc->num_vertices));
    enc->state = ENC_OPEN;
    st = stm__write_header(&enc->sink, enc->num_vertices, &enc->cells, &enc->params,
                           enc->codec->format_minor, enc->detail);
    if (st == STM_OK)
        st = stm__write_conn(&enc->sink, &enc->mem, &enc->cells,
                             (int)stm__param_u32(&enc->params, STM_PARAM_ZLIB_LEVEL),
                             enc->codec->coded_connectivity, enc->detail);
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

/* Encodes the segment a plan describes with the stream's codec and writes it as one
 * SEGM chunk (Section 4.5: each segment as soon as it is complete). */
static stm_status encode_segment(stm_encoder *enc, const stm__segment_plan *plan)
{
    stm__frames_view view;
    stm__encoded_segment out;
    stm__segment seg;
    stm__index_entry entry;
    uint64_t offset = enc->sink.written;
    stm_status st;

    view.frames = enc->buffer;
    view.stride = 3 * (size_t)enc->num_vertices;
    view.tau = plan->num_frames;
    view.num_vertices = enc->num_vertices;
    memset(&out, 0, sizeof(out));
    st = enc->codec->encode_segment(enc->payload, plan, &view, &out, enc->detail);
    if (st != STM_OK)
        return st;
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
    st = stm__write_segment(&enc->sink, &enc->mem, &seg, enc->buffer_times, enc->num_vertices,
                            out.labels,
                            (int)stm__param_u32(&enc->params, STM_PARAM_ZLIB_LEVEL),
                            out.payload, out.payload_size, enc->detail);
    if (st != STM_OK)
        return st;
    entry.offset = offset;
    entry.size = enc->sink.written - offset;
    entry.first_frame = seg.first_frame;
    entry.num_frames = seg.num_frames;
    return add_index_entry(enc, &entry);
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
    float *frames;
    double *times;
    if (enc->buffered < enc->allocated)
        return STM_OK;
    frames = (float *)stm__alloc_array(&enc->mem, frame_floats, (size_t)room * sizeof(float));
    times = (double *)stm__alloc_array(&enc->mem, room, sizeof(double));
    if (!frames || !times) {
        stm__free(&enc->mem, frames);
        stm__free(&enc->mem, times);
        return stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY,
                         "out of memory: a block of %u frames of %u vertices", room,
                         enc->num_vertices);
    }
    memcpy(frames, enc->buffer, (size_t)enc->buffered * frame_floats * sizeof(float));
    memcpy(times, enc->buffer_times, (size_t)enc->buffered * sizeof(double));
    stm__free(&enc->mem, enc->buffer);
    stm__free(&enc->mem, enc->buffer_times);
    enc->buffer = frames;
    enc->buffer_times = times;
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

stm_status stm_encoder_push_frames(stm_encoder *enc, const float *xyz, size_t num_frames,
                                   const double *times)
{
    size_t f, i, frame_floats;
    stm_status st;
    double last;
    if (!enc)
        return STM_ERROR_INVALID_ARGUMENT;
    if ((st = check_usable(enc)) != STM_OK)
        return st;
    if (enc->state != ENC_OPEN)
        return stm__fail(enc->detail, STM_ERROR_BAD_STATE,
                         "open the output before pushing frames");
    if (num_frames == 0)
        return STM_OK;
    if (!xyz)
        return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT, "xyz is NULL");
    frame_floats = 3 * (size_t)enc->num_vertices;
    /* Validate the whole batch first, so that a bad batch leaves nothing behind. */
    for (f = 0; f < num_frames; f++) {
        const float *p = xyz + f * frame_floats;
        for (i = 0; i < frame_floats; i++)
            if (!isfinite(p[i]))
                return stm__fail(enc->detail, STM_ERROR_INVALID_ARGUMENT,
                                 "frame %llu, vertex %zu: coordinate %c is not finite",
                                 (unsigned long long)(enc->frames_pushed + f), i / 3,
                                 "xyz"[i % 3]);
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
    for (f = 0; f < num_frames; f++) {
        double t = times ? times[f] : (double)enc->frames_pushed;
        if (remember_time(enc, t) != STM_OK)
            return fail(enc, stm__fail(enc->detail, STM_ERROR_OUT_OF_MEMORY,
                                       "out of memory (frame times)"));
        if ((st = grow_buffer(enc)) != STM_OK)
            return fail(enc, st);
        memcpy(enc->buffer + enc->buffered * frame_floats, xyz + f * frame_floats,
               frame_floats * sizeof(float));
        enc->buffer_times[enc->buffered] = t;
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

stm_status stm_encoder_finish(stm_encoder *enc)
{
    stm_status st;
    if (!enc)
        return STM_ERROR_INVALID_ARGUMENT;
    if ((st = check_usable(enc)) != STM_OK)
        return st;
    if (enc->state != ENC_OPEN || enc->frames_pushed == 0)
        return stm__fail(enc->detail, STM_ERROR_BAD_STATE,
                         enc->state != ENC_OPEN ? "no output is open"
                                                : "no frame was pushed: nothing to finish");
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
    return STM_OK;
}
