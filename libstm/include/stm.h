/*
 * stm.h - libstm, compression of deforming mesh animations.
 *
 * This header is the manual of the library's stable C API.
 *
 * A deforming mesh animation is a fixed set of cells (triangles, quads, polygons,
 * tetrahedra, hexahedra, ...) over V vertices whose positions change in each of F
 * frames.  libstm stores it in a `.stm` file (docs/format.md): the sequence is cut into
 * temporal segments, each written as soon as it is encoded, and each segment's
 * positions are coded by a payload codec (stm_codec):
 *  - the trajectory codec (STM_CODEC_TRAJECTORY, the default; docs/codec.md): per
 *    vertex group, a PCA of the vertex trajectories, one quantization step tied across
 *    basis, mean and coefficients, integer prediction of the coefficients from their
 *    mesh neighbours, and adaptive range coding.  It meets a target KG error
 *    that looks like the original (by default: STED and vertex-normal error within
 *    the visual default's figures, STM_VISUAL_*), a target KG error
 *    (STM_PARAM_TARGET_KG), a target STED, a fixed step, or a bound on every
 *    coordinate's error (STM_PARAM_MAX_ERROR, STM_PARAM_MAX_ERROR_REL);
 *  - the paper's storage (STM_CODEC_PAPER; "Spatio-temporal segmentation based
 *    adaptive compression of dynamic mesh sequences", Sections 4.4-4.5): every vertex
 *    group as a mean plus a truncated PCA in float32, deflated, with the paper's
 *    adaptive segmentation (STM_MODE_ADAPTIVE, docs/segmentation.md) or fixed blocks;
 *    and its uniformly quantized variant (STM_CODEC_QUANTIZED).
 * Any frame reads back at once (random access), from a file or from memory.
 *
 * Conventions used by every function below:
 *  - Frames are arrays of 3*V floats laid out x0,y0,z0,x1,y1,z1,... (vertex-major,
 *    the numpy shape [V, 3]); several frames are concatenated ([F, V, 3]).
 *  - Every function that can fail returns an stm_status.  No function sets errno or
 *    any global state.  Objects that can fail keep a human-readable detail message
 *    of their last error, valid until the next call on the same object.
 *  - The caller owns every buffer it passes in, and the library never returns memory
 *    that the caller must free: sizes are queried first, then the caller provides
 *    the buffer.
 *  - Threads: the library has no mutable global state.  One object may be used by one
 *    thread at a time; different objects may be used from different threads at once.
 *  - Pointers documented as "may be NULL" may be NULL; all others must not be.
 *  - `*_free(NULL)` is a no-op.
 *
 * Copyright the libstm authors.  Licensed under the MIT licence (see LICENSE).
 */
#ifndef STM_H
#define STM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------------------------
 * Export control.  The build defines STM_BUILDING_LIBRARY while compiling libstm;
 * consumers of the static library define STM_STATIC (the CMake target and stm.pc do
 * this for them).
 * ------------------------------------------------------------------------------ */
#if defined(STM_STATIC)
#  define STM_API
#elif defined(_WIN32)
#  if defined(STM_BUILDING_LIBRARY)
#    define STM_API __declspec(dllexport)
#  else
#    define STM_API __declspec(dllimport)
#  endif
#elif defined(__GNUC__) && __GNUC__ >= 4
#  define STM_API __attribute__((visibility("default")))
#else
#  define STM_API
#endif

/* ---------------------------------------------------------------------------------
 * Versions
 * ------------------------------------------------------------------------------ */

/** Library version.  CMake reads these three lines to set the project version. */
#define STM_VERSION_MAJOR 0
#define STM_VERSION_MINOR 12
#define STM_VERSION_PATCH 0
/** The library version as one number, major*10000 + minor*100 + patch. */
#define STM_VERSION_NUMBER \
    (STM_VERSION_MAJOR * 10000 + STM_VERSION_MINOR * 100 + STM_VERSION_PATCH)

/**
 * Version of the `.stm` file format written by this library (docs/format.md).
 * A reader accepts every file whose major format version equals its own and whose
 * minor version is not newer; others give STM_ERROR_UNSUPPORTED.
 */
#define STM_FORMAT_VERSION_MAJOR 1
#define STM_FORMAT_VERSION_MINOR 8

/**
 * The version of the library actually linked, as STM_VERSION_NUMBER.  Compare it with
 * STM_VERSION_NUMBER to detect a header/library mismatch.
 */
STM_API unsigned stm_version_number(void);

/** The linked library's version as a static string "MAJOR.MINOR.PATCH". */
STM_API const char *stm_version_string(void);

/* ---------------------------------------------------------------------------------
 * Status codes.  Explicitly numbered; a number is never reused for another meaning.
 * ------------------------------------------------------------------------------ */
typedef enum stm_status {
    STM_OK = 0,
    /** An argument is invalid: NULL where forbidden, out of range, NaN/Inf
     *  coordinates, a cell index >= the vertex count, a wrong array size... */
    STM_ERROR_INVALID_ARGUMENT = 1,
    /** An allocation failed (through the object's allocator). */
    STM_ERROR_OUT_OF_MEMORY = 2,
    /** Reading or writing failed: cannot open the file, a short write, or a write
     *  callback returned non-zero. */
    STM_ERROR_IO = 3,
    /** The data is not a valid `.stm` stream: bad magic, failed CRC, inconsistent or
     *  absurd sizes, undecodable payload. */
    STM_ERROR_CORRUPT = 4,
    /** The stream ends before the requested data (a file cut short).  Complete
     *  segments before the cut remain readable. */
    STM_ERROR_TRUNCATED = 5,
    /** Valid data this library version cannot handle: a newer format version, an
     *  unknown payload codec, a parameter value reserved for later use. */
    STM_ERROR_UNSUPPORTED = 6,
    /** A call made in the wrong order (pushing frames before the mesh is set,
     *  changing parameters after the first frame, using a finished encoder...). */
    STM_ERROR_BAD_STATE = 7,
    /** LAPACK reported a failure (e.g. an eigensolver that did not converge). */
    STM_ERROR_NUMERIC = 8,
    /** Not an error: stm_encoder_finish() wrote a complete, valid file, but at least
     *  one segment misses a promise the parameters make (the KG target, the motion
     *  target, the error bound); stm_encoder_stats() and stm_decoder_stats() say which
     *  and by how much.  Callers that test `!= STM_OK` treat it as a failure, as they
     *  should unless they accept the miss. */
    STM_WARNING_TARGET_MISSED = 9
} stm_status;

/**
 * A static, English, one-line description of a status (never NULL; unknown values
 * give "unknown status").
 */
STM_API const char *stm_status_string(stm_status status);

/* ---------------------------------------------------------------------------------
 * Allocation and output hooks
 * ------------------------------------------------------------------------------ */

/**
 * Custom allocator, per object.  `alloc` returns NULL on failure; `free` accepts NULL.
 * Memory from `alloc` needs the alignment of malloc.  Pass NULL wherever an
 * `const stm_allocator *` is asked for to use malloc/free.  The structure is copied;
 * it need not outlive the call.  Its layout is frozen.
 */
typedef struct stm_allocator {
    void *(*alloc)(void *opaque, size_t size);
    void (*free)(void *opaque, void *ptr);
    void *opaque;
} stm_allocator;

/**
 * Output callback: write `size` bytes.  Return 0 on success, any other value on
 * failure (the encoder then stops with STM_ERROR_IO).  Bytes are handed over in order
 * and never revisited: the output never needs to be seekable.
 */
typedef int (*stm_write_fn)(void *opaque, const void *data, size_t size);

/* ---------------------------------------------------------------------------------
 * Cell types: the VTK cell-type numbers, so that VTK arrays can be passed unchanged.
 * Edges used by the codec and by STED are derived from the cells: the boundary
 * edges of each face for 2D cells, the edges of the solid for 3D cells.  Other VTK
 * types (Lagrange and Bezier cells, polyhedra, the other quadratic variants such as
 * VTK_QUADRATIC_LINEAR_QUAD) are refused as invalid arguments.
 * ------------------------------------------------------------------------------ */
