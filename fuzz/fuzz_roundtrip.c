/*
 * fuzz_roundtrip.c - fuzz target (c): encode a small animation derived from the input
 * with the fixed-block mode (STM_PARAM_MODE 0) or, for half of the inputs, the
 * adaptive segmentation (mode 1, with small gamma_init, gamma_max and w drawn from the
 * input so that the cut, the clustering, Algorithm 1 and Algorithm 2 all run on a few
 * frames) and decode it back, checking the error bound.
 *
 * Every vertex group of every segment keeps at least omega of its own centred energy
 * (Section 4.4; pca.c), and the group energies sum to at most the energy about the
 * mesh centroid, so over the whole sequence
 *     ||A - A'||_F <= sqrt(1 - omega) ||A - E(A)||_F,
 * that is KG <= 100 sqrt(1 - omega) percent, up to float32 rounding (the slack below).
 * Quantized payloads (codec 2) add quantization error: for them only the decode and
 * finite output are checked.  Codec 3 (the trajectory codec) is checked against what it
 * promises: with a target KG, KG <= target (up to the same slack); in the
 * error-bounded mode, every decoded coordinate within max_error of the original,
 * exactly, with no slack.
 *
 * Issue 14: the animation is placed before it is encoded, by a uniform scale (1e-6 ..
 * 1e6) and an offset (up to 4e7 per axis) drawn from the input, and pushed as float64
 * or as float32 (the placed values rounded: the input as given).  The promises are
 * checked against what was pushed, read back in double (stm_decoder_read_frames_f64):
 * the error bound exactly; the KG target unless the encoder reported it missed
 * (STM_WARNING_TARGET_MISSED, whose file must be complete and record the miss); and a
 * target or bound that float32 cannot hold there is refused at the first frame, with
 * the finest value achievable in the message.
 *
 * Input layout: 9 bytes of settings, then cells, then coordinates (missing bytes read
 * as 0).  Cells are triangles with any ids below V (degenerate ones included) or, for
 * a quarter of the inputs each, arbitrary VTK cells with or without types: those the
 * encoder refuses must be refused as STM_ERROR_INVALID_ARGUMENT with a detail
 * message, and those it takes come back unchanged from the decoder.  Coordinates are small integers plus a fraction, so float32 rounding stays
 * far below the bound.
 *
 * Issue 15: for half of the inputs, a point array and (with cells) a cell array of a
 * dtype, component count, static flag and bound drawn from the input, their values the
 * input's raw bytes (so any bit pattern: NaN, infinities, denormals, extremes), pushed
 * ahead of each batch; they must come back bit for bit when exact, and within their
 * bound on every finite value (the others bit for bit) when bounded.  A float array the
 * input leaves exact gets, for half of the inputs, a target RMS error instead: every
 * segment's RMS error (non-finite values exact, counted as 0) within it, nothing
 * reported missed.
 */
#include "stm.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_common.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

typedef struct input {
    const uint8_t *p;
    size_t left;
} input;

static uint8_t take(input *in)
{
    uint8_t b = 0;
    if (in->left) {
        b = *in->p++;
        in->left--;
    }
    return b;
}

