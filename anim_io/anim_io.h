/*
 * anim_io.h - reading and writing deforming-mesh animations in common exchange
 * formats: OBJ meshes, POINTCACHE2 (.pc2), MDD (.mdd) and sequences of OBJ frames.
 *
 * This is the I/O library (anim_io/, CMake target stm_anim_io) of the `stm` tool, the
 * tests, the benchmarks and the Python bindings.  It is NOT part of libstm's stable
 * ABI: names, structures and functions may change between releases.
 *
 * Conventions:
 *  - Every function that can fail returns an stm_aio_status and takes a caller-owned
 *    message buffer `err` of `err_size` bytes as its last arguments.  On failure a
 *    one-line, NUL-terminated English message (cut to fit) is written there; on
 *    success the buffer is set to "".  `err` may be NULL (or err_size 0) to discard
 *    the message.  Nothing is ever printed, errno and global state are not relied
 *    upon by callers, and nothing calls exit().
 *  - Frames are arrays of 3*V floats x0,y0,z0,x1,y1,z1,... (as in stm.h); several
 *    frames are concatenated.  Frames and vertices are counted from 0 in messages.
 *  - Cells use the VTK layout of stm_encoder_set_mesh(): cell_types (uint8 VTK
 *    numbers: 5 triangle, 9 quad, 7 polygon, ...), cell_offsets (num_cells+1 entries
 *    from 0) and connectivity (0-based point ids).
 *  - Readers never load a whole point cache: they stream frames into caller buffers.
 *  - Writers write to a temporary name of their own in the output's folder,
 *    "PATH.XXXXXXXX.partial" (8 hexadecimal digits; a file created with O_WRONLY |
 *    O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, mode 0666, or a directory created by
 *    mkdir), sync it to disk (fsync) and rename it to the final name only on a
 *    successful close, then sync the folder; on any failure, and on abort, the
 *    temporary output is removed.  A file or directory at the final name is therefore
 *    always complete; two writers of one PATH never touch each other's temporary
 *    output (a name that exists is skipped, never opened); a symbolic link planted at
 *    the temporary name is never followed, and one at PATH is replaced by the rename,
 *    its target untouched.
 *  - Objects are not thread-safe; different objects may be used from different
 *    threads.  `*_close(NULL)` and `*_abort(NULL)` are no-ops.
 *  - Numbers in OBJ files are parsed with strtod(): the LC_NUMERIC locale must use '.'
 *    as the decimal point (the default "C" locale does).
 */
#ifndef STM_ANIM_IO_H
#define STM_ANIM_IO_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum stm_aio_status {
    STM_AIO_OK = 0,
    /** An argument is invalid (NULL, zero count, out-of-range id, NaN to write...). */
    STM_AIO_ERROR_INVALID_ARGUMENT = 1,
    /** An allocation failed. */
    STM_AIO_ERROR_OUT_OF_MEMORY = 2,
    /** The operating system refused: cannot open, read, write, rename, list... */
    STM_AIO_ERROR_IO = 3,
    /** The content is malformed: bad number, bad signature, header inconsistent with
     *  the file size (truncated data, absurd counts), index out of range, NaN/Inf
     *  coordinate, no vertices, ... */
    STM_AIO_ERROR_FORMAT = 4,
    /** The frames of an OBJ sequence disagree (vertex count or faces). */
    STM_AIO_ERROR_MISMATCH = 5,
    /** Valid data the target format cannot hold (3D cells in an OBJ, more frames than
     *  a PC2 header can count), or an OBJ file larger than STM_AIO_OBJ_MAX_BYTES. */
    STM_AIO_ERROR_UNSUPPORTED = 6
} stm_aio_status;

/** Static one-line description of a status (never NULL). */
const char *stm_aio_status_string(stm_aio_status status);

/** 1 if `s` ends with `suffix`, compared case-insensitively (ASCII), else 0. */
int stm_aio_ends_with_ci(const char *s, const char *suffix);

/* ---------------------------------------------------------------------------------
 * Meshes
 * ------------------------------------------------------------------------------ */

/**
 * A mesh read from an OBJ file.  All arrays are malloc()ed by the reader and released
 * by stm_aio_mesh_free().  A zero-initialised structure is an empty mesh.
 */
typedef struct stm_aio_mesh {
    uint32_t num_vertices;
    float *positions;        /* 3 * num_vertices */
    size_t num_cells;
    uint8_t *cell_types;     /* num_cells: 5 triangle, 9 quad, 7 polygon (>= 5 points) */
    uint32_t *cell_offsets;  /* num_cells + 1, cell_offsets[0] = 0 */
    uint32_t *connectivity;  /* cell_offsets[num_cells], 0-based */
} stm_aio_mesh;