typedef enum stm_cell_type {
    STM_CELL_VERTEX = 1,      /* 1 point, no edge */
    STM_CELL_LINE = 3,        /* 2 points */
    STM_CELL_POLY_LINE = 4,   /* n >= 2 points, n-1 edges */
    STM_CELL_TRIANGLE = 5,    /* 3 points */
    STM_CELL_POLYGON = 7,     /* n >= 3 points, n edges */
    STM_CELL_QUAD = 9,        /* 4 points */
    STM_CELL_TETRA = 10,      /* 4 points, 6 edges */
    STM_CELL_HEXAHEDRON = 12, /* 8 points, 12 edges, VTK point order */
    STM_CELL_WEDGE = 13,      /* 6 points, 9 edges, VTK point order */
    STM_CELL_PYRAMID = 14,    /* 5 points, 8 edges, VTK point order */
    /* Quadratic cells (format 1.5: a file that holds one is written as 1.5), in VTK's
     * point order: the corners as in the linear cell, then one mid-edge node per edge
     * of the linear cell in the order VTK lists them, then any centre nodes.  Each
     * edge of the linear cell counts as two edges, corner-mid and mid-corner; a
     * centre node is joined to the mid nodes around it (docs/connectivity.md). */
    STM_CELL_QUADRATIC_EDGE = 21,          /* 3 points: the ends 0, 1, then the mid 2 */
    STM_CELL_QUADRATIC_TRIANGLE = 22,      /* 6 points: corners 0-2, mids (0,1) (1,2) (2,0) */
    STM_CELL_QUADRATIC_QUAD = 23,          /* 8 points: corners 0-3, mids (0,1) .. (3,0) */
    STM_CELL_QUADRATIC_TETRA = 24,         /* 10 points: corners 0-3, mids (0,1) (1,2)
                                              (2,0) (0,3) (1,3) (2,3) */
    STM_CELL_QUADRATIC_HEXAHEDRON = 25,    /* 20 points: corners 0-7, mids (0,1) (1,2)
                                              (2,3) (3,0) (4,5) (5,6) (6,7) (7,4) (0,4)
                                              (1,5) (2,6) (3,7) */
    STM_CELL_QUADRATIC_WEDGE = 26,         /* 15 points: corners 0-5, mids (0,1) (1,2)
                                              (2,0) (3,4) (4,5) (5,3) (0,3) (1,4) (2,5) */
    STM_CELL_QUADRATIC_PYRAMID = 27,       /* 13 points: corners 0-4, mids (0,1) (1,2)
                                              (2,3) (3,0) (0,4) (1,4) (2,4) (3,4) */
    STM_CELL_BIQUADRATIC_QUAD = 28,        /* 9 points: the quadratic quad's 8, then the
                                              centre 8 */
    STM_CELL_TRIQUADRATIC_HEXAHEDRON = 29, /* 27 points: the quadratic hexahedron's 20,
                                              the face centres 20-25 of the faces x=0,
                                              x=1, y=0, y=1, z=0, z=1 (of VTK's reference
                                              cell), then the volume centre 26 */
    STM_CELL_BIQUADRATIC_TRIANGLE = 34     /* 7 points: the quadratic triangle's 6, then
                                              the centre 6 */
} stm_cell_type;

/* ---------------------------------------------------------------------------------
 * Payload codecs and segmentation modes: the values of STM_PARAM_CODEC and
 * STM_PARAM_MODE, and the codec ids stm_decoder_segment_info() reports.
 * ------------------------------------------------------------------------------ */
typedef enum stm_codec {
    /** The paper's storage (Section 4.4, Eq. 5-6): every vertex group as its per-frame
     *  centroid plus a truncated PCA (the number of components chosen by
     *  STM_PARAM_OMEGA), in float32, deflated.  With STM_PARAM_QUANT_BITS > 0 the
     *  encoder writes STM_CODEC_QUANTIZED instead. */
    STM_CODEC_PAPER = 1,
    /** The same PCA, every factor uniformly quantized with STM_PARAM_QUANT_BITS bits
     *  (16 when that is 0), deflated. */
    STM_CODEC_QUANTIZED = 2,
    /** The trajectory codec, the default (docs/codec.md): a PCA of the vertex
     *  trajectories per vertex group, one tied quantization step, integer spatial
     *  prediction and range coding; rate-controlled by STM_PARAM_TARGET_KG,
     *  STM_PARAM_TARGET_STED, STM_PARAM_STEP or bounded by STM_PARAM_MAX_ERROR. */
    STM_CODEC_TRAJECTORY = 3
} stm_codec;

typedef enum stm_mode {
    /** Fixed temporal blocks of STM_PARAM_BLOCK_FRAMES frames, one vertex group: the
     *  paper's "Adapted PCA" baseline (Section 5.3.1). */
    STM_MODE_FIXED = 0,
    /** The paper's adaptive spatio-temporal segmentation (Sections 4.1-4.5: initial
     *  temporal cut, vertex clustering and grouping, temporal segmentation, block cases
     *  I-IV; docs/segmentation.md). */
    STM_MODE_ADAPTIVE = 1,
    /** Long fixed blocks of STM_PARAM_LONG_BLOCK_FRAMES frames; the trajectory codec
     *  then chooses its own vertex groups (1 to 16).  The default: the trajectory codec
     *  loses bits at every temporal cut (docs/codec.md). */
    STM_MODE_LONG = 2
} stm_mode;

/** A static name of a codec ("paper", "quantized", "trajectory"; what the `stm` tool's
 *  --codec, pystm and the ParaView writer accept), or NULL for an unknown id. */
STM_API const char *stm_codec_name(stm_codec codec);

/** A static name of a mode ("fixed", "adaptive", "long"), or NULL if unknown. */
STM_API const char *stm_mode_name(stm_mode mode);

/* ---------------------------------------------------------------------------------
 * Encoder parameters.  Numbered explicitly; new parameters get new numbers, so that
 * the set can grow without breaking the ABI.  Every value is passed as a double;
 * integer parameters must hold integral values.  stm_param_bounds() gives the valid
 * range and the default of each; stm_param_count() and stm_param_at() enumerate them.
 * Of the rate controls of the trajectory codec, the first that is set (not 0) wins:
 * STM_PARAM_MAX_ERROR (or STM_PARAM_MAX_ERROR_REL), STM_PARAM_STEP,
 * STM_PARAM_TARGET_STED, STM_PARAM_TARGET_KG.  With none set (the default, 0.6.0 on)
 * the encoder meets the visual default: every segment, as decoded, has
 *   - STED (docs/metrics.md) at most STM_VISUAL_STED (0.01),
 *   - a mean vertex-normal error (stm_metric_normal_error()) at most
 *     STM_VISUAL_NORMAL_MEAN (1 degree) and a 95th percentile at most
 *     STM_VISUAL_NORMAL_P95 (3 degrees), or STM_PARAM_TARGET_NORMAL[_P95] when set,
 *   - a KG error at most STM_VISUAL_KG (0.5 %, the default before 0.6.0) and the
 *     motion target (STM_PARAM_TARGET_MOTION),
 * where the mesh lets them be measured (STED needs edges, the normals faces): the
 * coarsest step found by the KG search that keeps all of them (docs/codec.md,
 * "The visual default").  A point cloud gets the KG and motion targets alone.  The
 * normal targets also tighten a KG or STED target they are set beside; with a step
 * or a bound they are refused.  The paper's codecs (STM_CODEC_PAPER,
 * STM_CODEC_QUANTIZED) honour none of these controls, nor STM_PARAM_TARGET_MOTION:
 * any of them away from its default fails stm_encoder_open_* with
 * STM_ERROR_INVALID_ARGUMENT.
 * ------------------------------------------------------------------------------ */