static int collect(void *opaque, const void *bytes, size_t size)
{
    struct out {
        uint8_t *data;
        size_t size, cap;
    } *o = (struct out *)opaque;
    if (o->size + size > o->cap) {
        size_t cap = o->cap ? o->cap : 4096;
        uint8_t *grown;
        while (cap < o->size + size)
            cap *= 2;
        grown = (uint8_t *)realloc(o->data, cap);
        FUZZ_CHECK(grown);
        o->data = grown;
        o->cap = cap;
    }
    memcpy(o->data + o->size, bytes, size);
    o->size += size;
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    struct out {
        uint8_t *data;
        size_t size, cap;
    } out = {NULL, 0, 0};
    input in;
    uint32_t V, F, block, num_tris, quant, t, v, batch, mesh_mode;
    uint8_t types[8];
    uint32_t offsets[9], points[64];
    size_t num_cells = 0;
    double omega, max_error, target_kg, scale, offset[3];
    unsigned adaptive, groups, codec, bounded, as_f64, placement;
    uint32_t *tris;
    float *xyz, *pushed32;
    double *pushed, *back;
    stm_error_stats stats;
    size_t n, i;
    stm_encoder *enc;
    stm_decoder *dec;
    stm_status st;
    struct {
        stm_association assoc;
        stm_dtype dtype;
        uint32_t comps, flags, tuples, frames, index;
        size_t es, n;
        double bound, rms;
        uint8_t *values;
    } arr[2];
    uint32_t num_arrays = 0, a;

    memset(arr, 0, sizeof(arr));
    in.p = data;
    in.left = size;
    V = 1 + take(&in) % 24;
    F = 1 + take(&in) % 40;
    block = 1 + take(&in) % 30;
    omega = 0.5 + 0.5 * (double)take(&in) / 255.0; /* 0.5 .. 1 */
    quant = take(&in);
    /* codec 1 (float32), codec 3 with a KG target or an error bound, codec 2 */
    codec = quant < 110 ? 1 : quant < 200 ? 3 : 2;
    bounded = codec == 3 && (quant & 1);
    max_error = 0.001 + (1.0 - omega);             /* 0.001 .. 0.5 absolute */
    target_kg = 100.0 * sqrt(1.0 - omega) + 1e-3;  /* percent */
    quant = codec == 2 ? 8 + quant % 17 : 0;
    batch = take(&in);
    adaptive = (batch >> 4) & 1;
    batch = 1 + batch % 16;
    num_tris = take(&in);
    groups = 1 + (num_tris >> 4) % 8;
    num_tris %= 16;
    mesh_mode = take(&in) % 4; /* 0, 1: triangles; 2: any cells, typed; 3: untyped */
    placement = take(&in);
    as_f64 = placement & 1;
    /* Half of the inputs as they are; the others scaled by 10^-6..10^6 and moved by up
     * to 4e7 (times the scale's order, so that the body stays small beside it). */
    scale = placement & 2 ? pow(10.0, (double)((placement >> 2) % 13) - 6.0) : 1.0;
    offset[0] = placement & 2 ? 4e7 * (double)(placement >> 5) / 7.0 * (scale < 1 ? 1 : scale) : 0;
    offset[1] = -0.37 * offset[0];
    offset[2] = 0.61 * offset[0];
    n = 3 * (size_t)V * F;

    tris = (uint32_t *)malloc((3 * (size_t)num_tris + 1) * sizeof(uint32_t));
    xyz = (float *)malloc(n * sizeof(float));
    pushed32 = (float *)malloc(n * sizeof(float));
    pushed = (double *)malloc(n * sizeof(double));
    back = (double *)malloc(n * sizeof(double));
    FUZZ_CHECK(tris && xyz && pushed32 && pushed && back);
    /* Any ids below V: degenerate triangles (a repeated id) included. */
    for (i = 0; i < 3 * (size_t)num_tris; i++)
        tris[i] = take(&in) % V;
    /* Coordinates: a base shape from the input, moved frame by frame by the input. */
    for (i = 0; i < n; i++) {
        int8_t c = (int8_t)take(&in);
        xyz[i] = (float)c / 8.0f + (i >= 3 * (size_t)V ? xyz[i - 3 * (size_t)V] : 0.0f);
    }
    /* Placed; the float32 input is the placed values rounded, and the promises hold
     * against the input as given. */
    for (i = 0; i < n; i++) {
        pushed[i] = scale * (double)xyz[i] + offset[i % 3];
        pushed32[i] = (float)pushed[i];
        if (!as_f64)
            pushed[i] = pushed32[i];
    }
    max_error *= scale;

    FUZZ_CHECK(stm_encoder_create(&enc, NULL) == STM_OK);
    FUZZ_CHECK(stm_encoder_set_param(enc, STM_PARAM_MODE, adaptive) == STM_OK);
    FUZZ_CHECK(stm_encoder_set_param(enc, STM_PARAM_BLOCK_FRAMES, block) == STM_OK);
    if (adaptive) {
        FUZZ_CHECK(stm_encoder_set_param(enc, STM_PARAM_W, 1 + block % 4) == STM_OK);
        FUZZ_CHECK(stm_encoder_set_param(enc, STM_PARAM_GAMMA_INIT, 4 + block % 20) == STM_OK);
        FUZZ_CHECK(stm_encoder_set_param(enc, STM_PARAM_GAMMA_MAX, 2 + block) == STM_OK);
        FUZZ_CHECK(stm_encoder_set_param(enc, STM_PARAM_GROUPS, groups) == STM_OK);
        FUZZ_CHECK(stm_encoder_set_param(enc, STM_PARAM_ETA, block % 3) == STM_OK);
    }
    FUZZ_CHECK(stm_encoder_set_param(enc, STM_PARAM_OMEGA, omega) == STM_OK);
    FUZZ_CHECK(stm_encoder_set_param(enc, STM_PARAM_QUANT_BITS, quant) == STM_OK);
    FUZZ_CHECK(stm_encoder_set_param(enc, STM_PARAM_CODEC, codec == 3 ? 3 : 1) == STM_OK);
    if (codec == 3)
        FUZZ_CHECK(stm_encoder_set_param(enc, bounded ? STM_PARAM_MAX_ERROR : STM_PARAM_TARGET_KG,
                                         bounded ? max_error : target_kg) == STM_OK);
    FUZZ_CHECK(stm_encoder_set_param(enc, STM_PARAM_ZLIB_LEVEL, 1) == STM_OK);
    if (mesh_mode < 2) {
        FUZZ_CHECK(stm_encoder_set_triangles(enc, V, num_tris, tris) == STM_OK);
    } else {
        /* Arbitrary cells: any type byte, any point count, ids up to V + 1.  The
         * encoder either accepts them or says why (STM_ERROR_INVALID_ARGUMENT). */
        static const uint8_t known[] = {1, 3, 4, 5, 7, 9, 10, 12, 13, 14};
        size_t c;
        num_cells = num_tris % 8;
        offsets[0] = 0;
        for (c = 0; c < num_cells; c++) {
            uint8_t b = take(&in);
            types[c] = b < 240 ? known[b % 10] : b;
            offsets[c + 1] = offsets[c] + take(&in) % 9;
        }
        for (i = 0; i < offsets[num_cells]; i++)
            points[i] = take(&in) % (V + 2);
        st = stm_encoder_set_mesh(enc, V, num_cells, mesh_mode == 2 ? types : NULL, offsets,
                                  points);
        if (st != STM_OK) {
            FUZZ_CHECK(st == STM_ERROR_INVALID_ARGUMENT);
            FUZZ_CHECK(stm_encoder_error_detail(enc)[0] != 0);
            stm_encoder_free(enc);
            free(tris);
            free(xyz);
            free(pushed32);
            free(pushed);
            free(back);
            return 0;
        }
        num_tris = (uint32_t)num_cells;
    }
    /* Arrays (issue 15): declared before open, pushed ahead of the positions. */
    num_arrays = (placement & 0x80) ? (num_tris ? 2 : 1) : 0;
    for (a = 0; a < num_arrays; a++) {
        uint8_t b = take(&in);
        arr[a].assoc = a == 0 ? STM_POINT_DATA : STM_CELL_DATA;
        arr[a].dtype = (stm_dtype)(1 + b % 10);
        arr[a].comps = 1 + (b >> 4) % 4;
        arr[a].flags = (b & 0x80) ? STM_ARRAY_STATIC : 0;
        arr[a].tuples = a == 0 ? V : num_tris;
        arr[a].frames = arr[a].flags ? 1 : F;
        arr[a].es = stm_dtype_size(arr[a].dtype);
        arr[a].bound = 0;
        b = take(&in);
        if ((arr[a].dtype == STM_DTYPE_FLOAT32 || arr[a].dtype == STM_DTYPE_FLOAT64) && (b & 1))
            arr[a].bound = pow(10.0, -(double)(b >> 1) / 8.0); /* 1 .. 1e-16 */
        else if ((arr[a].dtype == STM_DTYPE_FLOAT32 || arr[a].dtype == STM_DTYPE_FLOAT64) &&
                 (b & 2))
            arr[a].rms = pow(10.0, -(double)(b >> 2) / 4.0); /* 1 .. 1e-16 */
        arr[a].n = (size_t)arr[a].frames * arr[a].tuples * arr[a].comps * arr[a].es;
        arr[a].values = (uint8_t *)malloc(arr[a].n + 1);
        FUZZ_CHECK(arr[a].values);
        for (i = 0; i < arr[a].n; i++)
            arr[a].values[i] = take(&in);
        FUZZ_CHECK(stm_encoder_add_array(enc, a ? "cells" : "points", arr[a].assoc,
                                         arr[a].dtype, arr[a].comps, arr[a].flags,
                                         &arr[a].index) == STM_OK);
        if (arr[a].bound > 0)
            FUZZ_CHECK(stm_encoder_set_array_bound(enc, arr[a].index, arr[a].bound, 0, 0) ==
                       STM_OK);
        if (arr[a].rms > 0)
            FUZZ_CHECK(stm_encoder_set_array_target_rms(enc, arr[a].index, arr[a].rms, 0, 0) ==
                       STM_OK);
    }
    FUZZ_CHECK(stm_encoder_open_callback(enc, collect, &out) == STM_OK);
    for (a = 0; a < num_arrays; a++)
        if (arr[a].flags)
            FUZZ_CHECK(stm_encoder_push_array(enc, arr[a].index, arr[a].values, 1) == STM_OK);
    for (t = 0; t < F; t += batch) {
        uint32_t m = F - t < batch ? F - t : batch;
        for (a = 0; a < num_arrays; a++)
            if (!arr[a].flags)
                FUZZ_CHECK(stm_encoder_push_array(
                               enc, arr[a].index,
                               arr[a].values + (size_t)t * arr[a].tuples * arr[a].comps * arr[a].es,
                               m) == STM_OK);
        st = as_f64 ? stm_encoder_push_frames_f64(enc, pushed + 3 * (size_t)V * t, m, NULL)
                    : stm_encoder_push_frames(enc, pushed32 + 3 * (size_t)V * t, m, NULL);
        if (st == STM_ERROR_INVALID_ARGUMENT && t == 0 &&
            strstr(stm_encoder_error_detail(enc), "finest")) {
            /* A promise float32 cannot hold here, refused at the first frame. */
            for (a = 0; a < num_arrays; a++)
                free(arr[a].values);
            stm_encoder_free(enc);
            free(out.data);
            free(tris);
            free(xyz);
            free(pushed32);
            free(pushed);
            free(back);
            return 0;
        }
        if (st != STM_OK)
            fprintf(stderr, "push: %s\n", stm_encoder_error_detail(enc));
        FUZZ_CHECK(st == STM_OK);
    }
    st = stm_encoder_finish(enc);
    if (st != STM_OK && st != STM_WARNING_TARGET_MISSED)
        fprintf(stderr, "finish: %s\n", stm_encoder_error_detail(enc));
    FUZZ_CHECK(st == STM_OK || st == STM_WARNING_TARGET_MISSED);
    FUZZ_CHECK(stm_encoder_bytes_written(enc) == out.size);
    FUZZ_CHECK(stm_encoder_stats(enc, &stats) == STM_OK);
    FUZZ_CHECK((st == STM_WARNING_TARGET_MISSED) == (stats.missed != 0));
    stm_encoder_free(enc);

    FUZZ_CHECK(stm_decoder_create(&dec, NULL) == STM_OK);
    FUZZ_CHECK(stm_decoder_open_memory(dec, out.data, out.size) == STM_OK);
    FUZZ_CHECK(stm_decoder_is_truncated(dec) == 0);
    FUZZ_CHECK(stm_decoder_num_vertices(dec) == V && stm_decoder_num_frames(dec) == F);
    FUZZ_CHECK(stm_decoder_num_cells(dec) == num_tris);
    if (!adaptive) {
        FUZZ_CHECK(stm_decoder_num_segments(dec) == (F + block - 1) / block);
    } else {
        /* Adaptive segments tile the frames, each at most gamma_max (2 + block) long,
         * with a case of 1..4, case IV only after III or IV. */
        uint32_t s, prev_case = 0;
        uint64_t next = 0;
        for (s = 0; s < stm_decoder_num_segments(dec); s++) {
            uint64_t first;
            uint32_t frames, seg_case, seg_codec, num_groups;
            FUZZ_CHECK(stm_decoder_segment_info(dec, s, &first, &frames, NULL, &seg_case,
                                                &seg_codec, &num_groups) == STM_OK);
            FUZZ_CHECK(first == next && frames >= 1);
            FUZZ_CHECK(frames <= 2 + block || seg_case == 1);
            FUZZ_CHECK(seg_case >= 1 && seg_case <= 4);
            FUZZ_CHECK(seg_case != 4 || prev_case == 3 || prev_case == 4);
            FUZZ_CHECK(num_groups >= 1 && num_groups <= groups);
            next += frames;
            prev_case = seg_case;
        }
        FUZZ_CHECK(next == F);
    }
    FUZZ_CHECK(stm_decoder_read_frames_f64(dec, 0, F, back) == STM_OK);
    FUZZ_CHECK(stm_decoder_input_precision(dec) == (as_f64 ? 64u : 32u));
    {
        /* The file records what the encoder reported. */
        stm_error_stats recorded;
        FUZZ_CHECK(stm_decoder_stats(dec, &recorded) == STM_OK);
        FUZZ_CHECK(recorded.recorded == 1 && recorded.missed == stats.missed);
    }
    FUZZ_CHECK(stm_decoder_num_arrays(dec) == num_arrays);
    for (a = 0; a < num_arrays; a++) {
        /* Exact: bit for bit; bounded: every finite value within the bound. */
        size_t frame_bytes = (size_t)arr[a].tuples * arr[a].comps * arr[a].es, k;
        uint8_t *got = (uint8_t *)malloc((size_t)F * frame_bytes + 1);
        double *frame_sse = (double *)calloc((size_t)F, sizeof(double)); /* RMS targets */
        FUZZ_CHECK(got && frame_sse);
        FUZZ_CHECK(stm_decoder_read_array(dec, arr[a].index, 0, F, got) == STM_OK);
        for (t = 0; t < F; t++) {
            double sse = 0;
            const uint8_t *want = arr[a].values + (arr[a].flags ? 0 : (size_t)t * frame_bytes);
            const uint8_t *have = got + (size_t)t * frame_bytes;
            if (arr[a].bound == 0 && arr[a].rms == 0) {
                FUZZ_CHECK(memcmp(want, have, frame_bytes) == 0);
                continue;
            }
            for (k = 0; k < frame_bytes; k += arr[a].es) {
                double x, y;
                if (arr[a].es == 4) {
                    float fx, fy;
                    memcpy(&fx, want + k, 4);
                    memcpy(&fy, have + k, 4);
                    x = fx;
                    y = fy;
                } else {
                    memcpy(&x, want + k, 8);
                    memcpy(&y, have + k, 8);
                }
                if (isfinite(x) && arr[a].rms > 0) {
                    sse += (y - x) * (y - x);
                } else if (isfinite(x)) {
                    if (!(fabs(y - x) <= arr[a].bound)) {
                        fprintf(stderr, "array bound violated: %.17g -> %.17g, bound %g\n", x, y,
                                arr[a].bound);
                        abort();
                    }
                } else {
                    FUZZ_CHECK(memcmp(want + k, have + k, arr[a].es) == 0);
                }
            }
            frame_sse[t] = sse;
        }
        if (arr[a].rms > 0) {
            /* Every block's RMS error within the target: a static array's one set of
             * values, a time-varying one's frames of each segment. */
            stm_array_stats ast;
            uint32_t s, segments = arr[a].flags ? 1 : stm_decoder_num_segments(dec);
            for (s = 0; s < segments; s++) {
                uint64_t first = 0, values;
                uint32_t frames = 1;
                double sum = 0;
                if (!arr[a].flags)
                    FUZZ_CHECK(stm_decoder_segment_info(dec, s, &first, &frames, NULL, NULL,
                                                        NULL, NULL) == STM_OK);
                for (t = (uint32_t)first; t < first + frames; t++)
                    sum += frame_sse[t];
                values = (uint64_t)frames * arr[a].tuples * arr[a].comps;
                if (!(sqrt(sum / (double)values) <= arr[a].rms)) {
                    fprintf(stderr, "array RMS target missed: segment %u, RMS %.17g, target %g\n",
                            s, sqrt(sum / (double)values), arr[a].rms);
                    abort();
                }
            }
            FUZZ_CHECK(stm_decoder_array_stats(dec, arr[a].index, &ast) == STM_OK);
            FUZZ_CHECK(ast.missed == 0);
        }
        free(frame_sse);
        free(got);
    }
    if (mesh_mode >= 2 && num_cells) {
        /* The cells come back as they were given. */
        uint8_t got_types[8];
        uint32_t got_offsets[9], got_points[64];
        FUZZ_CHECK(stm_decoder_connectivity_size(dec) == offsets[num_cells]);
        FUZZ_CHECK(stm_decoder_get_cells(dec, got_types, got_offsets, got_points) == STM_OK);
        FUZZ_CHECK(memcmp(got_offsets, offsets, (num_cells + 1) * sizeof(uint32_t)) == 0);
        FUZZ_CHECK(memcmp(got_points, points, offsets[num_cells] * sizeof(uint32_t)) == 0);
        FUZZ_CHECK(mesh_mode == 3 || memcmp(got_types, types, num_cells) == 0);
    }
    stm_decoder_free(dec);

    {
        /* ||A - A'|| against sqrt(1 - omega) ||A - E(A)||, in double. */
        double err2 = 0, dev2 = 0, amax = 0, err, bound, slack;
        for (t = 0; t < F; t++) {
            const double *a = pushed + 3 * (size_t)V * t, *b = back + 3 * (size_t)V * t;
            double c[3] = {0, 0, 0};
            for (v = 0; v < V; v++)
                for (i = 0; i < 3; i++)
                    c[i] += a[3 * v + i] / (double)V;
            for (v = 0; v < 3 * V; v++) {
                double d = (double)a[v] - b[v], e = (double)a[v] - c[v % 3];
                FUZZ_CHECK(isfinite(b[v]));
                err2 += d * d;
                dev2 += e * e;
                /* The magnitude the codecs work at: relative to the origin. */
                amax = fabs(a[v] - offset[v % 3]) > amax ? fabs(a[v] - offset[v % 3]) : amax;
            }
        }
        err = sqrt(err2);
        bound = sqrt(1.0 - omega) * sqrt(dev2);
        /* float32 storage of centre, scores and coefficients: a few ulps of the
         * largest coordinate per value. */
        slack = 1e-5 * (amax + scale) * sqrt((double)n) + 1e-9 * scale;
        if (codec == 3) {
            /* The KG target holds for the whole sequence as it holds per segment, or
             * the encoder reported the miss. */
            bound = target_kg / 100.0 * sqrt(dev2);
            if (bounded) {
                for (i = 0; i < n; i++)
                    if (!(fabs(pushed[i] - back[i]) <= max_error)) {
                        fprintf(stderr, "max error violated: V=%u F=%u mode=%u f64=%u "
                                "scale=%g offset=%g: coordinate %zu: |%.17g - %.17g| > "
                                "%.9g\n", V, F, adaptive, as_f64, scale, offset[0], i,
                                pushed[i], back[i], max_error);
                        abort();
                    }
                FUZZ_CHECK(!(stats.missed & STM_MISSED_BOUND));
                bound = HUGE_VAL;
            } else if (stats.missed & STM_MISSED_KG) {
                bound = HUGE_VAL; /* reported, not silent: the file says so */
            }
        }
        if (codec != 2 && !(err <= bound + slack)) {
            fprintf(stderr,
                    "error bound violated: mode=%u V=%u F=%u block=%u omega=%.17g "
                    "codec=%u f64=%u scale=%g offset=%g: |A-A'|=%.9g bound=%.9g slack=%.3g\n",
                    adaptive, V, F, block, omega, codec, as_f64, scale, offset[0], err, bound,
                    slack);
            abort();
        }
    }
    free(out.data);
    free(tris);
    free(xyz);
    free(pushed32);
    free(pushed);
    free(back);
    for (a = 0; a < num_arrays; a++)
        free(arr[a].values);
    return 0;
}