/**
 * The largest OBJ file read (and written: a frame whose text would be larger is
 * refused), 4 GiB.  Reading holds the whole text and then the mesh's arrays, so it is
 * what bounds the memory of an OBJ reader; real meshes stay far below it (4 GiB of OBJ
 * text is some 60 million vertices with their triangles, at the 63 bytes per vertex of
 * the shared data sets).
 */
#define STM_AIO_OBJ_MAX_BYTES ((uint64_t)1 << 32)

/** Free the arrays of `mesh` and zero it.  NULL is a no-op. */
void stm_aio_mesh_free(stm_aio_mesh *mesh);

/**
 * Read an OBJ file: `v x y z [w ...]` lines give vertices (extra numbers such as w or
 * vertex colours are checked and ignored); `f` lines give faces of 3 or more points,
 * with 1-based indices, optionally `i/t`, `i//n` or `i/t/n`, and negative indices
 * relative to the vertices read so far.  Other lines (vn, vt, g, o, s, usemtl, l,
 * comments, any keyword of ASCII letters, digits and '_', lines with nothing visible)
 * are ignored.  A UTF-8 byte order mark at the start of the text is skipped; a keyword
 * holding any other byte outside printable ASCII, or 'v'/'f' glued to a number, is a
 * damaged record (STM_AIO_ERROR_FORMAT naming the line), never silently ignored.
 * Faces are kept as they are: triangles, quads, polygons.
 * On success `*mesh` holds the mesh (free with stm_aio_mesh_free); on failure it is
 * zeroed.  STM_AIO_ERROR_IO if the file cannot be read or is not a regular file (a
 * directory, a FIFO, a device: refused before it is opened, naming what it is);
 * STM_AIO_ERROR_UNSUPPORTED if it is larger than STM_AIO_OBJ_MAX_BYTES (refused before
 * anything is read); STM_AIO_ERROR_FORMAT for a PC2 or .stm file (told by its
 * signature: "PATH is a PC2 point cache, not an OBJ file"), a
 * malformed number, an index of 0 or out of range, a face of fewer than 3 points, a
 * NaN/Inf (or float-overflowing) coordinate, or no vertex at all; messages give
 * "PATH:LINE:".
 */
stm_aio_status stm_aio_read_obj(const char *path, stm_aio_mesh *mesh, char *err,
                                size_t err_size);

/**
 * Same as stm_aio_read_obj on `size` bytes of OBJ text held in memory (no NUL
 * needed).  `name` (may be NULL) is used in messages in place of the path.
 */
stm_aio_status stm_aio_parse_obj(const char *text, size_t size, const char *name,
                                 stm_aio_mesh *mesh, char *err, size_t err_size);

/**
 * Write one frame as an OBJ file (v lines, then f lines for 2D cells, l lines for
 * lines and poly-lines, p lines for vertex cells).  `num_cells` may be 0 (the three
 * cell arrays may then be NULL); `cell_types` may be NULL (all polygons).
 * What stm_aio_read_obj would refuse is refused: STM_AIO_ERROR_UNSUPPORTED for 3D cells
 * (tetra, hexahedron, wedge, pyramid) and for a file that would be larger than
 * STM_AIO_OBJ_MAX_BYTES (removed); STM_AIO_ERROR_INVALID_ARGUMENT for an id >=
 * num_vertices, a face (a 2D cell) of fewer than 3 points or a NaN/Inf coordinate.
 * Written through "PATH.XXXXXXXX.partial", synced and renamed.
 */
stm_aio_status stm_aio_write_obj(const char *path, uint32_t num_vertices,
                                 const float *xyz, size_t num_cells,
                                 const uint8_t *cell_types, const uint32_t *cell_offsets,
                                 const uint32_t *connectivity, char *err, size_t err_size);

/* ---------------------------------------------------------------------------------
 * Streaming animation reader: PC2, MDD, or a sequence of OBJ frames.
 * ------------------------------------------------------------------------------ */

typedef enum stm_aio_format {
    /** Decide from the path: a directory, a glob pattern (containing * ? or [) or a
     *  path ending in .obj is an OBJ sequence; a file starting with the PC2 signature
     *  or ending in .pc2 is PC2; a path ending in .mdd is MDD (case-insensitive). */
    STM_AIO_FORMAT_AUTO = 0,
    STM_AIO_FORMAT_PC2 = 1,
    STM_AIO_FORMAT_MDD = 2,
    STM_AIO_FORMAT_OBJ_SEQUENCE = 3
} stm_aio_format;

typedef struct stm_aio_reader stm_aio_reader;