typedef enum stm_param {
    /** Segmentation mode, an stm_mode.  Default STM_MODE_LONG (2). */
    STM_PARAM_MODE = 1,
    /** Frames per block in STM_MODE_FIXED (the last block may be shorter).
     *  Default 25. */
    STM_PARAM_BLOCK_FRAMES = 2,
    /** w, smoothing window of the initial temporal cut (Section 4.1).  Default 5. */
    STM_PARAM_W = 3,
    /** gamma_init, range of the initial temporal cut (Section 4.1).  Default 20. */
    STM_PARAM_GAMMA_INIT = 4,
    /** gamma_max, longest temporal segment (Section 4.3).  Default 50.  The adaptive
     *  encoder buffers max(gamma_init, gamma_max) frames. */
    STM_PARAM_GAMMA_MAX = 5,
    /** N_g, maximal number of vertex groups of STM_MODE_ADAPTIVE (Section 4.2.2).
     *  In STM_MODE_LONG the trajectory codec chooses 1 to 16 groups itself.
     *  Default 4. */
    STM_PARAM_GROUPS = 6,
    /** omega, information persistence rate of the paper's codecs: each PCA keeps the
     *  fewest components whose squared singular values sum to at least omega of the
     *  total (Sections 4.3-4.4); also the persistence rate of the adaptive
     *  segmentation.  In (0, 1].  Default 0.99. */
    STM_PARAM_OMEGA = 7,
    /** rho, fraction of edges labelled rigid: the quantile of the exponential
     *  distribution fitted to the edges' maximal length changes (Section 4.2.1).
     *  Default 0.2. */
    STM_PARAM_RHO = 8,
    /** eta, rings of overlap added to each vertex group for its PCA (Section 4.4).
     *  Default 2. */
    STM_PARAM_ETA = 9,
    /** lambda, kernel parameter of Eq. 3, in 1/length^2 of the displacements; 0
     *  chooses 1 / (median pairwise squared distance of the windows), which is
     *  scale-free.  Default 0. */
    STM_PARAM_LAMBDA = 10,
    /** Quantization of the paper's codecs: 0 = float32 payload as the paper stores it;
     *  8..24 = uniform quantization of centres, bases and coefficients with that many
     *  bits (STM_CODEC_QUANTIZED).  Default 0. */
    STM_PARAM_QUANT_BITS = 11,
    /** Worker threads the encoder may use: the vertex groups of the temporal
     *  segmentation (Section 4.3) and of each segment's PCA run in parallel; 1 =
     *  everything in the calling thread.  Default 1.  The output does not depend on
     *  it.  With more than 1, the encoder's allocator hooks are called from its worker
     *  threads too (they must be thread-safe; malloc is). */
    STM_PARAM_THREADS = 12,
    /** zlib level of the paper's payloads (Section 4.4, Eq. 6) and of the group
     *  labels, 1..9.  Default 6. */
    STM_PARAM_ZLIB_LEVEL = 13,
    /** Payload codec, an stm_codec.  Default STM_CODEC_TRAJECTORY (3). */
    STM_PARAM_CODEC = 14,
    /** Trajectory codec: the quantization step D of the per-vertex coefficients, in
     *  the units of the coordinates; 0 = chosen by the rate control.  Default 0. */
    STM_PARAM_STEP = 15,
    /** Trajectory codec: target KG error in percent (docs/metrics.md); the encoder
     *  finds the coarsest step whose decoded segment meets it (closed loop, per
     *  segment, so the whole stream meets it too).  Used when no other rate control is
     *  set; 0 = off: the visual default above.  Default 0 (0.5 before 0.6.0, which is
     *  what `target_kg 0.5` still gives: KG alone, the shading not checked). */
    STM_PARAM_TARGET_KG = 16,
    /** Trajectory codec: target STED (a fraction, docs/metrics.md) of every segment;
     *  0 = off.  Default 0. */
    STM_PARAM_TARGET_STED = 17,
    /** Trajectory codec: error bound.  Every decoded coordinate is within this
     *  absolute distance of the original (a residual correction is coded where the PCA
     *  model misses); 0 = off.  A bound below the float32 resolution of the
     *  coordinates fails the encode with STM_ERROR_INVALID_ARGUMENT.  Default 0. */
    STM_PARAM_MAX_ERROR = 18,
    /** Trajectory codec: the same bound as a fraction of a reference length, the
     *  bounding-box diagonal the caller declares in STM_PARAM_REFERENCE_EXTENT, or,
     *  when that is 0, the diagonal of the bounding box of the first frame; 0 = off.
     *  STM_PARAM_MAX_ERROR wins when both are set.  (The `stm` tool, pystm.encode and
     *  pvd2stm declare the diagonal of the whole animation, which they read first.)
     *  Default 0. */
    STM_PARAM_MAX_ERROR_REL = 19,
    /** Frames per block in STM_MODE_LONG, capped so that the frame buffer stays within
     *  STM_PARAM_BUFFER_MB.  Default 512. */
    STM_PARAM_LONG_BLOCK_FRAMES = 20,
    /** Memory budget of the long-block frame buffer, in MiB (at least 2 frames are
     *  always buffered).  Default 1024. */
    STM_PARAM_BUFFER_MB = 21,
    /** The reference length of STM_PARAM_MAX_ERROR_REL, in the units of the
     *  coordinates: typically the bounding-box diagonal of the whole animation
     *  (stm_metric_bbox_diagonal()) when the caller knows it before streaming, so that
     *  a relative bound means the same for every part of a dataset; 0 = the diagonal
     *  of the first frame.  Default 0. */
    STM_PARAM_REFERENCE_EXTENT = 22,
    /** The motion target, in percent: with STM_PARAM_TARGET_KG (no STED target, step
     *  or bound set), every segment also keeps the RMS error of the displacement from
     *  the file's first frame within this fraction of the RMS displacement itself
     *  (stm_metric_motion_error()), so that a series that barely moves is not coded as
     *  a static shape plus noise.  0 = no motion target.  Default 5.  (format 1.2) */
    STM_PARAM_TARGET_MOTION = 23,
    /** Trajectory codec: the mean vertex-normal error of every segment, in degrees
     *  (stm_metric_normal_error(), measured by the encoder on the segment as decoded),
     *  kept within this by a finer step; with the visual default it replaces
     *  STM_VISUAL_NORMAL_MEAN, with a KG or STED target it is checked beside it.
     *  Needs faces (a mesh without any records nothing and promises nothing); refused
     *  with STM_PARAM_STEP or a bound.  0 = off.  Default 0.  (0.6.0) */
    STM_PARAM_TARGET_NORMAL = 24,
    /** The same for the 95th percentile of the vertex-normal error, in degrees; with
     *  the visual default it replaces STM_VISUAL_NORMAL_P95.  Default 0.  (0.6.0) */
    STM_PARAM_TARGET_NORMAL_P95 = 25,
    /** The order of the vertices and cells in the file.  0 = as given (default; with
     *  the trajectory codec a mesh of triangles then costs 7-19 bits per triangle on
     *  the shared meshes, CONN encoding 4, format 1.7, since 0.11.0).  1 =
     *  the file may reorder them for the smallest connectivity: when the output opens,
     *  the encoder numbers the vertices and orders the cells along a traversal of the
     *  mesh (a triangle reached through an edge may also start at another of its
     *  points, orientation kept), and permutes alike every frame pushed (float32 and
     *  float64) and every point and cell array; the decoded file is the mesh in that
     *  order.  A mesh of triangles only is then coded in about 2 bits per triangle
     *  (CONN encoding 3, format 1.4: older readers refuse the file as a newer
     *  version); other meshes keep CONN encoding 2, in the new order.  2 = the same,
     *  and the input ids are stored losslessly as static uint32 arrays
     *  "stm_original_point_ids" (decoded vertex v was input vertex ids[v]) and, with
     *  cells, "stm_original_cell_ids", declared after the caller's arrays.  Each
     *  push is copied once to be permuted; messages name the caller's vertex ids.  Default
     *  0.  (0.7.0) */
    STM_PARAM_REORDER = 26
#ifdef STM_EXPERIMENTAL
    ,
    /* Tuning knobs of the trajectory codec for experiments (issue 17's studies, say).
     * Their meaning and their ids may change in any release: they are not part of
     * the stable API and appear only when STM_EXPERIMENTAL is defined before stm.h is
     * included.  stm_param_count() does not count them; stm_param_bounds(),
     * stm_param_name() and stm_encoder_set_param() know them. */

    /** Components are kept while their coefficients' variance exceeds this many times
     *  the quantization noise D^2/12; 0 = the codec's choice (4 for KG and the error
     *  bound; the STED search also tries 64 and 1024).  Default 0. */
    STM_PARAM_EXPERIMENTAL_KEEP_FACTOR = 1001,
    /** The most k-means vertex groups the trajectory codec tries in STM_MODE_LONG
     *  (1 = one group only).  Default 16. */
    STM_PARAM_EXPERIMENTAL_MAX_GROUPS = 1002,
    /** The trajectory codec quantizes a group's basis column j with step c D / S_j and
     *  its mean with c D / sqrt(V_g) (D the coefficients' step, S_j the column's
     *  singular value, V_g the group's vertices; docs/codec.md); this is c, 0 = the
     *  codec's choice: 3 under a STED target and at the visual default, 1 under a KG
     *  target, a step or an error bound (1 everywhere before 0.10.0).  Default 0.
     *  (0.10.0) */
    STM_PARAM_EXPERIMENTAL_BASIS_STEP_FACTOR = 1003
#endif
} stm_param;

/** The visual default's figures (the rate controls above, docs/codec.md): STED, mean
 *  and 95th-percentile vertex-normal error in degrees, and KG error in percent. */
#define STM_VISUAL_STED 0.01
#define STM_VISUAL_NORMAL_MEAN 1.0
#define STM_VISUAL_NORMAL_P95 3.0
#define STM_VISUAL_KG 0.5

/**
 * Valid range and default of a parameter.  Any of the output pointers may be NULL.
 * Returns STM_OK, or STM_ERROR_INVALID_ARGUMENT for an unknown parameter.
 */
STM_API stm_status stm_param_bounds(stm_param param, double *min_value,
                                    double *max_value, double *default_value);

/** A static name for a parameter ("omega", "gamma_max", ...), or NULL if unknown. */
STM_API const char *stm_param_name(stm_param param);

/** The number of stable parameters this library knows (experimental ones excluded). */
STM_API unsigned stm_param_count(void);

/** The id of stable parameter `index` (0 <= index < stm_param_count()), in increasing
 *  id order; 0 for an index out of range. */
STM_API stm_param stm_param_at(unsigned index);

/* ---------------------------------------------------------------------------------
 * Encoder, streaming (Section 4.5: the sequence is processed block by block).
 *
 *   stm_encoder *enc;
 *   stm_encoder_create(&enc, NULL);
 *   stm_encoder_set_param(enc, STM_PARAM_OMEGA, 0.999);      optional
 *   stm_encoder_set_triangles(enc, V, T, tris);               or set_mesh
 *   stm_encoder_open_file(enc, "out.stm");                    or open_callback
 *   stm_encoder_push_frames(enc, xyz, n, NULL);               any number of times
 *   stm_encoder_finish(enc);
 *   stm_encoder_free(enc);
 *
 * Memory stays bounded by the frames of the block being segmented (a few times
 * 3*V*block floats) plus the connectivity, whatever the length of the sequence.
 * Each completed segment is written as soon as it is encoded, so that a crash leaves
 * a file whose complete segments can still be read.  When writing to a path the
 * encoder writes a temporary file in PATH's folder, "PATH.XXXXXXXX.partial" with a
 * name no other writer uses (created exclusively, never through a symbolic link),
 * and on a successful finish syncs it to disk and renames it to PATH, so a file at
 * PATH is always complete and two encoders writing the same PATH never touch each
 * other's output; on failure or free before finish the temporary file is removed
 * (stm_encoder_temporary_path() names it, for a program that must remove it from a
 * signal handler).
 *
 * Failures: a call that returns STM_ERROR_INVALID_ARGUMENT for its own arguments, or
 * STM_ERROR_BAD_STATE, changes nothing.  Any other failure of open, push or finish
 * (out of memory, an I/O error, a numerical failure, a bound the data cannot meet)
 * leaves the encoder failed: its output is abandoned (a partial file is removed) and
 * every later call but the queries and free returns STM_ERROR_BAD_STATE, keeping the
 * detail message of the first failure.
 * ------------------------------------------------------------------------------ */
