/*
 * aio_internal.h - what the files of anim_io/ share and its callers do not see.
 *
 * One file per format (obj.c, obj_sequence.c, pc2.c, mdd.c), the format-dispatching
 * reader (reader.c) and the helpers they all use (common.c).  Functions here are
 * prefixed stm_aio__ (two underscores): they are extern only because the files need
 * each other, and the prefix keeps them out of the way of the programs that link the
 * static library.  See anim_io.h for the contract of every public function.
 *
 * Include this header first: it sets the POSIX feature macros that the system
 * headers must see (fileno, fseeko, glob, 64-bit off_t).
 */
#ifndef STM_AIO_INTERNAL_H
#define STM_AIO_INTERNAL_H

#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif
#ifndef _FILE_OFFSET_BITS
#define _FILE_OFFSET_BITS 64
#endif

#include "anim_io.h"

#include <stdint.h>
#include <stdio.h>
#include <string.h>

#if defined(__GNUC__)
#define AIO_PRINTF(a, b) __attribute__((format(printf, a, b)))
#else
#define AIO_PRINTF(a, b)
#endif

/* ---------------------------------------------------------------------------------
 * common.c
 * ------------------------------------------------------------------------------ */

/* Format the message into err (when there is one) and return `status`. */
stm_aio_status stm_aio__fail(stm_aio_status status, char *err, size_t err_size,
                             const char *fmt, ...) AIO_PRINTF(4, 5);

/* Set err to "" (the success convention of anim_io.h). */
void stm_aio__clear_err(char *err, size_t err_size);

/* malloc()ed copy of s, and of a followed by b; NULL when out of memory. */
char *stm_aio__dup_string(const char *s);
char *stm_aio__concat(const char *a, const char *b);

/* Make room for `need` elements of `elem` bytes in *p (capacity *cap elements), by
 * doubling; 0 when out of memory (or the size overflows), *p is then unchanged. */
int stm_aio__reserve(void **p, size_t *cap, size_t need, size_t elem);

/* "x", "y" or "z" for axis 0, 1, 2: messages name the coordinate. */
const char *stm_aio__axis_name(size_t axis);

/* 1 if s holds a glob(3) character (* ? or [). */
int stm_aio__has_glob_chars(const char *s);

/* 1 if one of the n floats is NaN or infinite, else 0 (vectorizable; no position). */
int stm_aio__any_non_finite(const float *x, size_t n);

/* STM_AIO_ERROR_INVALID_ARGUMENT naming the frame and vertex of the first NaN/Inf of
 * a frame to write. */
stm_aio_status stm_aio__check_finite_frame(const float *xyz, uint32_t num_vertices,
                                           uint64_t frame, char *err, size_t err_size);

/* Sort file names in natural order: runs of digits compare as numbers. */
void stm_aio__sort_natural(char **names, size_t count);

/* "a directory", "a FIFO", "a character device", ... for a stat() st_mode. */
const char *stm_aio__file_kind(unsigned long mode);

/* Open `path` for binary reading and get its size.  It must be a regular file: a
 * directory, FIFO, device or socket is STM_AIO_ERROR_IO naming what it is, refused
 * before it is opened (so a FIFO never blocks). */
stm_aio_status stm_aio__open_sized(const char *path, FILE **fp_out, uint64_t *size,
                                   char *err, size_t err_size);

/* STM_AIO_ERROR_UNSUPPORTED: "PATH is too large for WHAT: N bytes, the limit is L". */
stm_aio_status stm_aio__too_large(const char *path, const char *what, uint64_t bytes,
                                  uint64_t max_bytes, char *err, size_t err_size);

/* Read a whole regular file (stm_aio__open_sized) of at most `max_bytes` into a
 * malloc()ed, NUL-terminated buffer; a larger one is refused before any reading. */
stm_aio_status stm_aio__read_whole_file(const char *path, uint64_t max_bytes, char **out,
                                        size_t *out_size, char *err, size_t err_size);

/* The temporary outputs of the writers: "PATH.XXXXXXXX.partial" (8 hexadecimal digits
 * from the clock, the process, `salt` and the attempt) in PATH's folder. */
void stm_aio__temporary_name(char *out, size_t size, const char *path, const void *salt,
                             unsigned attempt);

/* Create a temporary file of this writer's own for `path`: a name of
 * stm_aio__temporary_name opened with O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW |
 * O_CLOEXEC (a name that exists, another writer's, is never touched: the next attempt
 * takes another name; a symbolic link planted there is never followed).  *partial is
 * malloc()ed.  STM_AIO_ERROR_IO if `path` is a directory or nothing can be created. */
stm_aio_status stm_aio__create_temporary(const char *path, char **partial, FILE **fp,
                                         char *err, size_t err_size);

/* fflush `fp`, then have the system start writing bytes [from, from + length) of its
 * file to the disk without waiting (Linux: sync_file_range; elsewhere only the flush),
 * so that the final fsync waits for less.  0, or -1 with errno set when the flush
 * fails. */
int stm_aio__start_writeback(FILE *fp, uint64_t from, uint64_t length);

/* fflush, fsync and fclose `fp` (closed in every case); 0, or -1 with errno set. */
int stm_aio__close_synced(FILE *fp);

/* fsync the folder holding `path` (best effort), after a rename into it. */
void stm_aio__sync_folder_of(const char *path);

/* Finish a temporary file: close it synced (stm_aio__close_synced), rename it to `path`
 * (which replaces a symbolic link at `path`, never its target) and sync the folder.  On
 * failure the temporary file is removed. */