/**
 * Open an animation.  PC2: the POINTCACHE2 layout (12-byte signature
 * "POINTCACHE2\0", int32 version 1, int32 points, float32 start frame, float32
 * sample rate, int32 samples, then float32 x,y,z per point per sample, all
 * little-endian).  MDD: big-endian int32 frames, int32 points, float32 time per frame,
 * then float32 x,y,z per point per frame.  The header is checked against the file
 * size: the data must be exactly as long as the header says.  OBJ sequence: `path` is
 * a directory (every non-hidden regular *.obj file in it) or a glob(3) pattern, in
 * natural order (digit runs compared as numbers, so frame2 < frame10); the first file
 * gives the mesh (stm_aio_reader_mesh) and every later one must have the same vertex
 * count and the same faces (checked as the frames are read: STM_AIO_ERROR_MISMATCH
 * naming the file).
 * STM_AIO_ERROR_IO (missing or unreadable file, no match, a PC2/MDD/OBJ path that is
 * not a regular file: a FIFO or a device is refused before it is opened, naming what
 * it is), STM_AIO_ERROR_UNSUPPORTED (an OBJ frame larger than STM_AIO_OBJ_MAX_BYTES),
 * STM_AIO_ERROR_FORMAT
 * (wrong signature or version, malformed or absurd header, truncated data, non-finite
 * start/rate/time), STM_AIO_ERROR_INVALID_ARGUMENT.  On failure *out is NULL.
 */
stm_aio_status stm_aio_reader_open(stm_aio_reader **out, const char *path,
                                   stm_aio_format format, char *err, size_t err_size);

/** Close the reader and free it.  NULL is a no-op. */
void stm_aio_reader_close(stm_aio_reader *reader);

/** The format actually opened (never STM_AIO_FORMAT_AUTO). */
stm_aio_format stm_aio_reader_format(const stm_aio_reader *reader);

uint32_t stm_aio_reader_num_vertices(const stm_aio_reader *reader);
uint64_t stm_aio_reader_num_frames(const stm_aio_reader *reader);

/**
 * 1 if the format stores frame times (PC2: start + i * rate; MDD: its time table),
 * 0 for OBJ sequences (whose frame times are reported as 0, 1, 2, ...).
 */
int stm_aio_reader_has_times(const stm_aio_reader *reader);

/** Time of frame `frame` (< num_frames; else 0).  Times are not checked for order. */
double stm_aio_reader_frame_time(const stm_aio_reader *reader, uint64_t frame);

/** PC2 start frame and sample rate (both outputs may be NULL); 0 for other formats. */
int stm_aio_reader_pc2_timing(const stm_aio_reader *reader, float *start, float *rate);

/**
 * The mesh of an OBJ sequence (its first file), or NULL for PC2/MDD.  Owned by the
 * reader; valid until close.
 */
const stm_aio_mesh *stm_aio_reader_mesh(const stm_aio_reader *reader);

/**
 * The files the reader reads: `path` for PC2 and MDD (one file), the frame files of
 * an OBJ sequence in order.  stm_aio_reader_file() returns file `index` (< the count;
 * else NULL), owned by the reader.  A program writing an output can check that it is
 * none of them.
 */
size_t stm_aio_reader_num_files(const stm_aio_reader *reader);
const char *stm_aio_reader_file(const stm_aio_reader *reader, size_t index);

/** Index of the next frame stm_aio_reader_read() returns. */
uint64_t stm_aio_reader_tell(const stm_aio_reader *reader);

/** Make `frame` (<= num_frames) the next frame to read. */
stm_aio_status stm_aio_reader_seek(stm_aio_reader *reader, uint64_t frame, char *err,
                                   size_t err_size);

/**
 * Read up to `max_frames` frames, from the current position, into `xyz`
 * (3 * V * max_frames floats).  *frames_read (may be NULL) receives the number read,
 * 0 at the end.  STM_AIO_ERROR_FORMAT for a NaN/Inf coordinate (message naming the
 * frame and vertex), a file changed under the reader (short read) or a malformed OBJ
 * frame; STM_AIO_ERROR_MISMATCH for an OBJ frame that differs from the first.  After
 * an error the position is unspecified and the contents of `xyz` too.
 */
stm_aio_status stm_aio_reader_read(stm_aio_reader *reader, float *xyz, size_t max_frames,
                                   size_t *frames_read, char *err, size_t err_size);

/* ---------------------------------------------------------------------------------
 * Streaming writers.  Each writes to a temporary name and renames on close (see the
 * conventions at the top).
 * ------------------------------------------------------------------------------ */

/** PC2 writer (samples are counted in the header, so the frame count comes first). */
typedef struct stm_aio_pc2_writer stm_aio_pc2_writer;

/**
 * Create "PATH.XXXXXXXX.partial" and write the header for `num_frames` frames of
 * `num_vertices` points (both <= INT32_MAX, else STM_AIO_ERROR_UNSUPPORTED;
 * num_vertices >= 1).  `start` and `rate` are the PC2 start frame and sample rate,
 * stored as float32: each must be finite and within the float32 range (|x| <=
 * FLT_MAX), as the reader requires, else STM_AIO_ERROR_INVALID_ARGUMENT before any
 * file is created (NaN, Inf, 1e300).
 */