typedef struct stm_encoder stm_encoder;

/**
 * Create an encoder with default parameters.  `allocator` may be NULL.
 * Returns STM_OK; STM_ERROR_INVALID_ARGUMENT if `out` is NULL; STM_ERROR_OUT_OF_MEMORY.
 * On failure *out is NULL.
 */
STM_API stm_status stm_encoder_create(stm_encoder **out, const stm_allocator *allocator);

/** Free an encoder; an unfinished output file is removed.  NULL is a no-op. */
STM_API void stm_encoder_free(stm_encoder *enc);

/**
 * Set a parameter.  Allowed until the output is opened.
 * Returns STM_OK; STM_ERROR_INVALID_ARGUMENT for a NULL encoder, an unknown parameter
 * or a value outside stm_param_bounds() (or not integral for an integer parameter);
 * STM_ERROR_BAD_STATE once the output is open, or after finish or a failure.
 */
STM_API stm_status stm_encoder_set_param(stm_encoder *enc, stm_param param, double value);

/** Read a parameter's current value into *value.  Returns STM_OK, or
 *  STM_ERROR_INVALID_ARGUMENT for a NULL pointer or an unknown parameter. */
STM_API stm_status stm_encoder_get_param(const stm_encoder *enc, stm_param param,
                                         double *value);

/**
 * Set the mesh: `num_vertices` points and `num_cells` cells in the VTK layout.
 * Cell c has type `cell_types[c]` (an stm_cell_type) and the point ids
 * `connectivity[cell_offsets[c] .. cell_offsets[c+1]-1]`; `cell_offsets` has
 * num_cells+1 entries starting at 0.  `cell_types` may be NULL, meaning all cells are
 * polygons (triangles when they have 3 points).  With num_cells = 0 the three arrays
 * may be NULL (a point cloud: no edges).  A mesh with a quadratic cell
 * (STM_CELL_QUADRATIC_EDGE and after) is written as format 1.5.
 * The arrays are copied.  Must be called once, before the output is opened.
 * Returns STM_OK; STM_ERROR_INVALID_ARGUMENT for num_vertices = 0 or above 2^30, a
 * point id >= num_vertices, an unknown cell type, a point count that does not fit the
 * cell type, offsets not starting at 0 or decreasing, NULL arrays with cells;
 * STM_ERROR_OUT_OF_MEMORY; STM_ERROR_BAD_STATE if the mesh is already set.
 */
STM_API stm_status stm_encoder_set_mesh(stm_encoder *enc, uint32_t num_vertices,
                                        size_t num_cells, const uint8_t *cell_types,
                                        const uint32_t *cell_offsets,
                                        const uint32_t *connectivity);

/** Convenience: set a triangle mesh, `triangles` holding 3*num_triangles point ids.
 *  Returns what stm_encoder_set_mesh() returns. */
STM_API stm_status stm_encoder_set_triangles(stm_encoder *enc, uint32_t num_vertices,
                                             size_t num_triangles,
                                             const uint32_t *triangles);

/**
 * Write the output to a file (see the crash-safety note above).  The header and the
 * connectivity are written at once.
 * Returns STM_OK; STM_ERROR_INVALID_ARGUMENT for a NULL path or parameters the codec
 * cannot honour together; STM_ERROR_IO if PATH is a directory or the temporary file
 * cannot be created or written; STM_ERROR_OUT_OF_MEMORY; STM_ERROR_BAD_STATE if the
 * mesh is not set or an output is already open.
 */
STM_API stm_status stm_encoder_open_file(stm_encoder *enc, const char *path);

/** Write the output through `write` (called with `opaque`), in order, unseekable.
 *  Returns STM_OK; STM_ERROR_INVALID_ARGUMENT for a NULL `write`; STM_ERROR_IO if the
 *  callback fails on the header or the connectivity; otherwise as open_file. */
STM_API stm_status stm_encoder_open_callback(stm_encoder *enc, stm_write_fn write,
                                             void *opaque);

/**
 * Push `num_frames` frames (3*V floats each, concatenated).  `times` may be NULL
 * (frame f then gets time f, counted over the whole sequence); otherwise it holds one
 * time per frame, and times must increase strictly over the whole sequence.
 * Coordinates must be finite (NaN/Inf give STM_ERROR_INVALID_ARGUMENT and nothing of
 * the batch is kept).  Frames are copied; encoding and writing happen as blocks fill.
 * num_frames = 0 is allowed and does nothing.
 * Returns STM_OK; STM_ERROR_INVALID_ARGUMENT for a NULL xyz, a coordinate that is not
 * finite or a time that is not finite or not after the previous one (nothing of the
 * batch kept, the encoder still usable), or, when a segment is encoded, a bound below
 * the float32 resolution of its coordinates; STM_ERROR_BAD_STATE if no output is open;
 * STM_ERROR_OUT_OF_MEMORY; STM_ERROR_IO (writing a segment); STM_ERROR_NUMERIC (an
 * eigensolver failed).
 */
STM_API stm_status stm_encoder_push_frames(stm_encoder *enc, const float *xyz,
                                           size_t num_frames, const double *times);

/**
 * stm_encoder_push_frames() for float64 coordinates: the same rules and statuses.
 * Positions are coded relative to an origin the encoder chooses per axis from the
 * first frame (stored in double in every segment), so that a body far from the origin
 * keeps its precision; the file records that its input was float64
 * (stm_decoder_input_precision()), and targets and bounds are met against these
 * values (stm_decoder_read_frames_f64() reads them back).  Either push may follow the
 * other.
 */
STM_API stm_status stm_encoder_push_frames_f64(stm_encoder *enc, const double *xyz,
                                               size_t num_frames, const double *times);

/**
 * What a segment, a file or an encoder achieved, as recorded in each segment (format
 * 1.2; stm_decoder_segment_stats(), stm_decoder_stats(), stm_encoder_stats()).  The
 * errors are measured against the input as pushed (relative to each segment's
 * origin, in double), over every frame and coordinate they cover.
 */
typedef struct stm_error_stats {
    /** KG error in percent (stm_metric_kg_error()); NaN if the shape has no spread. */
    double kg_percent;
    /** Largest absolute coordinate error (an upper bound for float64 input: the
     *  float32 rounding of the relative coordinates is added). */
    double max_error;
    /** Motion error in percent (stm_metric_motion_error(), from the file's first
     *  frame); NaN when nothing moves. */
    double motion_percent;
    /** STED (fraction) of each segment on its own, frame-weighted over segments,
     *  measured by the encoder on the segment as decoded (0.4.0 on; NaN in files of
     *  0.3.0).  NaN also when the mesh has no edges, when its vertices' neighbourhoods
     *  are too large to hold (more than 64 edge ids per edge: very high valence) and
     *  STED is not the target, when a segment's first frame is a single point, or when
     *  the file has no record. */
    double sted;
    /** Sums behind the figures, so that records combine: squared error, squared
     *  spread about each frame's centroid, squared motion error, squared motion. */
    double kg_num, kg_den, motion_num, motion_den;
    /** Frames covered. */
    uint64_t num_frames;
    /** STM_MISSED_* bits: the promises missed (0 = every one kept). */
    uint32_t missed;
    /** 1 if the figures are recorded (format 1.2 segments); 0 for older files, whose
     *  other fields are then NaN or 0. */
    uint32_t recorded;
} stm_error_stats;

/** Bits of stm_error_stats.missed. */
#define STM_MISSED_KG 1u        /**< the KG target (STM_PARAM_TARGET_KG) */
#define STM_MISSED_MOTION 2u    /**< the motion target (STM_PARAM_TARGET_MOTION) */
#define STM_MISSED_BOUND 4u     /**< the error bound (STM_PARAM_MAX_ERROR[_REL]) */
#define STM_MISSED_STED 8u      /**< the STED target (STM_PARAM_TARGET_STED) */
#define STM_MISSED_ARRAY 16u    /**< an array's error bound or RMS target
                                     (stm_encoder_set_array_bound, _target_rms) */
#define STM_MISSED_NORMAL 32u   /**< the vertex-normal error (STM_PARAM_TARGET_NORMAL[_P95]
                                 *   or the visual default's) */

/**
 * The figures of every segment written so far, combined (sums added, the largest
 * error, STED frame-weighted).  Valid after finish too.  Returns STM_OK;
 * STM_ERROR_INVALID_ARGUMENT for NULL.
 */
STM_API stm_status stm_encoder_stats(const stm_encoder *enc, stm_error_stats *stats);