stm_aio_status stm_aio__commit_temporary(FILE *fp, const char *partial, const char *path,
                                         char *err, size_t err_size);

/* ---------------------------------------------------------------------------------
 * Byte order.  static inline: the readers and writers call them once per coordinate,
 * and a call into another file could not be inlined.
 * ------------------------------------------------------------------------------ */

static inline uint32_t load_le32(const unsigned char *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

static inline uint32_t load_be32(const unsigned char *p)
{
    return (uint32_t)p[3] | ((uint32_t)p[2] << 8) | ((uint32_t)p[1] << 16) |
           ((uint32_t)p[0] << 24);
}

static inline void store_le32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)(v & 0xff);
    p[1] = (unsigned char)((v >> 8) & 0xff);
    p[2] = (unsigned char)((v >> 16) & 0xff);
    p[3] = (unsigned char)((v >> 24) & 0xff);
}

static inline float bits_to_float(uint32_t u)
{
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

static inline void store_be32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)(v >> 24);
    p[1] = (unsigned char)(v >> 16);
    p[2] = (unsigned char)(v >> 8);
    p[3] = (unsigned char)v;
}

static inline uint32_t float_to_bits(float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    return u;
}

static inline int32_t as_int32(uint32_t u)
{
    /* Two's complement reinterpretation without implementation-defined casts. */
    if (u <= 0x7fffffffu)
        return (int32_t)u;
    return (int32_t)(u - 0x80000000u) - 0x7fffffff - 1;
}

/* ---------------------------------------------------------------------------------
 * obj.c: the OBJ text of cells and the writing of one OBJ file, also used by the
 * directory writer of obj_sequence.c.
 * ------------------------------------------------------------------------------ */

/* stm_aio_read_obj with another size limit than STM_AIO_OBJ_MAX_BYTES (for tests). */
stm_aio_status stm_aio__read_obj_limited(const char *path, uint64_t max_bytes,
                                         stm_aio_mesh *mesh, char *err, size_t err_size);

/* Format the face/line/point records of the cells once, as OBJ text. */
stm_aio_status stm_aio__cells_to_obj_text(uint32_t num_vertices, size_t num_cells,
                                          const uint8_t *types, const uint32_t *offsets,
                                          const uint32_t *conn, char **out,
                                          size_t *out_len, char *err, size_t err_size);

/* Write the OBJ text of one frame (its v lines, then `faces`) to `fp`, which stays
 * open; `name` is the file named in messages.  STM_AIO_ERROR_UNSUPPORTED when the text
 * would exceed `max_bytes` (STM_AIO_OBJ_MAX_BYTES: what the reader takes), found before
 * or while writing: the caller removes the file. */
stm_aio_status stm_aio__write_obj_text(FILE *fp, const char *name, uint32_t num_vertices,
                                       const float *xyz, const char *faces,
                                       size_t faces_len, uint64_t max_bytes, char *err,
                                       size_t err_size);

/* stm_aio_write_obj with another size limit than STM_AIO_OBJ_MAX_BYTES (for tests). */
stm_aio_status stm_aio__write_obj_limited(const char *path, uint64_t max_bytes,
                                          uint32_t num_vertices, const float *xyz,
                                          size_t num_cells, const uint8_t *cell_types,
                                          const uint32_t *cell_offsets,
                                          const uint32_t *connectivity, char *err,
                                          size_t err_size);

/* ---------------------------------------------------------------------------------
 * The streaming reader (reader.c), opened by one of the format files.
 * ------------------------------------------------------------------------------ */

struct stm_aio_reader {
    stm_aio_format format;
    char *path;
    uint32_t num_vertices;
    uint64_t num_frames;
    uint64_t next;
    /* PC2 and MDD */
    FILE *fp;
    uint64_t data_offset;
    int big_endian;
    float pc2_start, pc2_rate;
    float *mdd_times;
    /* OBJ sequence */
    char **files;
    size_t num_files;
    stm_aio_mesh mesh;
};

/* The 12 bytes a PC2 file starts with (pc2.c); reader.c recognises PC2 by them. */
extern const unsigned char stm_aio__pc2_signature[12];

/* reader.c, for the openers of the binary caches (which open their file with
 * stm_aio__open_sized): check that `data_bytes` holds exactly `frames` frames of
 * `frame_bytes` bytes. */
stm_aio_status stm_aio__check_data_size(const char *path, const char *fmt_name,
                                        uint64_t frames, uint32_t points,
                                        uint64_t frame_bytes, uint64_t data_bytes,
                                        uint64_t file_size, char *err, size_t err_size);

/* The openers, called by stm_aio_reader_open with r->path set: each fills the counts
 * (and fp, data_offset, big_endian, the times, or the files and mesh).  On failure
 * the reader is closed by the caller. */
stm_aio_status stm_aio__open_pc2(stm_aio_reader *r, char *err, size_t err_size);
stm_aio_status stm_aio__open_mdd(stm_aio_reader *r, char *err, size_t err_size);
stm_aio_status stm_aio__open_obj_sequence(stm_aio_reader *r, char *err, size_t err_size);

/* Read `count` (> 0, <= the frames left) frames of an OBJ sequence into xyz. */
stm_aio_status stm_aio__read_obj_frames(stm_aio_reader *r, float *xyz, size_t count,
                                        char *err, size_t err_size);

#endif /* STM_AIO_INTERNAL_H */