stm_aio_status stm_aio_pc2_writer_open(stm_aio_pc2_writer **out, const char *path,
                                       uint32_t num_vertices, uint64_t num_frames,
                                       double start, double rate, char *err,
                                       size_t err_size);

/** Append `num_frames` frames.  More frames than announced, or a NaN/Inf coordinate,
 *  give STM_AIO_ERROR_INVALID_ARGUMENT (the writer then only accepts abort). */
stm_aio_status stm_aio_pc2_writer_write(stm_aio_pc2_writer *writer, const float *xyz,
                                        size_t num_frames, char *err, size_t err_size);

/**
 * Finish: checks that every announced frame was written, flushes, syncs, closes and
 * renames the temporary file to PATH, then syncs the folder.  On any failure the
 * temporary file is removed.  Frees the writer in every case.
 */
stm_aio_status stm_aio_pc2_writer_close(stm_aio_pc2_writer *writer, char *err,
                                        size_t err_size);

/** Remove the partial output and free the writer.  NULL is a no-op. */
void stm_aio_pc2_writer_abort(stm_aio_pc2_writer *writer);

/**
 * The temporary file the writer is writing ("PATH.XXXXXXXX.partial"), fixed from open
 * to close or abort; NULL for NULL.  A program interrupted by a signal may unlink() it
 * from its handler (copy it first: the string is freed with the writer).
 */
const char *stm_aio_pc2_writer_temporary_path(const stm_aio_pc2_writer *writer);

/**
 * Write `num_frames` frames of `num_vertices` points as an MDD file (big-endian
 * counts, frame times, then the frames), through "PATH.XXXXXXXX.partial" synced and
 * renamed at the end (removed on failure).  `times` (num_frames floats) may be NULL: times 0, 1, 2...
 * Both counts <= INT32_MAX (else STM_AIO_ERROR_UNSUPPORTED); a NaN/Inf coordinate or
 * time gives STM_AIO_ERROR_INVALID_ARGUMENT before anything is written.
 */
stm_aio_status stm_aio_write_mdd(const char *path, uint32_t num_vertices, uint64_t num_frames,
                                 const float *xyz, const float *times, char *err,
                                 size_t err_size);

/** Directory of OBJ frames: DIR/frame_00000.obj, frame_00001.obj, ... */
typedef struct stm_aio_obj_dir_writer stm_aio_obj_dir_writer;

/**
 * Create a temporary directory next to `dir` ("DIR.XXXXXXXX.partial").  `dir` must not
 * exist, or be an empty directory (it is replaced on close; a symbolic link there is
 * refused).  The cells are checked as in stm_aio_write_obj and copied.  Frames are
 * numbered from `first_index` in the file names (5 digits at least); each file is
 * created exclusively and synced when written.
 */
stm_aio_status stm_aio_obj_dir_writer_open(stm_aio_obj_dir_writer **out, const char *dir,
                                           uint32_t num_vertices, size_t num_cells,
                                           const uint8_t *cell_types,
                                           const uint32_t *cell_offsets,
                                           const uint32_t *connectivity,
                                           uint64_t first_index, char *err,
                                           size_t err_size);

/** Write `num_frames` frames, one OBJ file each. */
stm_aio_status stm_aio_obj_dir_writer_write(stm_aio_obj_dir_writer *writer,
                                            const float *xyz, size_t num_frames,
                                            char *err, size_t err_size);

/** Sync the temporary directory, rename it to `dir` and sync its folder; on failure
 *  remove it.  Frees the writer. */
stm_aio_status stm_aio_obj_dir_writer_close(stm_aio_obj_dir_writer *writer, char *err,
                                            size_t err_size);

/** Remove the temporary directory and its files, free the writer.  NULL: no-op. */
void stm_aio_obj_dir_writer_abort(stm_aio_obj_dir_writer *writer);

/** The temporary directory ("DIR.XXXXXXXX.partial"), fixed from open to close or
 *  abort; NULL for NULL. */
const char *stm_aio_obj_dir_writer_temporary_path(const stm_aio_obj_dir_writer *writer);

/**
 * Remove the temporary directory and the frame files written into it, for a signal
 * handler: async-signal-safe (only unlink() and rmdir(), no allocation, no stdio) and
 * it neither frees nor changes the writer, whose state it may read at any point of a
 * write.  The program must then exit (_exit) without using the writer again.  The
 * writer must be live: a program should block the signal around close and abort.
 * NULL is a no-op.
 */
void stm_aio_obj_dir_writer_remove_temporary(const stm_aio_obj_dir_writer *writer);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* STM_ANIM_IO_H */