/**
 * Encode the frames still buffered, write the index and the trailer, and close the
 * output (syncing the temporary file and renaming it to PATH).  After finish, only free and the queries
 * below work.
 * Returns STM_OK; STM_WARNING_TARGET_MISSED when the file is complete but a segment
 * missed a promise (see stm_encoder_stats(); the encoder first retries such a segment
 * with tighter settings); STM_ERROR_BAD_STATE if no output is open or no frame was
 * pushed; otherwise the failures of stm_encoder_push_frames() and STM_ERROR_IO when
 * closing or renaming the file fails.
 */
STM_API stm_status stm_encoder_finish(stm_encoder *enc);

/** Bytes written so far (0 for NULL). */
STM_API uint64_t stm_encoder_bytes_written(const stm_encoder *enc);

/** Frames pushed so far (0 for NULL). */
STM_API uint64_t stm_encoder_frames_pushed(const stm_encoder *enc);

/** The temporary file being written while an output opened with
 *  stm_encoder_open_file() is unfinished; NULL otherwise (a callback output, before
 *  open, after finish, after a failure or for NULL).  Valid until the next call on the
 *  encoder.  A program that is interrupted may remove this file (unlink() is safe in
 *  a signal handler); the encoder removes it itself on failure and on free. */
STM_API const char *stm_encoder_temporary_path(const stm_encoder *enc);

/** Detail message of the encoder's last error ("" if none).  Never NULL. */
STM_API const char *stm_encoder_error_detail(const stm_encoder *enc);

/* ---------------------------------------------------------------------------------
 * Arrays: point and cell data beside the positions (format 1.3, docs/fields.md).
 *
 * A file holds any number of named arrays.  Each is point data (one tuple per vertex)
 * or cell data (one tuple per cell), has 1 to STM_ARRAY_MAX_COMPONENTS components of
 * one stm_dtype, and is static (one set of values for the whole file) or time-varying
 * (values at every frame, random access per frame as for positions).  Integer arrays
 * are stored exactly; float arrays, static or not, are stored exactly unless an error
 * bound is set (stm_encoder_set_array_bound), which then holds on every value, or a
 * target RMS error (stm_encoder_set_array_target_rms), which then holds on every
 * segment, or both.
 *
 *   stm_encoder_set_mesh(enc, ...);
 *   stm_encoder_add_array(enc, "velocity", STM_POINT_DATA, STM_DTYPE_FLOAT64, 3, 0, &v);
 *   stm_encoder_set_array_bound(enc, v, 0, 1e-4, 0);          optional
 *   stm_encoder_set_array_target_rms(enc, v, 0, 1e-5, 0);     optional
 *   stm_encoder_open_file(enc, "out.stm");
 *   for each batch: stm_encoder_push_array(enc, v, values, n);  then push_frames(.., n, ..)
 *
 * A file without arrays is written as format 1.2, byte for byte as before; a file with
 * arrays is format 1.3, which readers before 0.5.0 refuse (STM_ERROR_UNSUPPORTED)
 * instead of showing the positions without the arrays.
 * ------------------------------------------------------------------------------ */

/** Element types of arrays (the numbers are the format's, docs/format.md). */
typedef enum stm_dtype {
    STM_DTYPE_INT8 = 1,
    STM_DTYPE_UINT8 = 2,
    STM_DTYPE_INT16 = 3,
    STM_DTYPE_UINT16 = 4,
    STM_DTYPE_INT32 = 5,
    STM_DTYPE_UINT32 = 6,
    STM_DTYPE_INT64 = 7,
    STM_DTYPE_UINT64 = 8,
    STM_DTYPE_FLOAT32 = 9,
    STM_DTYPE_FLOAT64 = 10
} stm_dtype;

/** Bytes of one element of `dtype` (1, 2, 4 or 8), or 0 for an unknown dtype. */
STM_API size_t stm_dtype_size(stm_dtype dtype);

/** A static name of a dtype ("int8", ..., "uint64", "float32", "float64"), or NULL. */
STM_API const char *stm_dtype_name(stm_dtype dtype);

/** What an array's tuples belong to. */
typedef enum stm_association {
    STM_POINT_DATA = 0, /**< one tuple per vertex */
    STM_CELL_DATA = 1   /**< one tuple per cell, in the order of the cells */
} stm_association;

/** Flag of stm_encoder_add_array(): one set of values for the whole file. */
#define STM_ARRAY_STATIC 1u
/** Most components of one array (a 3x3 tensor). */
#define STM_ARRAY_MAX_COMPONENTS 9
/** Longest array name, in bytes of UTF-8 (without the terminating zero). */
#define STM_ARRAY_MAX_NAME 255
/** Most arrays in one file. */
#define STM_MAX_ARRAYS 4096

/**
 * Declare an array.  After the mesh is set, before the output is opened.  `name` is
 * 1 to STM_ARRAY_MAX_NAME bytes without a zero byte, unique among the arrays of its
 * association; `flags` is 0 or STM_ARRAY_STATIC.  *index (may be NULL) receives the
 * array's index (0, 1, ... in declaration order), which the decoder gives it too.
 * Returns STM_OK; STM_ERROR_INVALID_ARGUMENT for a NULL encoder or name, an empty,
 * too long or duplicate name, an unknown association, dtype or flag, 0 or more than
 * STM_ARRAY_MAX_COMPONENTS components, cell data on a mesh without cells, or more
 * than STM_MAX_ARRAYS arrays (nothing declared, the encoder usable);
 * STM_ERROR_BAD_STATE before the mesh is set or once the output is open;
 * STM_ERROR_OUT_OF_MEMORY.
 */
STM_API stm_status stm_encoder_add_array(stm_encoder *enc, const char *name,
                                         stm_association association, stm_dtype dtype,
                                         uint32_t components, uint32_t flags,
                                         uint32_t *index);

/**
 * An error bound for a float array: every decoded value is within `max_error` of the
 * original, or, when max_error is 0, within max_error_rel times a reference range:
 * `reference_range` when it is not 0 (the caller knows the range of the whole series,
 * as the `stm` tool, pystm and pvd2stm do), otherwise the range (largest minus
 * smallest value, over every component) of the first batch pushed.  Both 0: stored
 * exactly (the default).  A value that the bound cannot hold in the array's dtype, or
 * that is not finite, is stored exactly.  Before the output is opened.
 * Returns STM_OK; STM_ERROR_INVALID_ARGUMENT for a NULL encoder, an unknown index, an
 * integer array, a negative or non-finite figure (nothing changed);
 * STM_ERROR_BAD_STATE once the output is open.
 */
STM_API stm_status stm_encoder_set_array_bound(stm_encoder *enc, uint32_t index,
                                               double max_error, double max_error_rel,
                                               double reference_range);

/**
 * A target RMS error for a float array: the RMS error of the decoded values of every
 * block (a static array's values; a time-varying array's frames of one segment), and
 * so of the whole file, is at most `rms_error`, or, when rms_error is 0, at most
 * rms_error_rel times a reference range: `reference_range` when it is not 0, otherwise
 * the range of the first batch pushed (as stm_encoder_set_array_bound; a first batch
 * of one value gives RMS 0: stored exactly).  Both 0: no target (the default).  The
 * encoder codes each block on the coarsest grid it finds whose RMS error, measured on
 * the block decoded again, meets the target (a few tries per block), within the error
 * bound when one is set too: both then hold.  A block that still misses (never
 * expected: its last try has a bound of the target) is recorded as missed,
 * STM_WARNING_TARGET_MISSED with STM_MISSED_ARRAY at finish.  The file records the
 * bound each block was coded with and its measured errors (stm_decoder_array_stats),
 * not the target.  Before the output is opened.
 * Returns STM_OK; STM_ERROR_INVALID_ARGUMENT for a NULL encoder, an unknown index, an
 * integer array, a negative or non-finite figure (nothing changed);
 * STM_ERROR_BAD_STATE once the output is open.
 */
STM_API stm_status stm_encoder_set_array_target_rms(stm_encoder *enc, uint32_t index,
                                                    double rms_error, double rms_error_rel,
                                                    double reference_range);

/**
 * Push the values of an array, in its dtype: `num_frames` frames of N x components
 * elements (N = the vertex count for point data, the cell count for cell data; tuple
 * by tuple, components adjacent).  A static array is pushed once, with num_frames = 1,
 * before the first stm_encoder_push_frames().  A time-varying array's frames are
 * pushed before the positions of the same frames: when frames are pushed, every
 * time-varying array must hold values for them.  The values are copied.  After the
 * output is opened.
 * Returns STM_OK; STM_ERROR_INVALID_ARGUMENT for a NULL encoder or values, an unknown
 * index, num_frames other than 1 for a static array (nothing kept, the encoder
 * usable); STM_ERROR_BAD_STATE if no output is open, for a static array pushed twice
 * or after the first frames; STM_ERROR_OUT_OF_MEMORY.
 */
STM_API stm_status stm_encoder_push_array(stm_encoder *enc, uint32_t index,
                                          const void *values, size_t num_frames);

/** What is stored of an array and how well (stm_encoder_array_stats(),
 *  stm_decoder_array_stats()). */
typedef struct stm_array_stats {
    /** Bytes of its coded values in the stream (their chunk parts, docs/format.md). */
    uint64_t bytes;
    /** Values stored (frames x tuples x components; the static ones once). */
    uint64_t num_values;
    /** The absolute bound the values were coded with (the largest over segments;
     *  with an RMS target, the bound the encoder chose); 0 for an array stored
     *  exactly. */
    double bound;
    /** Largest absolute error of a decoded value, measured by the encoder on what it
     *  wrote (0 for exact storage; NaN and infinities, stored exactly, count 0). */
    double max_error;
    /** RMS error of the decoded values, measured likewise. */
    double rms_error;
    /** Values stored exactly because the bound could not hold them in the dtype or
     *  they are not finite. */
    uint64_t exact_values;
    /** 1 if a value misses the bound or a block's RMS error the target (never
     *  expected: the encoder checks every value; a miss is STM_WARNING_TARGET_MISSED
     *  with STM_MISSED_ARRAY). */
    uint32_t missed;
} stm_array_stats;

/** The figures of array `index` over every segment written so far.  Returns STM_OK;
 *  STM_ERROR_INVALID_ARGUMENT for a NULL pointer or an unknown index. */
STM_API stm_status stm_encoder_array_stats(const stm_encoder *enc, uint32_t index,
                                           stm_array_stats *stats);

/* ---------------------------------------------------------------------------------
 * Decoder, random access.
 *
 * Opening reads the header, checks the connectivity chunk and reads the index at the
 * end of the file; the cells are decoded when first needed.
 * If the file was cut short (no valid index), the decoder scans the segments instead
 * and exposes every complete one; stm_decoder_is_truncated() then returns 1.
 * Reading a frame decodes its segment once and keeps it, so that stepping through
 * the frames of one segment does not inflate it again.  The segment queries
 * (stm_decoder_segment_info() and the two after it) read and check a segment's chunk
 * and parse its header, but never decode its payload, and leave the decoded segment
 * kept as it was.
 * Queries that return a count or a version return 0 for NULL or for a decoder
 * without an open stream.
 * ------------------------------------------------------------------------------ */
typedef struct stm_decoder stm_decoder;

/** Create a decoder (no file yet).  `allocator` may be NULL.  Returns STM_OK;
 *  STM_ERROR_INVALID_ARGUMENT if `out` is NULL; STM_ERROR_OUT_OF_MEMORY.  On failure
 *  *out is NULL. */
STM_API stm_status stm_decoder_create(stm_decoder **out, const stm_allocator *allocator);

/** Free a decoder and close its file.  NULL is a no-op. */
STM_API void stm_decoder_free(stm_decoder *dec);

/**
 * Worker threads the decoder may use (the calling thread included); 1, the default,
 * does everything in the calling thread.  With more, the trajectory codec decodes the
 * vertex groups of a segment in parallel (each group is its own range-coded stream)
 * and a stm_decoder_read_frames() call of several frames reconstructs them in
 * parallel.  The frames do not depend on it: every coordinate is computed by the same
 * operations in the same order (bit for bit, on every thread count).  With more than
 * 1, the allocator hooks are called from the worker threads too (they must be
 * thread-safe; malloc is).  May be called at any time, also between reads.  Returns
 * STM_OK; STM_ERROR_INVALID_ARGUMENT for a NULL decoder or 0 threads.  (0.7.0)
 */
STM_API stm_status stm_decoder_set_threads(stm_decoder *dec, uint32_t threads);

/**
 * Tell the decoder which vertices the caller will read, so that it decodes only what
 * they need: a reader of one piece of a mesh (ParaView under MPI) then spends the
 * time and memory of its piece.  The trajectory codec decodes only the vertex groups
 * of a segment that hold one of the `count` vertices `ids` (any order, repeats
 * allowed; the groups are the segment's own, stm_decoder_segment_labels()); the
 * other codecs decode everything.  Afterwards stm_decoder_read_frames() and
 * _read_frames_f64() write the listed vertices' coordinates exactly as without a
 * subset, bit for bit; the coordinates of the other vertices are unspecified (some
 * are left as the buffer held them).  count 0 (ids may then be NULL) restores the
 * default: every vertex.  The list is copied; a segment decoded before is decoded
 * again at the next read.  Opening a stream clears the subset.  Arrays
 * (stm_decoder_read_array) are not affected.  Returns STM_OK;
 * STM_ERROR_INVALID_ARGUMENT for a NULL decoder, NULL ids with a count, or an id at
 * or beyond num_vertices (nothing changed); STM_ERROR_BAD_STATE if no stream is open;
 * STM_ERROR_OUT_OF_MEMORY.  (0.7.0)
 */
STM_API stm_status stm_decoder_set_vertex_subset(stm_decoder *dec, size_t count,
                                                 const uint32_t *ids);

/** Vertex groups the decoder has decoded and skipped (stm_decoder_set_vertex_subset)
 *  since the stream was opened, over every segment and every read, so that a caller can
 *  see the subset at work.  Either pointer may be NULL.  Returns STM_OK;
 *  STM_ERROR_INVALID_ARGUMENT for a NULL decoder; STM_ERROR_BAD_STATE if no stream is
 *  open.  (0.7.0) */
STM_API stm_status stm_decoder_group_counts(const stm_decoder *dec, uint64_t *decoded,
                                            uint64_t *skipped);

/**
 * Open a `.stm` file, closing the stream open before.  The file stays open until free
 * or the next open.
 * Returns STM_OK (also for a file cut short after its connectivity: see
 * stm_decoder_is_truncated()); STM_ERROR_INVALID_ARGUMENT for a NULL path; STM_ERROR_IO
 * (cannot open or read); STM_ERROR_CORRUPT (not a .stm stream, or damaged);
 * STM_ERROR_TRUNCATED (not even the header and connectivity are complete);
 * STM_ERROR_UNSUPPORTED (a newer format version); STM_ERROR_OUT_OF_MEMORY.  After a
 * failure no stream is open.
 */
STM_API stm_status stm_decoder_open_file(stm_decoder *dec, const char *path);

/**
 * Open a `.stm` stream held in memory.  The memory is borrowed, not copied: it must
 * stay valid and unchanged until free or the next open.  Same statuses as open_file
 * (STM_ERROR_INVALID_ARGUMENT for NULL data with a size, never STM_ERROR_IO).
 */
STM_API stm_status stm_decoder_open_memory(stm_decoder *dec, const void *data,
                                           size_t size);

/** 1 if the stream has no valid index (cut short), 0 otherwise. */
STM_API int stm_decoder_is_truncated(const stm_decoder *dec);

/** Format version of the open stream as major*256 + minor; 0 if none is open. */
STM_API unsigned stm_decoder_format_version(const stm_decoder *dec);

/** Vertex count of the open stream (0 if none). */
STM_API uint32_t stm_decoder_num_vertices(const stm_decoder *dec);

/** Frames readable from the open stream (complete segments only). */
STM_API uint64_t stm_decoder_num_frames(const stm_decoder *dec);

/** Number of cells, and the length of the connectivity array (from the header: no
 *  decoding). */
STM_API size_t stm_decoder_num_cells(const stm_decoder *dec);
STM_API size_t stm_decoder_connectivity_size(const stm_decoder *dec);

/**
 * Copy the cells out, in the layout of stm_encoder_set_mesh: `cell_types` holds
 * num_cells bytes, `cell_offsets` num_cells+1 entries, `connectivity`
 * connectivity_size entries.  Any of the three may be NULL to skip it.  Opening checks
 * the connectivity chunk (its CRC and sizes); its cells are decoded by the first call
 * that needs them (this one, or reading a frame of a trajectory-codec segment).
 * Returns STM_OK; STM_ERROR_INVALID_ARGUMENT for a NULL decoder; STM_ERROR_BAD_STATE if
 * no stream is open; STM_ERROR_CORRUPT if the cells do not decode or disagree with the
 * header's counts; STM_ERROR_OUT_OF_MEMORY.
 */
STM_API stm_status stm_decoder_get_cells(const stm_decoder *dec, uint8_t *cell_types,
                                         uint32_t *cell_offsets, uint32_t *connectivity);

/**
 * Bytes the connectivity takes in the stream: its whole CONN chunk (docs/format.md),
 * so that rates can be reported with and without it.  0 if no stream is open.
 */
STM_API uint64_t stm_decoder_connectivity_bytes(const stm_decoder *dec);

/**
 * How the connectivity is coded (the `CONN` chunk's encoding, docs/format.md and
 * docs/connectivity.md), read at open without decoding it: 1 = the cell arrays
 * deflated (zlib); 2 = the cells range coded in their order (format 1.1); 3 = the
 * traversal coder of a reordered triangle mesh (STM_PARAM_REORDER, format 1.4); 4 =
 * the order-keeping traversal coder of a triangle mesh in its own order (format 1.7).
 * 0 if no stream is open.  (0.12.0)
 */
STM_API uint32_t stm_decoder_connectivity_encoding(const stm_decoder *dec);

/** Copy the time of every readable frame into `times` (num_frames doubles).
 *  Returns STM_OK; STM_ERROR_INVALID_ARGUMENT for a NULL pointer; STM_ERROR_BAD_STATE if
 *  no stream is open. */
STM_API stm_status stm_decoder_get_times(const stm_decoder *dec, double *times);

/** The encoder parameter recorded in the stream.  Returns STM_OK;
 *  STM_ERROR_INVALID_ARGUMENT for a NULL pointer or a parameter unknown to this library
 *  or not recorded; STM_ERROR_BAD_STATE if no stream is open.  STM_PARAM_THREADS is
 *  never recorded: it does not change the output.  Parameters that came after format
 *  1.1 (STM_PARAM_REFERENCE_EXTENT on) are recorded only when not at their default,
 *  and read back as their default when absent. */
STM_API stm_status stm_decoder_get_param(const stm_decoder *dec, stm_param param,
                                         double *value);

/** Number of complete temporal segments. */
STM_API uint32_t stm_decoder_num_segments(const stm_decoder *dec);

/**
 * The segment that holds frame `frame`, and that segment's first frame and frame
 * count (any output pointer but `segment` may be NULL).  Answered from the index
 * (or the scan of a truncated file) without reading any segment: a viewer can map
 * time steps to segments cheaply.  Returns STM_OK; STM_ERROR_INVALID_ARGUMENT for a
 * NULL decoder or `segment`, or a frame at or past stm_decoder_num_frames();
 * STM_ERROR_BAD_STATE if no stream is open.
 */
STM_API stm_status stm_decoder_segment_of_frame(const stm_decoder *dec, uint64_t frame,
                                                uint32_t *segment, uint64_t *first_frame,
                                                uint32_t *num_frames);

/**
 * Facts about segment s: its first frame and frame count, the bytes it takes in the
 * stream (its whole chunk), its segmentation case (0 = fixed block, 1..4 = the cases
 * I..IV of the paper's Section 4.5), its payload codec id (docs/format.md) and its
 * number of vertex groups.  Any output pointer may be NULL.  Reads and checks the
 * segment's chunk and parses its header; does not decode its payload.
 * Returns STM_OK; STM_ERROR_INVALID_ARGUMENT for a NULL decoder or a segment at or past
 * stm_decoder_num_segments(); STM_ERROR_BAD_STATE if no stream is open;
 * STM_ERROR_CORRUPT if the chunk fails its CRC, disagrees with the index or its header
 * is invalid; STM_ERROR_IO (a file that cannot be read); STM_ERROR_OUT_OF_MEMORY.
 */
STM_API stm_status stm_decoder_segment_info(stm_decoder *dec, uint32_t segment,
                                            uint64_t *first_frame, uint32_t *num_frames,
                                            uint64_t *bytes, uint32_t *segmentation_case,
                                            uint32_t *codec, uint32_t *num_groups);

/** Vertex count and number of PCA components of group g of segment s.  Returns what
 *  stm_decoder_segment_info() returns, and STM_ERROR_INVALID_ARGUMENT for a group at or
 *  past the segment's group count. */
STM_API stm_status stm_decoder_segment_group(stm_decoder *dec, uint32_t segment,
                                             uint32_t group, uint32_t *num_vertices,
                                             uint32_t *num_components);

/** Per-vertex group label (0-based) of segment s, num_vertices entries.  Returns what
 *  stm_decoder_segment_info() returns, and STM_ERROR_INVALID_ARGUMENT for NULL labels. */
STM_API stm_status stm_decoder_segment_labels(stm_decoder *dec, uint32_t segment,
                                              uint32_t *labels);

/**
 * Decode frame t (0-based) into `xyz` (3*V floats).
 * Returns STM_OK; STM_ERROR_INVALID_ARGUMENT for a NULL pointer or t >= num_frames;
 * STM_ERROR_BAD_STATE if no stream is open; STM_ERROR_CORRUPT if its segment fails its
 * CRC or cannot be decoded (or, for a trajectory-codec segment, the connectivity it
 * predicts along does not decode); STM_ERROR_UNSUPPORTED if its segment uses a payload codec
 * this library does not know, or lies beyond float32's range (float64 input near 1e38
 * and beyond: read it with stm_decoder_read_frames_f64); STM_ERROR_IO;
 * STM_ERROR_OUT_OF_MEMORY.  On failure the contents of xyz are unspecified.
 */
STM_API stm_status stm_decoder_read_frame(stm_decoder *dec, uint64_t t, float *xyz);

/** Decode `count` consecutive frames starting at `first` into `xyz`
 *  (3*V*count floats).  Same statuses as stm_decoder_read_frame(); the frames must lie
 *  in [0, num_frames). */
STM_API stm_status stm_decoder_read_frames(stm_decoder *dec, uint64_t first,
                                           uint64_t count, float *xyz);

/** stm_decoder_read_frames() into float64 (3*V*count doubles): each segment's origin
 *  is added in double, so that a float64 input far from the origin comes back with
 *  the precision it was coded with.  Same statuses. */
STM_API stm_status stm_decoder_read_frames_f64(stm_decoder *dec, uint64_t first,
                                               uint64_t count, double *xyz);

/** 64 if the file records float64 input (its first segment's frames were pushed with
 *  stm_encoder_push_frames_f64(); each segment records its own, see
 *  docs/format.md), 32 otherwise (and for files before format 1.2); 0 for NULL or a
 *  decoder without an open stream.  Reads the first segment's header only. */
STM_API unsigned stm_decoder_input_precision(stm_decoder *dec);

/** The figures recorded for segment s (stm_error_stats; recorded = 0 before format
 *  1.2).  Reads and checks the segment's chunk; never decodes.  Returns what
 *  stm_decoder_segment_info() returns, and STM_ERROR_INVALID_ARGUMENT for NULL stats. */
STM_API stm_status stm_decoder_segment_stats(stm_decoder *dec, uint32_t segment,
                                             stm_error_stats *stats);

/** The origin of segment s (format 1.2; 0, 0, 0 before): its coded positions are
 *  relative to it, and decoding adds it in double.  Reads and checks the segment's
 *  chunk; never decodes.  Returns what stm_decoder_segment_info() returns, and
 *  STM_ERROR_INVALID_ARGUMENT for a NULL origin. */
STM_API stm_status stm_decoder_segment_origin(stm_decoder *dec, uint32_t segment,
                                              double origin[3]);

/** The figures of the whole file: every segment's record combined as
 *  stm_encoder_stats() does (recorded = 1 only if every segment has one).  Reads every
 *  segment chunk, decodes none.  Same statuses as stm_decoder_segment_stats(). */
STM_API stm_status stm_decoder_stats(stm_decoder *dec, stm_error_stats *stats);

/* ---- Arrays (format 1.3) --------------------------------------------------------- */

/** Arrays in the open stream (0 for none, for NULL, or before 1.3). */
STM_API uint32_t stm_decoder_num_arrays(const stm_decoder *dec);

/** The declaration of an array. */
typedef struct stm_array_info {
    /** Its name, zero-terminated; valid while the stream is open. */
    const char *name;
    stm_association association;
    stm_dtype dtype;
    uint32_t components;
    /** STM_ARRAY_STATIC or 0. */
    uint32_t flags;
    /** The bound as the encoder was given it (stm_encoder_set_array_bound; 0, 0, 0:
     *  none, stored exactly unless an RMS target was set, which the file does not
     *  record); the absolute bound each block was coded with is in stm_array_stats. */
    double max_error, max_error_rel, reference_range;
    /** Tuples per frame: the vertex count or the cell count. */
    uint64_t num_tuples;
} stm_array_info;

/** The declaration of array `index`.  Returns STM_OK; STM_ERROR_INVALID_ARGUMENT for a
 *  NULL pointer or an index at or past stm_decoder_num_arrays(); STM_ERROR_BAD_STATE if
 *  no stream is open. */
STM_API stm_status stm_decoder_array_info(const stm_decoder *dec, uint32_t index,
                                          stm_array_info *info);

/** The index of the array of that name and association.  Returns STM_OK;
 *  STM_ERROR_INVALID_ARGUMENT for a NULL pointer or no such array; STM_ERROR_BAD_STATE
 *  if no stream is open. */
STM_API stm_status stm_decoder_find_array(const stm_decoder *dec, const char *name,
                                          stm_association association, uint32_t *index);

/**
 * Decode the values of array `index` at frames [first, first + count) into `values`,
 * in the array's own dtype: count x num_tuples x components elements.  A static array
 * gives its one set of values for every frame asked.  Stepping forward through the
 * frames of a segment continues where the last read stopped; reading backwards
 * within a segment decodes it again from its first frame.
 * Returns STM_OK; STM_ERROR_INVALID_ARGUMENT for a NULL pointer, an unknown index or
 * frames outside [0, num_frames); STM_ERROR_BAD_STATE if no stream is open;
 * STM_ERROR_CORRUPT if the array's chunk fails its CRC, is missing or does not decode;
 * STM_ERROR_IO; STM_ERROR_OUT_OF_MEMORY.  On failure the contents of values are
 * unspecified.
 */
STM_API stm_status stm_decoder_read_array(stm_decoder *dec, uint32_t index, uint64_t first,
                                          uint64_t count, void *values);

/** The figures recorded for array `index` over every segment (reads every segment's
 *  array chunk, decodes none).  Returns STM_OK; STM_ERROR_INVALID_ARGUMENT for a NULL
 *  pointer or an unknown index; STM_ERROR_BAD_STATE if no stream is open;
 *  STM_ERROR_CORRUPT; STM_ERROR_IO; STM_ERROR_OUT_OF_MEMORY. */
STM_API stm_status stm_decoder_array_stats(stm_decoder *dec, uint32_t index,
                                           stm_array_stats *stats);

/** Detail message of the decoder's last error ("" if none).  Never NULL. */
STM_API const char *stm_decoder_error_detail(const stm_decoder *dec);

/* ---------------------------------------------------------------------------------
 * Probing: is this a .stm stream?
 * ------------------------------------------------------------------------------ */

/** Bytes of a stream's start that stm_probe() needs. */
#define STM_PROBE_BYTES 12

/**
 * Checks the first `size` bytes of a stream (STM_PROBE_BYTES suffice; more are
 * ignored) without allocating or reading anything else.  Returns STM_OK for the
 * `.stm` magic with a format version this library reads, storing that version as
 * major*256 + minor in *format_version (which may be NULL); STM_ERROR_UNSUPPORTED for
 * the magic with another version (stored too); STM_ERROR_TRUNCATED for fewer than
 * STM_PROBE_BYTES bytes that begin like a `.stm` stream; STM_ERROR_CORRUPT for anything
 * else (not a `.stm` stream); STM_ERROR_INVALID_ARGUMENT for NULL data with a size.
 */
STM_API stm_status stm_probe(const void *data, size_t size, unsigned *format_version);

/* ---------------------------------------------------------------------------------
 * Metrics (docs/metrics.md: their definitions and the defaults the field uses).
 * `original` and `decoded` hold num_frames frames of 3*num_vertices floats each.
 * Computation is in double.  Each returns STM_OK, or STM_ERROR_INVALID_ARGUMENT for
 * NULL arrays, NaN/Inf coordinates and the cases listed with it.
 * ------------------------------------------------------------------------------ */

/**
 * KG error (Karni & Gotsman 2004; the paper's Eq. 11), in percent:
 * 100 * ||A - A'||_F / ||A - E(A)||_F, E(A) holding each frame's centroid.
 * STM_ERROR_INVALID_ARGUMENT if a size is 0 or the denominator is 0.
 */
STM_API stm_status stm_metric_kg_error(uint32_t num_vertices, uint64_t num_frames,
                                       const float *original, const float *decoded,
                                       double *kg_percent);

/**
 * Largest absolute coordinate error max |a - a'| over all coordinates, and the
 * diagonal of the bounding box of the whole original animation.  `bbox_diagonal`
 * may be NULL.  STM_ERROR_INVALID_ARGUMENT also if a size is 0.
 */
STM_API stm_status stm_metric_max_error(uint32_t num_vertices, uint64_t num_frames,
                                        const float *original, const float *decoded,
                                        double *max_abs_error, double *bbox_diagonal);

/**
 * The axis-aligned bounding box of every point of `num_frames` frames of `xyz` (3V
 * floats each), merged into `box` (x, y, z minima, then x, y, z maxima): start from an
 * empty box (minima +HUGE_VAL, maxima -HUGE_VAL) and call it once per batch to get the
 * box of a stream read in batches.  `diagonal` (may be NULL) receives the diagonal of
 * the merged box, 0 while it is empty.  num_frames may be 0.  STM_ERROR_INVALID_ARGUMENT
 * also for num_vertices = 0 or a NULL box.
 */
STM_API stm_status stm_metric_bbox(uint32_t num_vertices, uint64_t num_frames,
                                   const float *xyz, double box[6], double *diagonal);

/**
 * The diagonal of the bounding box of every point of every frame: the length that
 * STM_PARAM_MAX_ERROR_REL and STM_PARAM_REFERENCE_EXTENT refer to, and the second
 * result of stm_metric_max_error().  STM_ERROR_INVALID_ARGUMENT also if a size is 0.
 */
STM_API stm_status stm_metric_bbox_diagonal(uint32_t num_vertices, uint64_t num_frames,
                                            const float *xyz, double *diagonal);

/**
 * STED (Vasa & Skala 2011) with the defaults of the authors' tool: neighbourhood
 * width 1 ring, dt = 0.0003, temporal window half-size 5, c = 9.144e-05.  Edges come
 * from the cells (layout of stm_encoder_set_mesh).  Outputs as fractions; `sted_s` and
 * `sted_t` (the spatial and temporal parts) may be NULL.  `allocator` may be NULL.
 * STM_ERROR_INVALID_ARGUMENT also for NaN/Inf coordinates, invalid cells, and, with more
 * than one frame, an original frame 0 of zero extent (no length scale D).
 * STM_ERROR_OUT_OF_MEMORY.  On failure the outputs are not written.
 */
STM_API stm_status stm_metric_sted(uint32_t num_vertices, uint64_t num_frames,
                                   const float *original, const float *decoded,
                                   size_t num_cells, const uint8_t *cell_types,
                                   const uint32_t *cell_offsets,
                                   const uint32_t *connectivity,
                                   const stm_allocator *allocator, double *sted,
                                   double *sted_s, double *sted_t);

/**
 * What stm_metric_normal_error() measures: the angle between the original's and the
 * decoded animation's vertex normals (docs/metrics.md, "Vertex-normal error"), over
 * every vertex that lies on a face and every frame.
 */
typedef struct stm_normal_error {
    /** Mean angle in degrees over the `counted` vertex-frame pairs; NaN if none. */
    double mean_deg;
    /** 95th percentile in degrees, nearest rank, from a histogram of 0.001-degree
     *  bins: a measured angle at most 0.001 degree above the exact nearest-rank
     *  value, never below it; NaN if none. */
    double p95_deg;
    /** Largest angle in degrees (what nearly degenerate faces dominate); NaN if none. */
    double max_deg;
    /** Vertex-frame pairs measured. */
    uint64_t counted;
    /** Vertex-frame pairs left out because the original or the decoded normal is the
     *  zero vector (every face around the vertex collapsed, or their normals cancel
     *  exactly). */
    uint64_t degenerate;
    /** Vertices on no face (only in vertex, line or poly-line cells, inside a volume,
     *  or in no cell), left out in every frame. */
    uint32_t faceless;
} stm_normal_error;

/**
 * Vertex-normal error: per frame, each face is cut into the fan of its first point,
 * triangle (p0, p1, p2) adds (p1-p0) x (p2-p0) to its three vertices (area weights),
 * and the angle between the original's and the decoded sum at each vertex is
 * measured.  The faces are the 2D cells (triangle, quad, polygon) and the boundary
 * faces of the 3D cells (tetra, hexahedron, wedge, pyramid: their faces in VTK's
 * outward order, less those that two or more 3D cells share); a quadratic cell's faces
 * are cut into linear pieces through its nodes (docs/metrics.md); connectivity as in
 * stm_encoder_set_mesh (`cell_types` NULL: all polygons).  Results in *result (its
 * counts say what was left out); with no vertex-frame pair measured (no face, every
 * normal zero) STM_OK with NaN angles.  `allocator` may be NULL.  Returns STM_OK;
 * STM_ERROR_INVALID_ARGUMENT for NULL arrays or result, a size 0, a 3*V*F array size
 * that overflows size_t, NaN/Inf coordinates and invalid cells;
 * STM_ERROR_OUT_OF_MEMORY.  On failure *result is not written.
 */
STM_API stm_status stm_metric_normal_error(uint32_t num_vertices, uint64_t num_frames,
                                           const float *original, const float *decoded,
                                           size_t num_cells, const uint8_t *cell_types,
                                           const uint32_t *cell_offsets,
                                           const uint32_t *connectivity,
                                           const stm_allocator *allocator,
                                           stm_normal_error *result);

/**
 * The vertex-normal error of the segments an encoder has written so far, as it
 * measured each on the segment as decoded (after finish too): `counted`, `degenerate`
 * and the mean over every segment's vertex-frame pairs, `p95_deg` and `max_deg` the
 * largest of the segments' (so each segment's 95th percentile is at most p95_deg).
 * Measured only where a normal target applies (STM_PARAM_TARGET_NORMAL[_P95] or the
 * visual default) and the mesh has faces; otherwise counted is 0 and the angles NaN.
 * The file does not record these figures (format 1.2's segment record has no field
 * for them): a segment that missed a normal target is reported by
 * stm_encoder_finish() (STM_WARNING_TARGET_MISSED, STM_MISSED_NORMAL in
 * stm_encoder_stats()).  Returns STM_OK; STM_ERROR_INVALID_ARGUMENT for NULL.  (0.6.0)
 */
STM_API stm_status stm_encoder_normal_error(const stm_encoder *enc, stm_normal_error *result);

/**
 * Motion error in percent: 100 * sqrt(sum |(a_t - a_0) - (a'_t - a'_0)|^2 /
 * sum |a_t - a_0|^2) over frames t and vertices, a_0 being frame 0 of `original` and
 * a'_0 frame 0 of `decoded` (or `reference` and `decoded_reference`, one frame each,
 * when not NULL: the first frame of a file whose later frames these are).  It says
 * how much of the motion is lost, where KG (relative to the shape's spread) does not.
 * STM_ERROR_INVALID_ARGUMENT also if a size is 0, for one of the two references
 * without the other, or if nothing moves (the denominator is 0).
 */
STM_API stm_status stm_metric_motion_error(uint32_t num_vertices, uint64_t num_frames,
                                           const float *original, const float *decoded,
                                           const float *reference,
                                           const float *decoded_reference,
                                           double *motion_percent);

/** Bits per vertex per frame: 8 * bytes / (V * F); 0 if V or F is 0. */
STM_API double stm_metric_bpvf(uint64_t bytes, uint32_t num_vertices,
                               uint64_t num_frames);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* STM_H */
